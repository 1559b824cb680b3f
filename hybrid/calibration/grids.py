"""Default search grids of :class:`hybrid.calibration.Calibrator` (no heavy imports, so
`hybrid --help` can show them)."""

#: Candidate values of each per-class decision bias (log-probability units: +0.69 doubles
#: a class's odds).
DEFAULT_BIAS_GRID = (-1.5, -1.25, -1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0, 1.25,
                     1.5, 1.75, 2.0)
#: Scale factors of the fitted class biases that cross-validation chooses from.
DEFAULT_BIAS_SHRINKAGES = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Default grids (λ = 0 is the segment argmax; η = 0 opens the gate on almost every edge).
DEFAULT_LAMS = (0.0, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0)
DEFAULT_ETAS = (0.0, 0.5, 0.7, 0.8, 0.9)
DEFAULT_VOXEL_LAMS = (0.0, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0)
DEFAULT_DELTAS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5)
DEFAULT_PRESENCE_POINTS = (10, 25, 50, 100, 200)
DEFAULT_PRESENCE_FRACTIONS = (0.001, 0.0025, 0.005, 0.01, 0.02)
#: Weights w of the element likelihood (``rules.scoring = "likelihood"``) tried beside the
#: rules' deltas.
DEFAULT_LIKELIHOOD_WEIGHTS = (0.25, 0.5, 0.75, 1.0)
#: L2 penalties of the logistic scene scoring (``rules.scoring = "logistic"``) tried beside
#: them (per standardised log share; larger trusts the model's scene more).
DEFAULT_LOGISTIC_L2S = (0.003, 0.01, 0.03, 0.1, 0.3)
#: Validation mIoU an MRF (lambda > 0) must gain over lambda = 0 to be kept: half a point.
#: Smaller gains are within the noise of a validation split of 60-120 rooms (a fitted
#: lambda of 0.05 that gained 0.0005 there lost 0.001-0.012 on four held-out sets).
DEFAULT_MIN_GAIN = 0.005
