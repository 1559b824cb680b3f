"""Model zoo (dual-task PointNet++ and the ablation baselines) and point ops."""
