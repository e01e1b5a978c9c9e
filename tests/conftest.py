"""One hypothesis profile for the whole suite and shared fixtures.

The default tier is derandomised everywhere, in CI and on a user's fresh clone alike (issue #29:
a random draw made the README's test command fail by chance).  Set BEARCERT_HYPOTHESIS_RANDOM=1
to explore new draws (e.g. with ``-m slow``); a failure found that way becomes a fixed example.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

# the proofs cache (proofs_check/cache.py) is off in the suite: the tests check the proofs for real
os.environ["BEARCERT_NO_CACHE"] = "1"

settings.register_profile(
    "bearcert",
    deadline=None,
    derandomize=not os.environ.get("BEARCERT_HYPOTHESIS_RANDOM"),
    suppress_health_check=[HealthCheck.too_slow],
    max_examples=50,
)
settings.load_profile("bearcert")
