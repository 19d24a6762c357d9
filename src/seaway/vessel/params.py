"""Vessel parameter sets: one frozen definition, loaded from YAML.

The default set is CyberShip II (``data/cybership2.yaml``), whose every number
names its source. Units are SI; angles in radians.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

_DATA = "data"
BUILTIN_VESSELS = ("cybership2",)


@dataclass(frozen=True)
class VesselParams:
    """Hull, hydrodynamic coefficients, thruster layout and actuator limits.

    Coefficient names follow SNAME: ``X_uu`` is X_|u|u, ``Y_rv`` is Y_|r|v, and so on.
    """

    name: str
    length_m: float
    width_m: float
    m_kg: float
    Iz_kgm2: float
    xg_m: float
    X_udot: float
    Y_vdot: float
    Y_rdot: float
    N_vdot: float
    N_rdot: float
    X_u: float
    X_uu: float
    X_uuu: float
    Y_v: float
    Y_vv: float
    Y_rv: float
    Y_r: float
    Y_vr: float
    Y_rr: float
    N_v: float
    N_vv: float
    N_rv: float
    N_r: float
    N_vr: float
    N_rr: float
    l_lr_m: float
    w_lr_m: float
    l_b_m: float
    tau_lr_min_N: float
    tau_lr_max_N: float
    tau_b_min_N: float
    tau_b_max_N: float
    alpha_min_rad: float
    alpha_max_rad: float

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                continue
            v = getattr(self, f.name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"vessel parameter {f.name} must be a finite number, got {v!r}")
        for f in ("length_m", "width_m", "m_kg", "Iz_kgm2", "l_lr_m", "w_lr_m", "l_b_m"):
            if getattr(self, f) <= 0:
                raise ValueError(f"vessel parameter {f} must be positive")
        if not self.tau_lr_min_N < self.tau_lr_max_N:
            raise ValueError("vessel limits: tau_lr_min_N must be below tau_lr_max_N")
        if not self.tau_b_min_N < self.tau_b_max_N:
            raise ValueError("vessel limits: tau_b_min_N must be below tau_b_max_N")
        if not self.alpha_min_rad < self.alpha_max_rad:
            raise ValueError("vessel limits: alpha_min_rad must be below alpha_max_rad")

    @property
    def radius_m(self) -> float:
        """Circular footprint radius rho = sqrt((l/2)^2 + (w/2)^2) (section 3.5)."""
        return math.hypot(self.length_m / 2, self.width_m / 2)

    def input_bounds(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Lower and upper bounds of u = (tau_l, tau_r, tau_b, alpha_l, alpha_r)."""
        lo = (self.tau_lr_min_N, self.tau_lr_min_N, self.tau_b_min_N,
              self.alpha_min_rad, self.alpha_min_rad)
        hi = (self.tau_lr_max_N, self.tau_lr_max_N, self.tau_b_max_N,
              self.alpha_max_rad, self.alpha_max_rad)
        return lo, hi

    def with_changes(self, **changes: float) -> VesselParams:
        """A copy with some values replaced (e.g. a plant that differs from the model)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _flatten(raw: dict[str, Any]) -> dict[str, Any]:
    flat: dict[str, Any] = {"name": raw.get("name", "unnamed")}
    for group in ("hull", "rigid_body", "added_mass", "damping", "thrusters", "limits"):
        section = raw.get(group)
        if not isinstance(section, dict):
            raise ValueError(f"vessel file: section '{group}' is missing or not a mapping")
        flat.update(section)
    return flat


def params_from_mapping(raw: dict[str, Any], origin: str = "<mapping>") -> VesselParams:
    """Build parameters from the grouped YAML layout of ``data/cybership2.yaml``."""
    flat = _flatten(raw)
    names = {f.name for f in fields(VesselParams)}
    unknown = sorted(set(flat) - names)
    missing = sorted(names - set(flat))
    if unknown:
        raise ValueError(f"{origin}: unknown vessel parameter(s) {', '.join(unknown)}")
    if missing:
        raise ValueError(f"{origin}: missing vessel parameter(s) {', '.join(missing)}")
    return VesselParams(**flat)


def load_vessel(name_or_path: str | Path = "cybership2",
                base_dir: str | Path | None = None) -> VesselParams:
    """Load a built-in vessel by name, or a vessel YAML file by path.

    A relative path is taken relative to ``base_dir`` (the scenario file's folder)
    when given. Every problem is raised as a one-line ``ValueError``.
    """
    if str(name_or_path) in BUILTIN_VESSELS:
        return _builtin(str(name_or_path))
    return _parse(*_read_file(name_or_path, base_dir))


@functools.cache
def _builtin(name: str) -> VesselParams:
    """A built-in vessel, parsed once per process (campaigns load it per run)."""
    data = resources.files("seaway.vessel").joinpath(_DATA)
    return _parse(data.joinpath(f"{name}.yaml").read_text(), f"built-in vessel '{name}'")


def _read_file(name_or_path: str | Path, base_dir: str | Path | None) -> tuple[str, str]:
    """(text, origin) of a vessel file; a relative path is taken from ``base_dir``."""
    path = Path(name_or_path)
    if base_dir is not None and not path.is_absolute():
        path = Path(base_dir) / path
    try:
        if not path.is_file() or path.stat().st_size > 1_000_000:
            raise OSError("not a regular file of at most 1 MB")
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = "not found" if isinstance(exc, FileNotFoundError) else "cannot be read"
        raise ValueError(
            f"vessel '{str(name_or_path)[:80]}' is neither a built-in "
            f"({', '.join(BUILTIN_VESSELS)}) nor a readable file ({reason})") from None
    return text, str(path)


def _parse(text: str, origin: str) -> VesselParams:
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{origin}: invalid YAML ({' '.join(str(exc).split())})") from None
    if not isinstance(raw, dict):
        raise ValueError(f"{origin}: a vessel file must be a mapping")
    try:
        return params_from_mapping(raw, origin)
    except TypeError as exc:
        raise ValueError(f"{origin}: {exc}") from None
