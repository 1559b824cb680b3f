"""Suite-wide settings. CI sets HYPOTHESIS_PROFILE=ci: property tests then draw the same
examples on every run, so a green main stays green."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("default", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
