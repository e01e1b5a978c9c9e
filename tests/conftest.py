"""One hypothesis profile for the whole suite and shared fixtures.

The default tier is derandomised everywhere, in CI and on a user's fresh clone alike (issue #29:
a random draw made the README's test command fail by chance).  Set BEARCERT_HYPOTHESIS_RANDOM=1
to explore new draws (e.g. with ``-m slow``); a failure found that way becomes a fixed example.
"""

from __future__ import annotations

import os

import pytest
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


# ------------------------------------------------------------------ session fixtures (issue #23)
# Expensive results that several test files assert on: computed once per session, read only.
# Each was computed by two to four files before (the proofs suite twice, the paper example's
# validated certify several times); every test still asserts what it asserted, on the same object a
# fresh call returns (certify and run_checks are deterministic: test_certify checks same spec,
# same report bytes).


@pytest.fixture(scope="session")
def proofs_results():
    """Every registered claim decided once: ``run_checks()`` (the whole proofs suite, ~35 s)."""
    from bearcert.proofs_check.registry import run_checks

    return tuple(run_checks())


@pytest.fixture(scope="session")
def paper_pyramid_run():
    """``certify`` of the paper example with the validated route and cross-check runs of 30 s, as
    the CLI's ``bearcert certify --tf 30`` calls it (that command line recorded), and the names of
    the specs a ``DesiredTrajectory`` was built for during the call (test_layout's
    one-model-per-run rule): (certificate, names)."""
    import bearcert
    from bearcert.model import trajectory

    made: list[str] = []
    original = trajectory.DesiredTrajectory.__init__

    def counting(self, spec):
        made.append(spec.name)
        original(self, spec)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(trajectory.DesiredTrajectory, "__init__", counting)
        cert = bearcert.certify(
            bearcert.examples.load("paper-pyramid"), tf=30.0, command="bearcert certify --tf 30"
        )
    return cert, tuple(made)


@pytest.fixture(scope="session")
def paper_pyramid_tf30(paper_pyramid_run):
    """The certificate of :func:`paper_pyramid_run` (read only: a frozen ``Certificate``)."""
    return paper_pyramid_run[0]
