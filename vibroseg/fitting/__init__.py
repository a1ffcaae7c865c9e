"""The campaign fits: alpha(k) (Eq. 12), the rise threshold, lambda (Eq. 11), and the
intervals and bootstraps they share (:mod:`vibroseg.stats`)."""

from vibroseg.fitting.alpha import AlphaFit, alpha_per_k, fit_alpha, predict_alpha
from vibroseg.fitting.calibration import LambdaCalibration, calibrate_lambda
from vibroseg.fitting.threshold import RiseThreshold, rise_threshold

__all__ = [
    "AlphaFit",
    "LambdaCalibration",
    "alpha_per_k",
    "RiseThreshold",
    "calibrate_lambda",
    "fit_alpha",
    "predict_alpha",
    "rise_threshold",
]
