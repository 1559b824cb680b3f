"""Suite-wide settings. `make test` and CI run the same profile: property tests draw fresh
random examples on every run (a failure prints the blob that reproduces it with
``@reproduce_failure``). ``HYPOTHESIS_PROFILE=derandomized`` draws the same examples every
time, for bisecting."""

import os

from hypothesis import settings

settings.register_profile("default", deadline=None, print_blob=True)
settings.register_profile("derandomized", deadline=None, derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
