"""Files shipped with the package: the demo model, the default rules file and the
demo model's calibration.

``demo_model.pt`` / ``demo_model.json`` come from ``scripts/train_demo_model.sh``;
``rules_default.json`` from ``scripts/make_default_rules.sh``; ``calibration.json`` from
``hybrid calibrate`` on the benchmark's val split (docs/pipeline.md).
"""

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent
#: The bundled dual-task checkpoint (its metrics and command in ``demo_model.json``).
DEMO_MODEL = ASSETS_DIR / "demo_model.pt"
#: The bundled scene-element rules, mined from the same synthetic benchmark.
DEFAULT_RULES = ASSETS_DIR / "rules_default.json"
