"""Scale (issue #17): per-follower work on the follower's own edges, batched windows and SDPs give
the same numbers as the direct computations; the distance range of a breathing motion."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from bearcert import examples
from bearcert.certificate.pecert import sdp_starts, window_averages_by_quadrature
from bearcert.model.geometry import proj
from bearcert.model.pe import (
    closed_form_levels,
    default_window,
    pe_closed_form,
    similarity_window_map,
)
from bearcert.model.sdp import c_sdp, pe_sdp
from bearcert.model.sdp_batch import c_sdp_batch, pe_sdp_batch
from bearcert.model.trajectory import DesiredTrajectory

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))


@pytest.mark.parametrize("name", ["breathing-pyramid", "lff-5", "orbit-expr"])
def test_edge_states_match_agent_differences(name: str) -> None:
    tr = DesiredTrajectory(examples.load(name))
    ts = np.linspace(0.0, 9.0, 37)
    P, V, U = tr.states(ts)  # every agent, then differences: the direct computation
    ii = [tr.index[e.i] for e in tr.edges]
    jj = [tr.index[e.j] for e in tr.edges]
    got = tr.relative_states(ts, tr.edges, 3)
    for want, have in zip((P, V, U), got):
        np.testing.assert_allclose(have, want[:, jj] - want[:, ii], rtol=1e-12, atol=1e-12)
    a = tr.spec.followers[-1].id
    assert [e.j for e in tr.edges_of(a)] == list(tr.spec.agent(a).neighbors)


def test_breathing_distance_range_is_the_sampled_one() -> None:
    # ||p_ij*(t)|| = s(t) ||p_ij*(0)|| with s in [1.2, 1.8] (mean 1.5, amplitude 0.3): sampled
    # from the agents' positions over many scale periods, independent of distance_range
    tr = DesiredTrajectory(examples.load("breathing-pyramid"))
    ts = np.linspace(0.0, 200.0, 40001)
    P = tr.positions(ts)
    for e in tr.edges:
        d = np.linalg.norm(P[:, tr.index[e.j]] - P[:, tr.index[e.i]], axis=-1)
        lo, hi = tr.distance_range(e)
        assert lo <= d.min() + 1e-9 and hi >= d.max() - 1e-9
        assert abs(lo - d.min()) < 1e-6 * hi and abs(hi - d.max()) < 1e-6 * hi


@pytest.mark.parametrize("name", ["paper-pyramid", "lff-5", "static-pyramid"])
def test_batched_windows_equal_one_by_one(name: str) -> None:
    tr = DesiredTrajectory(examples.load(name))
    windows = [0.3, 1.0, 2.5, 7.0, 13.0]
    for a in tr.spec.followers:
        got = closed_form_levels(tr, a.id, windows)
        want = [pe_closed_form(tr, a.id, T).lower for T in windows]
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-14)


def test_window_map_equals_quadrature_of_the_bearings() -> None:
    tr = DesiredTrajectory(examples.load("lff-5"))
    T = default_window(tr)
    starts = sdp_starts(tr, T)
    L = similarity_window_map(tr, T, starts)
    for a in tr.spec.followers:
        m0 = proj(tr.bearings(np.zeros(1), tr.edges_of(a.id))[0]).sum(axis=0)
        want = window_averages_by_quadrature(tr, a.id, T, starts)
        np.testing.assert_allclose((L @ m0.reshape(9)).reshape(-1, 3, 3), want, atol=1e-13)


def test_batched_sdps_agree_with_single_problems() -> None:
    rng = np.random.default_rng(3)
    avs = []
    for _ in range(40):  # random PSD stacks with known minimum eigenvalue
        X = rng.normal(size=(6, 3, 3))
        avs.append(np.einsum("kij,klj->kil", X, X) / 3 + 0.2 * np.eye(3))
    batch = pe_sdp_batch(avs)
    for a, b in zip(avs[:5], batch[:5]):
        assert b.certified and abs(b.value - pe_sdp(a).value) < 1e-6
    for a, b in zip(avs, batch):
        assert b.certified and abs(b.value - np.linalg.eigvalsh(a).min()) < 1e-6
    # c: minimise c s.t. c Q - W >= 0; reference = largest generalised eigenvalue, by hand
    Q = [np.array([[0.0, 0], [0, 4.0]]), np.array([[1.0, 0.3], [0.3, 4.0]])]
    W = [np.array([[0.0, 0], [0, 2.0]]), np.array([[2.0, 1.0], [1.0, 2.0]])]
    ref = max(
        float(np.max(np.linalg.eigvals(np.linalg.solve(Q[1], W[1])).real)), W[0][1, 1] / Q[0][1, 1]
    )
    got = c_sdp_batch([(Q, W)] * 3)
    assert all(r.certified and abs(r.value - ref) < 1e-6 for r in got)
    assert abs(c_sdp(Q, W).value - ref) < 1e-6


def test_scale_generator_is_valid_and_pe_runs_at_200() -> None:
    from bearcert.certificate.pecert import analyse_pe
    from bench_scale import scale_spec

    spec = scale_spec(200)
    assert len(spec.agents) == 200
    _, rows = analyse_pe(spec)
    assert len(rows) == 199 and all(r.level.lower > 0 for r in rows)
    assert sum(r.sdp.certified for r in rows) >= 195


def test_structure_order_is_networkx_lexicographic_order() -> None:
    import networkx as nx
    from bearcert.model.graph import check_structure
    from bearcert.spec import Spec
    from bench_scale import scale_dict

    for seed in range(3):
        d = scale_dict(60, seed)
        # shuffle the ids so that id order and spec order differ
        perm = np.random.default_rng(seed).permutation(60) + 1
        for a in d["agent"]:
            a["id"] = int(perm[a["id"] - 1])
            if "neighbors" in a:
                a["neighbors"] = sorted(int(perm[j - 1]) for j in a["neighbors"])
        spec = Spec.from_dict(d)
        g = nx.DiGraph()
        g.add_nodes_from(a.id for a in spec.agents)
        g.add_edges_from((a.id, j) for a in spec.agents for j in a.neighbors)
        want = tuple(nx.lexicographical_topological_sort(g.reverse(), key=lambda n: n))
        st = check_structure(spec)
        assert st.leader_follower and st.order == want


def test_rigidity_is_capped_with_a_stated_note() -> None:
    from bearcert.certificate.check import run_check
    from bearcert.model.rigidity import DENSE_MAX_AGENTS
    from bench_scale import scale_spec

    res = run_check(scale_spec(DENSE_MAX_AGENTS + 1))
    assert res.ok and res.rigidity is None and str(DENSE_MAX_AGENTS) in res.rigidity_note
    small = run_check(examples.load("paper-pyramid"))
    assert small.rigidity is not None and small.rigidity_note is None


@pytest.mark.slow
def test_certify_1000_agents_end_to_end() -> None:
    """Issue #17: a 1,000-agent formation certifies end to end (validated route skipped) without a
    MemoryError or internal error, one verdict for every follower; PE holds for all of them."""
    import resource

    from bearcert.certificate.certify import certify
    from bearcert.status import Verdict
    from bench_scale import scale_spec

    cert = certify(scale_spec(1000), tf=30.0, routes=())
    assert cert.verdict in (Verdict.SUPPORTED, Verdict.CERTIFIED, Verdict.INCONCLUSIVE)
    assert len(cert.agents) == 999 and all(r.mu > 0 for r in cert.agents)
    assert cert.sim is not None and cert.sim.closed.t[-1] == pytest.approx(30.0)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss < 2 * 1024 * 1024  # KiB: < 2 GiB


def test_progress_bars_off_without_a_terminal_and_when_quiet(capsys) -> None:
    from bearcert.model import progress

    items = list(range(500))
    assert progress.bar(items, "x") is items  # pytest's stderr is not a terminal
    progress.configure(force=True)
    try:
        assert list(progress.bar(items, "x")) == items
        assert progress.bar(items[:10], "x") == items[:10]  # short loops: never a bar
        progress.configure(quiet=True)
        assert progress.bar(items, "x") is items
    finally:
        progress.configure(quiet=False, force=False)
    assert capsys.readouterr().out == ""  # never on stdout
