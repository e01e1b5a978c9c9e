"""Issue #15: legends and labels of the error figures (``*-errors.png``, ``*-unforced.png``) and of
the 3-D trajectory figure, asserted on the matplotlib Artists (not on pixels).

A generated formation of 12 agents (ids up to 12, so edges such as (11, 10)) is simulated once;
the legend must have one entry per follower (colour) plus one per line style (simulated error,
Theorem 3 envelope as printed / tightened), sit where it covers no data line, and name the edges
as ``x~(11,10)``.  The expected ids, edges and counts are read from the spec text here, not from
the code under test.
"""

from __future__ import annotations

import math
import re
import tomllib
from types import SimpleNamespace

import numpy as np
import pytest
from bearcert.output import figures
from bearcert.spec import parse_spec
from matplotlib.colors import to_rgba
from matplotlib.transforms import Bbox

N = 12


def twelve_text(n: int = N) -> str:
    """Agents 1..n on a helix; agent k senses k-1, and every third one also k-2."""
    lines = ['name = "twelve"', "[motion]", "rotation = { axis = [0, 0, 1], rate = 0.4 }"]
    for k in range(1, n + 1):
        p = [round(1.5 * math.cos(0.9 * k), 6), round(1.5 * math.sin(0.9 * k), 6), 0.35 * k]
        lines += ["[[agent]]", f"id = {k}", f"desired = {p}"]
        if k > 1:
            nb = [k - 1] if k % 3 else [k - 2, k - 1]
            kp, kd = ("3.0", "10.0") if len(nb) == 1 else ("1.5", "5.0")
            start = [round(x + 0.2 * (-1) ** k, 6) for x in p]
            lines += [f"neighbors = {nb}", f"kp = {kp}", f"kd = {kd}", f"position = {start}"]
    return "\n".join(lines) + "\n"


RAW = tomllib.loads(twelve_text())
NEIGHBORS = {a["id"]: a.get("neighbors", []) for a in RAW["agent"]}
FOLLOWERS = sorted(i for i, nb in NEIGHBORS.items() if nb)
EDGES = {(i, j) for i, nb in NEIGHBORS.items() for j in nb}
AMBIGUOUS = re.compile(r"x~_?\d{3,}")  # e.g. x~1110 or x~_1110


@pytest.fixture(scope="module")
def rep():
    from bearcert.certificate.simcert import run_simulation

    return run_simulation(parse_spec(twelve_text()), tf=8.0, samples=401)


def _texts(legend) -> list[str]:
    return [t.get_text() for t in legend.get_texts()]


def _no_overlap(fig, legend, ax) -> None:
    """The legend lies inside the figure and overlaps neither the axes nor any data line."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    leg = legend.get_window_extent(r)
    box = fig.bbox
    assert box.x0 <= leg.x0 and leg.x1 <= box.x1 and box.y0 <= leg.y0 and leg.y1 <= box.y1
    assert not leg.overlaps(ax.get_window_extent(r))
    for line in ax.lines:
        seen = Bbox.intersection(line.get_window_extent(r), ax.get_window_extent(r))
        if seen is not None:
            assert not leg.overlaps(seen), line


def test_the_generated_formation_has_two_digit_ids() -> None:
    assert len(RAW["agent"]) == N and (11, 10) in EDGES and (12, 10) in EDGES


def test_unforced_error_figure_legend(rep) -> None:
    env = figures.envelopes_for(rep)
    styles = {"simulated"} | {label for rows in env.values() for label, *_ in rows}
    assert styles == {"simulated", "as printed", "tightened"}  # both envelopes exist here
    fig = figures.build_error_figure(rep.unforced, env, "twelve")
    ax = fig.axes[0]
    legend = ax.get_legend()
    texts = _texts(legend)
    assert len(texts) == len(FOLLOWERS) + len(styles) == 14
    entries = {int(m.group(1)): t for t in texts if (m := re.match(r"agent (\d+): ", t))}
    assert sorted(entries) == FOLLOWERS  # one entry per follower, nothing per line
    for i in FOLLOWERS:
        assert sorted(re.findall(r"x~\((\d+),(\d+)\)", entries[i])) == sorted(
            (str(i), str(j)) for j in NEIGHBORS[i]
        )
    assert {t for t in texts if not t.startswith("agent ")} == {
        "simulated ||x~(i,j)(t)||",
        "Theorem 3 envelope, as printed",
        "Theorem 3 envelope, tightened",
    }
    # the styles are explained once, the colours are the agents'
    handles = legend.legend_handles
    agent_colours = [
        to_rgba(h.get_color()) for h, t in zip(handles, texts) if t.startswith("agent")
    ]
    assert len(set(agent_colours)) == len(FOLLOWERS)
    by_style: dict[str, int] = {}
    for line in ax.lines:
        assert to_rgba(line.get_color()) in agent_colours
        by_style[line.get_linestyle()] = by_style.get(line.get_linestyle(), 0) + 1
    assert by_style == {"-": len(EDGES), ":": len(FOLLOWERS), "--": len(FOLLOWERS)}
    _no_overlap(fig, legend, ax)


def test_closed_loop_error_figure_legend(rep) -> None:
    fig = figures.build_error_figure(rep.closed, {}, "twelve")
    ax = fig.axes[0]
    texts = _texts(ax.get_legend())
    assert len(texts) == len(FOLLOWERS) + 1
    assert texts[-1] == "simulated ||x~(i,j)(t)||"
    assert {line.get_linestyle() for line in ax.lines} == {"-"} and len(ax.lines) == len(EDGES)
    _no_overlap(fig, ax.get_legend(), ax)


def test_labels_are_unambiguous_past_agent_9(rep) -> None:
    fig = figures.build_error_figure(rep.unforced, figures.envelopes_for(rep), "twelve")
    ax = fig.axes[0]
    words = _texts(ax.get_legend()) + [ax.get_ylabel(), ax.get_title()]
    joined = " | ".join(words)
    for edge in ("x~(11,10)", "x~(12,10)", "x~(12,11)", "x~(10,9)"):
        assert edge in joined
    assert not AMBIGUOUS.search(joined), joined
    assert "x~(i,j)" in ax.get_ylabel()


def test_trajectory_figure_legend_names_desired_paths_and_edges(rep) -> None:
    desired = rep.traj.positions(rep.closed.t)
    fig = figures.build_trajectory_figure(rep.closed, desired, "twelve")
    ax = fig.axes[0]
    assert ax.get_legend() is None and len(fig.legends) == 1
    legend = fig.legends[0]
    texts = _texts(legend)
    assert len(texts) == N + 3
    assert texts[:N] == ["agent 1 (leader)"] + [f"agent {k}" for k in range(2, N + 1)]
    assert texts[N:] == [
        "trajectory p_i(t)",
        "desired trajectory p_i*(t)",
        f"sensing edges at t = {rep.closed.t[-1]:.4g} s",
    ]
    dashed = [line for line in ax.lines if line.get_linestyle() == "--"]
    black = [line for line in ax.lines if to_rgba(line.get_color()) == to_rgba("k")]
    assert len(dashed) == N  # one desired path per agent
    assert len(black) == len(EDGES)
    idx = {a: k for k, a in enumerate(rep.closed.ids)}
    final = rep.closed.p[-1]
    ends = {
        tuple(np.round(np.array(line.get_data_3d())[:, q], 9)) for line in black for q in (0, 1)
    }
    for i, j in EDGES:  # every edge is drawn between the final positions of its two agents
        assert (
            tuple(np.round(final[idx[i]], 9)) in ends and tuple(np.round(final[idx[j]], 9)) in ends
        )
    # the legend is beside the 3-D axes: it overlaps nothing the axes draw
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    leg = legend.get_window_extent(r)
    assert not leg.overlaps(ax.get_tightbbox(r))
    assert fig.bbox.x0 <= leg.x0 and leg.x1 <= fig.bbox.x1


def test_write_figures_writes_the_three_pngs_deterministically(rep, tmp_path) -> None:
    a = figures.write_figures(rep, tmp_path / "a", "twelve")
    b = figures.write_figures(rep, tmp_path / "b", "twelve")
    assert [p.name for p in a] == [
        "twelve-errors.png",
        "twelve-unforced.png",
        "twelve-trajectories.png",
    ]
    for p, q in zip(a, b):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert p.read_bytes() == q.read_bytes()


def _fake_sim(n_followers: int) -> SimpleNamespace:
    t = np.linspace(0, 10, 50)
    edges = [(k, k - 1) for k in range(2, n_followers + 2)]
    err = np.exp(-np.outer(t, np.linspace(0.1, 1.0, len(edges))))
    ids = list(range(1, n_followers + 2))
    p = np.zeros((len(t), len(ids), 3)) + np.arange(len(ids))[None, :, None]
    return SimpleNamespace(t=t, edges=edges, edge_errors=err, ids=ids, p=p)


def test_many_agents_share_one_legend_entry_and_stay_readable() -> None:
    n = figures.MAX_LEGEND_AGENTS + 5
    sim = _fake_sim(n)
    fig = figures.build_error_figure(sim, {}, "many")
    ax = fig.axes[0]
    assert _texts(ax.get_legend()) == [f"{n} followers", "simulated ||x~(i,j)(t)||"]
    _no_overlap(fig, ax.get_legend(), ax)
    fig3 = figures.build_trajectory_figure(sim, sim.p, "many")
    assert len(_texts(fig3.legends[0])) == 1 + 3


def test_up_to_the_limit_every_agent_has_its_own_entry_and_colour() -> None:
    n = figures.MAX_LEGEND_AGENTS
    sim = _fake_sim(n)
    fig = figures.build_error_figure(sim, {}, "twenty")
    legend = fig.axes[0].get_legend()
    assert len(_texts(legend)) == n + 1
    colours = {to_rgba(h.get_color()) for h in legend.legend_handles[:n]}
    assert len(colours) == n
    _no_overlap(fig, legend, fig.axes[0])


def test_follower_figure_one_entry_per_edge_and_per_style(rep) -> None:
    """The per-follower figure of the report: agent 12 senses 10 and 11."""
    sim = rep.closed
    a = SimpleNamespace(
        id=12,
        neighbors=NEIGHBORS[12],
        overshoot_tightened=2.0,
        overshoot_as_printed=3.0,
        rate=SimpleNamespace(tightened=0.01, as_printed=0.001),
    )
    envs = tuple(SimpleNamespace(edge=(12, j), constant=5.0, rate=0.1) for j in NEIGHBORS[12])
    v = SimpleNamespace(
        followers={12: SimpleNamespace(envelopes=envs)},
        pieces_t=(0.0, 1.0, 2.0),
        pieces_bound={(12, j): (4.0, 3.0) for j in NEIGHBORS[12]},
    )
    fig = figures.build_follower_figure(sim, a, v, "twelve")
    ax = fig.axes[0]
    texts = _texts(ax.get_legend())
    assert texts == [
        "x~(12,10)",
        "x~(12,11)",
        "simulated (closed loop)",
        "certified bound before t_entry (enclosure)",
        "certified envelope after t_entry (validated)",
        "Theorem 3 tightened (unforced system)",
        "Theorem 3 as printed (unforced system)",
        "t_entry: region entered",
        "below the integrator's resolution",
    ]
    curves = [line for line in ax.lines if len(set(line.get_xdata())) > 1]
    assert {str(line.get_linestyle()) for line in curves} >= {"-", "-.", "--", ":"}
    assert "x~(i,j)" in ax.get_ylabel() and not AMBIGUOUS.search(" ".join(texts))
    _no_overlap(fig, ax.get_legend(), ax)
    v_none = figures.build_follower_figure(sim, a, None, "twelve")
    assert not [t for t in _texts(v_none.axes[0].get_legend()) if "certified" in t]
