"""Compare models with measured FRFs, find where they fail and which physical effect is missing.

- :func:`fit` — weighted log-response least squares of a model structure (and
  effects) to one or more FRFs, with standard errors and the scale made
  explicit (:mod:`~drivefreq.analysis.fitting`).
- :class:`ErrorStatistics`, :class:`LineErrors` — per-line errors, χ² per
  line, RMS dB/degrees, fit % (:mod:`~drivefreq.analysis.stats`).
- :func:`failing_bands` — where the model fails, with a signature in words
  (:mod:`~drivefreq.analysis.bands`).
- :func:`diagnose` — which effect is missing, ranked by BIC
  (:mod:`~drivefreq.analysis.diagnosis`).
- :func:`ladder` — refine until within noise (:mod:`~drivefreq.analysis.model_ladder`);
  the ``drivefreq compare`` job around it is :func:`drivefreq.jobs.compare`.
- Effects that can be missing: the linear ones of
  :mod:`drivefreq.models.effects`, the nonlinear ones of
  :mod:`~drivefreq.analysis.nonlinear`.
"""

from . import structures as _structures  # noqa: F401  (registers four-dof and sway-yaw)
from .bands import FailingBand, failing_bands
from .diagnosis import Diagnosis, Suggestion, diagnose, diagnose_fit
from .fitting import FitResult, ParameterEstimate, fit, predict
from .model_ladder import Ladder, LadderStep, ladder
from .stats import ErrorStatistics, LineErrors

__all__ = [
    "fit",
    "predict",
    "FitResult",
    "ParameterEstimate",
    "ErrorStatistics",
    "LineErrors",
    "FailingBand",
    "failing_bands",
    "diagnose",
    "diagnose_fit",
    "Diagnosis",
    "Suggestion",
    "ladder",
    "Ladder",
    "LadderStep",
]
