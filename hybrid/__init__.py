"""Hybrid indoor point-cloud labeling.

A learned dual-task PointNet++ (per-point class + scene type) composed with classical
geometry: region-growing oversegmentation (:mod:`segmentation`), a Potts+normal MRF over
segments solved by graph cuts (:mod:`mrf`) and scene-element association rules
(:mod:`rules`). This package owns the data layer, the models, training, inference, the
labeling pipeline, metrics, reports and the ``hybrid`` command line.
"""

__version__ = "0.1.0"
