"""Active thruster fault detection and isolation (chapter 4).

- :mod:`.signatures` -- the fault Jacobian (4.20), signature matrices (tables 4.1, 4.2)
  and nulling azimuths (4.21), all derived symbolically from the vessel model;
- :mod:`.gain` -- the Lipschitz bound of the drift and the observer gain Lambda;
- :mod:`.observer` -- the discrete observer (4.7), residuals (4.8) and adaptive
  thresholds (4.14)-(4.16) with interval bounds;
- :mod:`.isolation` -- ARRs (4.17)-(4.19), decision vectors (4.23)-(4.24), Algorithm 2;
- :mod:`.diagnoser` -- :class:`ActiveDiagnoser`, the :class:`seaway.types.Diagnoser`;
- :mod:`.settings` -- :class:`ActiveFDISettings`.
"""

from seaway.diagnosis.active.diagnoser import ActiveDiagnoser
from seaway.diagnosis.active.isolation import Phase
from seaway.diagnosis.active.settings import ActiveFDISettings
from seaway.diagnosis.active.signatures import Signatures, nulling_angle, signatures

__all__ = ["ActiveDiagnoser", "ActiveFDISettings", "Phase", "Signatures", "nulling_angle",
           "signatures"]
