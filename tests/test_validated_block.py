"""The block-triangular enclosure in the validated route (issue #24 item 3), on formations from
``route.BLOCK_FROM`` followers on, against the INDEPENDENT inertial-frame simulator of
tests/test_validated_route.py (the paper's control law [eq:ui], scipy DOP853, rtol 1e-11): the
certified envelopes, times to converge and every-pair minimum distance must hold at dense
samples.

* shallow-10 (tests/validated_shapes.shallow(10): follower 2 senses [1], followers 3..11 sense
  [1, 2]; depth 2, rotation about a tilted axis): CERTIFIED (default tier: the claims on [0, 130 s]; slow tier: up to 1.2 x the
  longest certified time to 0.1%, ~490 s simulated).
* random-dag-30 (random_dag(30, 30): 1-3 earlier neighbours): NOT certified yet (measured:
  SUPPORTED in 116 s, the block enclosure's error radius grows through the nine levels of the
  DAG, G_fj / |mu_f| ~ 50-1300 per level, until the tube reaches q_ij = 0 at t ~ 25 s, before
  any block has left).  A strict xfail: it fails loudly once the route certifies it."""

from __future__ import annotations

import bearcert
import numpy as np
import pytest
from bearcert.model.validated import route
from bearcert.status import Verdict

from . import validated_shapes as shapes
from .test_validated_route import reference


def _check_block_shape(
    name: str, followers: int, degrees: set[int], tf: float | None = None, vacuity: float = 1e4
):
    """Certify, then check every certified claim on [0, tf] against the reference (default tf:
    1.2 x the longest certified time to 0.1%, so that every time is checked; a shorter tf checks
    the envelopes, the distances and the times that fall inside it)."""
    spec = bearcert.parse_spec(shapes.SHAPES[name]())
    fol = [a for a in spec.agents if a.neighbors]
    assert len(fol) == followers and len(fol) >= route.BLOCK_FROM  # the block enclosure
    assert {len(a.neighbors) for a in fol} <= degrees
    cert = bearcert.certify(spec, tf=30.0)
    assert cert.verdict is Verdict.CERTIFIED, (cert.verdict, cert.reasons, cert.validated.summary)
    v = cert.validated
    T = max(e.time_to["0.001"] for f in v.followers.values() for e in f.envelopes)
    tf = 1.2 * T if tf is None else tf
    assert v.t_entry is not None and tf > v.t_entry  # the comparison after entry is exercised too
    t, ref, dist = reference(spec, tf, n=6001, pairs=True)
    level = shapes.reference_levels(spec, ref)  # E_i from the reference (ancestors included)
    assert set(v.followers) == {a.id for a in fol}
    for fid, f in v.followers.items():
        for e in f.envelopes:
            err = ref[e.edge]
            assert np.all(err <= v.envelope(e.edge, t) * (1 + 1e-9) + 1e-12), e.edge
            assert np.all(err <= e.constant * np.exp(-e.rate * t) * (1 + 1e-9) + 1e-12), e.edge
            assert e.rate > 0
            for frac, Tc in e.time_to.items():
                assert Tc is not None
                assert np.all(err[t >= Tc] <= float(frac) * level[fid] * (1 + 1e-9)), (e.edge, frac)
            # not vacuous: the envelope is within ``vacuity`` of the simulated error at t = 0
            assert e.constant <= vacuity * max(float(err[0]), 1e-3), (e.edge, e.constant)
    pair_min = min(float(d.min()) for key, d in dist.items() if len(key) == 2)
    assert pair_min >= v.min_distance > 0
    return v


def test_shallow_formation_of_10_followers_is_certified_by_the_block_enclosure() -> None:
    """Default tier: the claims on [0, 130 s] (every follower has entered by t = 108 s; the
    reference simulator costs ~0.1 s of CPU per simulated second here)."""
    _check_block_shape("shallow-10", 10, {1, 2}, tf=130.0)


@pytest.mark.slow
def test_shallow_formation_of_10_followers_every_certified_time_holds() -> None:
    _check_block_shape("shallow-10", 10, {1, 2})


def test_chain_of_10_followers_is_certified_through_peak_gain_reentries() -> None:
    """chain-10 (tests/validated_shapes.chain(10): each follower senses the previous one, depth
    10, initial errors ~0.05): every follower enters by the peak-gain test, each one re-entered
    with a sharper record while its child waits (route._attempt's reenter; measured: followers
    1..9 re-entered 4-6 times, t_entry 109 s).  Default tier: the claims on [0, 150 s]."""
    # C e^{-r t} of a follower entering at t ~ 108 s at r ~ 0.08: C ~ e^{9} x its bound there
    v = _check_block_shape("chain-10", 10, {1}, tf=150.0, vacuity=1e5)
    assert len(v.peak_gain) == 10


@pytest.mark.slow
def test_chain_of_10_followers_every_certified_time_holds() -> None:
    _check_block_shape("chain-10", 10, {1}, vacuity=1e5)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured SUPPORTED: block enclosure radius growth (#24)")
def test_random_dag_of_30_followers_is_certified_by_the_block_enclosure() -> None:
    _check_block_shape("random-dag-30", 30, {1, 2, 3})
