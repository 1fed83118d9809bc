"""Hypothesis profiles: ``ci`` (default, bounded) and ``thorough`` (long), chosen
with the environment variable ``TWMR_HYPOTHESIS_PROFILE``."""

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "thorough", max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("TWMR_HYPOTHESIS_PROFILE", "ci"))
