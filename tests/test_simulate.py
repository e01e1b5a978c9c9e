"""Simulator, estimator, decay measurement and the cross-check (issue #6)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from bearcert import examples
from bearcert.certificate.crosscheck import cross_check
from bearcert.certificate.ratecert import analyse_rates
from bearcert.certificate.simcert import run_simulation
from bearcert.cli import main
from bearcert.errors import CollisionError, CrossCheckError
from bearcert.model.simulate import ClosedLoop, measure_decay, simulate
from bearcert.spec import parse_spec

from .helpers import two_agent_spec

COLLIDE = two_agent_spec(rate="0.0", position="[0, 0.5, 0]", velocity="[0, -30, 0]", name="collide")


@pytest.fixture(scope="module")
def pyramid():
    spec = examples.load("paper-pyramid")
    return run_simulation(spec)  # default horizon: 10 / slowest exact local rate


def test_agent2_fastest_agent4_slowest(pyramid) -> None:
    settle = {
        c.agent: measure_decay(
            pyramid.closed.t, pyramid.closed.edge_error(c.agent, c.agent - 1)
        ).settling
        for c in pyramid.checks
    }
    assert settle[2] < settle[3] < settle[4]
    rates = {c.agent: c.measured_closed for c in pyramid.checks}
    assert rates[4] < min(rates[2], rates[3])


def test_measured_rates_agree_with_exact_local_rates(pyramid) -> None:
    for c in pyramid.checks:
        assert c.local_agreement is not None and c.local_agreement < 0.10, (
            c.agent,
            c.measured_unforced,
            c.exact_local,
        )


def test_envelopes_hold_and_are_checked(pyramid) -> None:
    assert all(c.envelope_ok and 0 < c.worst_ratio <= 1 for c in pyramid.checks)


def test_estimator_converges(pyramid) -> None:
    # Theorem 1: the estimate converges; agents 2 and 3 are already exact to 1e-9 at the end
    assert pyramid.estimator_final[2] < 1e-9 and pyramid.estimator_final[3] < 1e-9
    assert pyramid.estimator_rate[4] is not None and pyramid.estimator_rate[4] > 0


def test_broken_control_law_is_caught() -> None:
    spec = examples.load("paper-pyramid")
    _, rows = analyse_rates(spec)
    bad = simulate(spec, 20.0, mode="unforced", control_sign=-1.0)
    with pytest.raises(CrossCheckError, match="envelope violated"):
        cross_check(rows, bad, None)


def test_collision_message_and_exit_1(tmp_path, capsys) -> None:
    with pytest.raises(CollisionError) as info:
        simulate(parse_spec(COLLIDE), 5.0)
    assert (info.value.i, info.value.j) == (2, 1) and 0 < info.value.t < 0.1
    p = tmp_path / "c.toml"
    p.write_text(COLLIDE)
    assert main(["simulate", str(p), "--tf", "5"]) == 1
    err = capsys.readouterr().err
    assert "Assumption 3 violated: agents 2 and 1 meet" in err and "Traceback" not in err


def test_vectorised_rhs_matches_a_per_agent_loop() -> None:
    spec = examples.load("lff-5")
    cl = ClosedLoop(spec)
    y = cl.initial_state() + np.random.default_rng(0).normal(
        scale=0.1, size=cl.initial_state().shape
    )
    t = 1.7
    p, v, _ = cl.split(y)
    ps, vs, us = cl.traj.states_at(t)
    idx = cl.traj.index
    u = np.array(us)
    for a in spec.followers:  # eq. [eq:ui], written agent by agent
        i = idx[a.id]
        for j_id in a.neighbors:
            j = idx[j_id]
            g = (p[j] - p[i]) / np.linalg.norm(p[j] - p[i])
            pstar = ps[j] - ps[i]
            u[i] += -float(a.kp) * (np.eye(3) - np.outer(g, g)) @ pstar + float(a.kd) * (
                (v[j] - v[i]) - (vs[j] - vs[i])
            )
    got = cl.rhs(t, y)
    np.testing.assert_allclose(got[3 * cl.n :], u.ravel(), rtol=1e-12, atol=1e-12)


def test_simulate_cli_json_and_plots(tmp_path, capsys) -> None:
    assert (
        main(["simulate", "--example", "lff-5", "--tf", "30", "--json", "--plot", str(tmp_path)])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert [f["id"] for f in out["followers"]] == [2, 3, 4, 5]
    assert all(f["envelope_holds"] for f in out["followers"])
    pngs = sorted(x.name for x in tmp_path.iterdir())
    assert pngs == ["lff-5-errors.png", "lff-5-trajectories.png", "lff-5-unforced.png"]
    assert all((tmp_path / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in pngs)


def test_default_tolerances_resolve_every_agent() -> None:
    """solve_ivp's RMS error norm could hide one agent's error: compare every edge, in max norm,
    against a run with 100x tighter tolerances."""
    spec = examples.load("lff-5")
    a = simulate(spec, 20.0, samples=401)
    b = simulate(spec, 20.0, samples=401, rtol=1e-10, atol=1e-12)
    scale = np.maximum(b.edge_errors, 1e-6)
    assert np.max(np.abs(a.edge_errors - b.edge_errors) / scale) < 1e-4
    assert np.max(np.abs(a.p - b.p)) < 1e-6


@pytest.mark.parametrize("name", ["paper-pyramid", "breathing-pyramid", "orbit-expr"])
def test_edge_space_desired_states_match_agent_space(name: str) -> None:
    cl = ClosedLoop(examples.load(name))
    for t in (0.0, 1.3, 7.7):
        ps, vs, us = cl.traj.states_at(t)
        a, b, c = cl.traj.edge_states_at(t, cl.diff)
        np.testing.assert_allclose(a, cl.diff @ ps, atol=1e-12)
        np.testing.assert_allclose(b, cl.diff @ vs, atol=1e-12)
        np.testing.assert_allclose(c, us, atol=1e-12)


def test_estimator_error_recorded_without_states() -> None:
    """The per-agent estimator error kept during the run (certify's source when the states are not
    stored, issue #17) equals ||p^_i - p_i|| computed from the stored states."""
    from bearcert import examples
    from bearcert.model.simulate import simulate

    spec = examples.load("paper-pyramid")
    full = simulate(spec, 5.0, samples=201, estimator=True)
    lean = simulate(spec, 5.0, samples=201, estimator=True, store_states=False)
    ref = np.linalg.norm(full.p_hat - full.p, axis=-1)
    np.testing.assert_allclose(full.estimator_error, ref, rtol=1e-12, atol=1e-15)
    assert lean.p is None and lean.p_hat is None
    np.testing.assert_array_equal(lean.estimator_error, full.estimator_error)
    np.testing.assert_array_equal(lean.edge_errors, full.edge_errors)
    assert ref[0, 1:].max() > 0.1 and ref[-1, 1:].max() < ref[0, 1:].max()  # it does decay


@pytest.mark.parametrize("name", ["paper-pyramid", "breathing-pyramid", "orbit-expr", "lff-5"])
@pytest.mark.parametrize("mode", ["closed-loop", "unforced"])
@pytest.mark.parametrize("estimator", [False, True])
def test_small_formation_fast_path_matches_generic_rhs(name: str, mode: str, estimator: bool) -> None:
    """The fused right-hand side (fastrhs.py, issue #27) against the generic vectorised one, which
    the per-agent loop above checks; both edge terms and y' at several times and states."""
    cl = ClosedLoop(examples.load(name), mode=mode, estimator=estimator)
    assert cl._small is not None
    y0 = cl.initial_state()
    rng = np.random.default_rng(3)
    for t in (0.0, 1.3, 7.7, 123.4):
        y = y0 + rng.normal(scale=0.2, size=y0.shape)
        np.testing.assert_allclose(cl.rhs(t, y), cl.rhs_generic(t, y), rtol=1e-12, atol=1e-12)
    bad = ClosedLoop(examples.load(name), mode=mode, control_sign=-1.0)
    y = bad.initial_state()
    np.testing.assert_allclose(bad.rhs(0.5, y), bad.rhs_generic(0.5, y), rtol=1e-12, atol=1e-12)
    # the edge terms the run records (edge errors, the meeting check) from both paths
    generic = ClosedLoop(examples.load(name), mode=mode, estimator=estimator)
    generic._small = None
    for t in (0.0, 4.2):
        y = y0 + rng.normal(scale=0.2, size=y0.shape)
        for a, b in zip(cl.edge_terms(t, y), generic.edge_terms(t, y), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_translating_motion_fast_path_matches_generic() -> None:
    spec = parse_spec(
        two_agent_spec(
            extra_motion='scale = { kind = "sinusoidal", mean = 1.5, amplitude = 0.3, frequency = 0.7 }\n'
            'translation = { kind = "sinusoidal", value = [1, 2, 3], amplitude = [0.5, 0, 0.2], frequency = 0.3 }'
        )
    )
    for mode in ("closed-loop", "unforced"):
        cl = ClosedLoop(spec, mode=mode)
        y = cl.initial_state() + 0.1
        for t in (0.0, 2.1, 9.0):
            np.testing.assert_allclose(cl.rhs(t, y), cl.rhs_generic(t, y), rtol=1e-12, atol=1e-12)


def test_numerical_error_bound_holds_against_a_tight_reference() -> None:
    """The cross-check's allowance for the integrator's global error (crosscheck.py,
    SIM_GLOBAL_ERROR_FACTOR) bounds the difference to a run 1000x tighter, in every edge error of
    the unforced run (what the envelope check compares) over the paper example's transient."""
    from bearcert.certificate.crosscheck import numerical_error_bound

    spec = examples.load("paper-pyramid")
    a = simulate(spec, 60.0, samples=601, mode="unforced", store_states=False)
    b = simulate(spec, 60.0, samples=601, mode="unforced", rtol=1e-11, atol=1e-13, store_states=False)
    for i, j in a.edges:
        gap = np.abs(a.edge_error(i, j) - b.edge_error(i, j))
        bound = numerical_error_bound(a, i)
        assert np.all(gap <= bound), (i, float(np.max(gap / bound)))
        assert np.max(gap) > 0  # the runs differ: the check is not vacuous
