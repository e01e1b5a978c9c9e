"""``bearcert region`` (issue #26): the certified radius is a proof for every initial state of
the ball, the falsified radius comes with a counterexample that really collides.

Both are checked against the independent inertial-frame simulator of
tests/test_validated_route.py (paper Section 3, control law [eq:ui]; DOP853 at rtol 1e-11), which
shares no code with bearcert.  Initial states inside r_cert are drawn from a fixed seed (the test
is deterministic).
"""

from __future__ import annotations

import dataclasses
import json

import bearcert
import numpy as np
import pytest
from bearcert.certificate import falsify as fz
from bearcert.certificate.region import region
from bearcert.cli import main
from bearcert.errors import SpecError
from bearcert.model.formation import Formation

from .test_validated_route import reference

TWO = """
name = "two"
[motion]
rotation = { axis = [0, 0, 1], rate = 0.4 }
[[agent]]
id = 1
desired = [0, 0, 0]
[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
desired = [0, 1, 0]
"""


def _with_state(spec: bearcert.Spec, pos: dict, vel: dict) -> bearcert.Spec:
    agents = tuple(
        dataclasses.replace(a, position=tuple(pos[a.id]), velocity=tuple(vel[a.id]))
        if a.id in pos
        else a
        for a in spec.agents
    )
    return dataclasses.replace(spec, agents=agents)


@pytest.fixture(scope="module")
def two_region():
    return region(bearcert.load_spec(TWO), search_budget=200)


@pytest.mark.slow
def test_certified_ball_holds_for_sampled_states_against_an_independent_simulation(two_region):
    res = two_region
    assert res.r_cert is not None and res.r_cert > 0
    run = res.certified_run
    assert run is not None and run.ok and run.envelopes and run.min_distance > 0
    spec = bearcert.load_spec(TWO)
    rng = np.random.default_rng(7)
    c, w = fz.centres(Formation(spec), "desired")
    k = Formation(spec).traj.index[2]
    for _ in range(12):  # on the boundary of the ball: the hardest states it contains
        u, v = rng.normal(size=3), rng.normal(size=3)
        p0 = c[k] + res.r_cert * u / np.linalg.norm(u)
        v0 = w[k] + res.r_cert * v / np.linalg.norm(v)
        s = _with_state(spec, {2: p0}, {2: v0})
        t, err, dist = reference(s, 60.0, n=3001, pairs=True)
        assert min(float(d.min()) for d in dist.values()) >= run.min_distance
        for edge, rate, const in run.envelopes:
            x = err[edge]
            assert np.all(x <= const * np.exp(-rate * t) * (1 + 1e-9) + 1e-12), edge
        assert err[(2, 1)][-1] < 1e-3 * err[(2, 1)][0] + 1e-12  # it converges


@pytest.mark.slow
def test_counterexample_collides_in_an_independent_simulation(two_region):
    res = two_region
    cex = res.falsification.counterexample
    assert res.r_fals is not None and cex is not None and cex.confirmed
    assert res.r_cert < res.r_fals  # the certified ball contains no counterexample
    spec = bearcert.load_spec(TWO)
    c, w = fz.centres(Formation(spec), "desired")
    k = Formation(spec).traj.index[2]
    p0, v0 = np.array(cex.positions[2]), np.array(cex.velocities[2])
    # the counterexample is inside the ball of its radius
    assert np.linalg.norm(p0 - c[k]) <= cex.radius * (1 + 1e-9)
    assert np.linalg.norm(v0 - w[k]) <= cex.radius * (1 + 1e-9)
    s = _with_state(spec, {2: p0}, {2: v0})
    t, _err, dist = reference(s, min(20.0, cex.t + 2.0), n=40001, pairs=True)
    assert float(dist[(1, 2)].min()) < cex.threshold


def test_falsification_is_deterministic_and_counted_in_work():
    m = Formation(bearcert.load_spec(TWO))
    a = fz.falsify(m, budget=60, seed=3)
    b = fz.falsify(m, budget=60, seed=3)
    assert a.r_fals == b.r_fals and a.simulated == b.simulated <= 61
    assert [s.margin for s in a.samples] == [s.margin for s in b.samples]


def test_screen_finds_the_collision_of_two_agents_driven_at_each_other():
    # a follower started 0.5 from the leader and driven at it at 1 m/s: the batched screen must
    # see the near-collision that the independent simulator sees
    spec = bearcert.load_spec(TWO)
    m = Formation(spec)
    sim = fz._Batch(m)
    idx = m.traj.index
    c, w = fz.centres(m, "desired")
    P, V = c[None].copy(), w[None].copy()
    P[0, idx[2]] = [0.0, 0.5, 0.0]
    V[0, idx[2]] = [0.0, -3.0, 0.0]
    margin, pairs, _when, div = sim.run(P, V, 5.0, 0.01)
    s = _with_state(spec, {2: P[0, idx[2]]}, {2: V[0, idx[2]]})
    _t, _e, dist = reference(s, 5.0, n=50001, pairs=True)
    ref = float(dist[(1, 2)].min())
    assert not div[0] and pairs[0] in ((1, 2), (2, 1))
    assert margin[0] * 0.01 == pytest.approx(ref, rel=0.05, abs=2e-3)


def test_bad_arguments_are_named():
    with pytest.raises(SpecError, match="around"):
        region(bearcert.load_spec(TWO), "centre")
    with pytest.raises(SpecError, match="r_max"):
        region(bearcert.load_spec(TWO), r_max=-1.0)


@pytest.mark.slow
def test_cli_json(tmp_path, capsys):
    p = tmp_path / "two.toml"
    p.write_text(TWO)
    rc = main(["region", str(p), "--json", "--search-budget", "60", "--plot", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["kind"] == "region" and out["r_cert"] > 0
    assert (tmp_path / "region.png").exists()
    assert out["work"]["simulated_initial_states"] <= 61


def test_certify_region_adds_the_one_line_summary(tmp_path, capsys):
    """``certify --region`` (issue #26 item 3): the JSON carries the region document and the
    report a section with the one-line summary of both radii (one run, JSON and report)."""
    p = tmp_path / "two.toml"
    p.write_text(TWO)
    rep = tmp_path / "r" / "two.md"
    rc = main(["certify", str(p), "--region", "--json", "--quiet", "--report", str(rep)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["region"]["kind"] == "region"
    import jsonschema
    from bearcert.output.outschema import output_schema

    jsonschema.Draft202012Validator(output_schema("certificate")).validate(out)
    reg = out["region"]
    assert reg["r_cert"] > 0 and reg["r_fals"] is not None and reg["r_fals"] > reg["r_cert"]
    md = rep.read_text()
    assert "## Region of initial conditions" in md and "--region" in md
    assert f"r\\_cert = {reg['r_cert']:.4g}" in md and f"r\\_fals = {reg['r_fals']:.4g}" in md


def test_sweep_of_initial_conditions_reports_the_certified_radius():
    """``sweep --ics`` on the spec's own gains (issue #26 item 3): the certified radius of the
    sampled ball is in the summary and the JSON (a proof, the validated route from the box),
    next to the sampled estimate (labelled as such); with a gain grid it is not computed."""
    from bearcert.certificate.sweep import sweep
    from bearcert.output.design import sweep_json, sweep_text

    spec = bearcert.load_spec(TWO)
    res = sweep(spec, ics=2, radius=0.2, seed=1, tf=10.0, serial=True)
    assert res.roa_certified is not None and 0 < res.roa_certified <= 0.2
    text = sweep_text(res)
    assert (
        f"certified region of attraction radius (proof: the validated route from the box of initial states): {res.roa_certified:.4g}"
        in text
    )
    assert "estimated region of attraction radius (sampled, not a bound)" in text
    assert sweep_json(res)["roa_radius_certified"] == res.roa_certified
    grid = sweep(spec, kp=(3.0,), kd=(10.0,), ics=1, radius=0.2, seed=1, tf=10.0, serial=True)
    assert grid.roa_certified is None and "gain grid" in grid.roa_certified_detail
