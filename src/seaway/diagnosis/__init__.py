"""Thruster fault diagnosis: active FDI from observer residuals (chapter 4,
:mod:`seaway.diagnosis.active`) and set-membership FDI and estimation (chapter 5,
:mod:`seaway.diagnosis.setmembership`)."""
