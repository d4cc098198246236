"""Compare models with measured FRFs, find where they fail, and what is missing."""

from .fit import FitResult, ParameterEstimate, fit, predict
from .stats import ErrorStatistics, LineErrors

__all__ = ["fit", "predict", "FitResult", "ParameterEstimate", "ErrorStatistics", "LineErrors"]
