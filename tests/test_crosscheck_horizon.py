"""certify's cross-check horizons (issue #27): the closed loop as long as the certified-vs-simulated
time comparison needs, the unforced envelope check on the transient where it is decided."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from bearcert import examples
from bearcert.certificate.ratecert import analyse_rates
from bearcert.certificate.simcert import (
    AUTO_TF_MAX,
    ENVELOPE_TF,
    crosscheck_horizons,
    run_simulation,
)


def _validated(*times, ok: bool = True):
    followers = {k + 2: SimpleNamespace(time_to_converge={"0.001": t}) for k, t in enumerate(times)}
    return SimpleNamespace(ok=ok, followers=followers)


@pytest.mark.parametrize(
    ("validated", "expected"),
    [
        (None, (30.0, 30.0)),
        (_validated(423.3, 62.4), (300.0, 30.0)),  # paper-pyramid: capped at 300 s
        (_validated(100.0, None), (120.0, 30.0)),  # 1.2 x the longest certified time to 0.1%
        (_validated(10.0), (30.0, 30.0)),
        (_validated(423.3, ok=False), (30.0, 30.0)),  # a failed route certifies no time
    ],
)
def test_default_horizons(validated, expected) -> None:
    assert crosscheck_horizons(validated, None) == expected
    assert ENVELOPE_TF == 30.0 and AUTO_TF_MAX == 300.0


def test_explicit_tf_is_both_horizons() -> None:
    assert crosscheck_horizons(_validated(423.3), 77.0) == (77.0, 77.0)


def test_short_unforced_run_decides_the_envelope_check() -> None:
    """On the paper example the unforced run to 30 s and to 120 s give the same per-follower
    max ||x~||/envelope (it is reached in the transient), on the same sample grid as the closed loop."""
    spec = examples.load("paper-pyramid")
    _, rows = analyse_rates(spec)
    short = run_simulation(spec, 120.0, rows=rows, estimator=False, envelope_tf=30.0)
    long = run_simulation(spec, 120.0, rows=rows, estimator=False)
    assert short.unforced.t[-1] == pytest.approx(30.0) and short.closed.t[-1] == pytest.approx(
        120.0
    )
    k = short.unforced.t.size
    np.testing.assert_allclose(short.unforced.t, long.unforced.t[:k], rtol=0, atol=1e-12)
    np.testing.assert_allclose(short.unforced.t, short.closed.t[:k], rtol=0, atol=1e-12)
    for a, b in zip(short.checks, long.checks, strict=True):
        assert a.envelope_ok and b.envelope_ok
        assert a.worst_ratio == pytest.approx(b.worst_ratio, rel=1e-9)
    np.testing.assert_array_equal(short.closed.edge_errors, long.closed.edge_errors)
