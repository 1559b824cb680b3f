"""Model zoo (dual-task PointNet++ and the ablation baselines) and point ops.

Importing the package registers every model in :data:`MODELS`; build one from its config
with :func:`build_model` (``model.config`` round-trips).
"""

from hybrid.models import dual_task, pointnet, pointnet2  # noqa: F401  (register the zoo)
from hybrid.models.registry import MODELS, build_model, register_model

__all__ = ["MODELS", "build_model", "register_model"]
