"""Issue #29 items 4 and 5: the sensing-graph figure shows every edge, and the follower figures
agree with the certificate.  Asserted on the matplotlib Artists (not on pixels); the expected
depths, edges and times are computed here from the spec text or the fake inputs."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from bearcert.output import followerfig, graphfig
from bearcert.spec import parse_spec
from matplotlib.patches import FancyArrowPatch


def dag_text(nb: dict[int, list[int]], name: str = "dag") -> str:
    lines = [f'name = "{name}"', "[motion]", "rotation = { axis = [0, 0, 1], rate = 0.4 }"]
    for k in sorted(nb):
        p = [round(1.5 * math.cos(0.9 * k), 6), round(1.5 * math.sin(0.9 * k), 6), 0.35 * k]
        lines += ["[[agent]]", f"id = {k}", f"desired = {p}"]
        if nb[k]:
            lines += [f"neighbors = {nb[k]}", f"kp = {1.0 / len(nb[k])}", "kd = 5.0"]
    return "\n".join(lines) + "\n"


TRI = {1: [], 2: [1], 3: [1, 2]}  # a follower sensing [1, 2]: must not look like a chain
TEN = {1: [], 2: [1], 3: [1, 2], 4: [3], 5: [2, 4], 6: [1, 5], 7: [6], 8: [3, 7], 9: [2, 8],
       10: [1, 9]}  # fmt: skip
WIDE = {1: [], 2: [1], 3: [1], 4: [1], 5: [2, 3], 6: [3, 4], 7: [1, 5, 6], 8: [2, 7]}


def longest_path_depth(nb: dict[int, list[int]]) -> dict[int, int]:
    out: dict[int, int] = {}

    def d(i: int) -> int:
        if i not in out:
            out[i] = 0 if not nb[i] else 1 + max(d(j) for j in nb[i])
        return out[i]

    for i in nb:
        d(i)
    return out


def _nodes(fig):
    """Node centres (display px) by label, and the marker radius (px), read from the Artists."""
    ax = fig.axes[0]
    fig.canvas.draw()
    coll = ax.collections[0]
    centres = ax.transData.transform(coll.get_offsets())
    labels = {int(t.get_text()): t.get_position() for t in ax.texts}
    by_id = {i: ax.transData.transform(np.asarray(p)) for i, p in labels.items()}
    assert len(by_id) == len(centres)
    radius = np.sqrt(coll.get_sizes()[0]) / 2 * fig.dpi / 72
    return by_id, radius


def _arrow_paths(fig) -> list[np.ndarray]:
    ax = fig.axes[0]
    out = []
    for p in ax.patches:
        if isinstance(p, FancyArrowPatch):
            path = p.get_path().transformed(p.get_transform())
            s = np.linspace(0.0, 1.0, 30)
            pts = [seg(s) for seg, _code in path.iter_bezier()]
            out.append(np.vstack([np.atleast_2d(q) for q in pts]))
    return out


@pytest.mark.parametrize("nb", [TRI, TEN, WIDE], ids=["tri", "ten", "wide"])
def test_graph_every_edge_visible_and_layered_by_depth(nb) -> None:
    spec = parse_spec(dag_text(nb))
    fig, _pos, _bends = graphfig.build_graph_figure(spec)
    centres, radius = _nodes(fig)
    depth = longest_path_depth(nb)
    # columns by topological depth: same depth <=> same x
    xs = {i: round(float(c[0]), 3) for i, c in centres.items()}
    for i in nb:
        for j in nb:
            assert (xs[i] == xs[j]) == (depth[i] == depth[j]), (i, j)
            if depth[i] < depth[j]:
                assert xs[i] < xs[j]
    edges = [(i, j) for i in nb for j in nb[i]]
    paths = _arrow_paths(fig)
    assert len(paths) == len(edges)
    for path in paths:
        start, end = path[0], path[-1]  # the shaft's tail, the arrowhead's last point
        # the two nodes the arrow joins are the ones nearest to its ends
        a = min(centres, key=lambda k: np.hypot(*(centres[k] - start)))
        b = min(centres, key=lambda k: np.hypot(*(centres[k] - end)))
        assert (a, b) in edges or (b, a) in edges
        for k, c in centres.items():
            if k in (a, b):
                continue
            gap = np.hypot(*(path - c).T).min()
            assert gap > radius, f"edge {a}->{b} passes over node {k} ({gap:.1f} px)"


def test_graph_title_is_not_cut() -> None:
    fig, _pos, _bends = graphfig.build_graph_figure(parse_spec(dag_text(TRI, "a-name")))
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    title = fig._suptitle
    box = title.get_window_extent(r)
    assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1
    assert fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1
    assert "a-name" in title.get_text() and "leader" in title.get_text()


# ----------------------------------------------------------------------------- follower figure
T_END = 100.0
ENTRY = 400.0  # after the end of the run, as the paper example's follower 4 (363 s vs 300 s)


def _sim() -> SimpleNamespace:
    t = np.linspace(0.0, T_END, 1001)
    noise = 1e-11 * (1.5 + np.sin(37 * t))  # an integrator's noise floor
    err = 2.0 * np.exp(-0.3 * t) + noise
    return SimpleNamespace(
        t=t,
        ids=[1, 2],
        edges=[(2, 1)],
        edge_errors=err[:, None],
        edge_error=lambda i, j: err,
        index_of=lambda a: a - 1,
        agent_scale=np.ones((len(t), 2)),
        rtol=1e-8,
        atol=1e-10,
    )


def _agent(tightened: bool = True) -> SimpleNamespace:
    return SimpleNamespace(
        id=2,
        neighbors=[1],
        overshoot_tightened=1.2 if tightened else None,
        overshoot_as_printed=None,
        rate=SimpleNamespace(tightened=0.01 if tightened else None, as_printed=None,
                             exact_local=0.3),
    )  # fmt: skip


def _validated() -> SimpleNamespace:
    pieces_t = tuple(float(x) for x in np.linspace(0.0, ENTRY, 41))
    bound = tuple(float(2.2 * math.exp(-0.3 * t)) for t in pieces_t[:-1])
    env = SimpleNamespace(edge=(2, 1), constant=50.0, rate=0.05)
    return SimpleNamespace(
        followers={2: SimpleNamespace(envelopes=(env,))},
        pieces_t=pieces_t,
        pieces_bound={(2, 1): bound},
    )


def _lines(ax):
    return [ln for ln in ax.lines if len(ln.get_xdata()) > 2]


def _texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_follower_simulated_curve_stops_at_the_integrator_resolution() -> None:
    fig = followerfig.build_follower_figure(_sim(), _agent(), None, "fake")
    ax = fig.axes[0]
    sim = [ln for ln in _lines(ax) if ln.get_linestyle() == "-"]
    assert len(sim) == 1
    y = np.asarray(sim[0].get_ydata())
    # closed form of the resolution for agent_scale 1: 2 sqrt(6) 10 (1e-8 + 1e-10)
    floor = 2 * math.sqrt(6) * 10 * (1e-8 + 1e-10)
    assert y.min() > floor
    t_floor = math.log(2.0 / floor) / 0.3  # where 2 exp(-0.3 t) reaches it
    assert abs(float(np.asarray(sim[0].get_xdata()).max()) - t_floor) < 0.2
    assert "below the integrator's resolution" in _texts(ax)
    # nothing validated was given: no certified bound, no t_entry in the legend
    assert not [t for t in _texts(ax) if "certified" in t or "t_entry" in t]


def test_follower_figure_draws_the_enclosure_before_entry_and_envelope_after() -> None:
    fig = followerfig.build_follower_figure(_sim(), _agent(), _validated(), "fake")
    ax = fig.axes[0]
    assert ax.get_xlim()[1] > ENTRY  # the envelope after entry is on the axes
    lines = _lines(ax)
    encl = [ln for ln in lines if ln.get_drawstyle() == "steps-post"]
    env = [ln for ln in lines if ln.get_linestyle() == "-."]
    assert len(encl) == 1 and len(env) == 1
    xe = np.asarray(encl[0].get_xdata())
    assert xe.min() == 0.0 and xe.max() == pytest.approx(ENTRY)
    xv, yv = np.asarray(env[0].get_xdata()), np.asarray(env[0].get_ydata())
    assert xv.min() >= ENTRY and xv.max() <= ax.get_xlim()[1] and len(xv) > 10
    np.testing.assert_allclose(yv, 50.0 * np.exp(-0.05 * xv), rtol=1e-12)
    # no line joins the enclosure (before entry) to the envelope (after it): no vertical jump
    for ln in lines:
        x = np.asarray(ln.get_xdata())
        assert not (x.min() < ENTRY - 1 and x.max() > ENTRY + 1 and ln.get_linestyle() == "-.")
    # t_entry is marked by a vertical line at ENTRY and named in the legend
    vlines = [ln for ln in ax.lines if len(set(np.asarray(ln.get_xdata(), float))) == 1]
    assert [float(ln.get_xdata()[0]) for ln in vlines] == [pytest.approx(ENTRY)]
    texts = _texts(ax)
    assert "certified bound before t_entry (enclosure)" in texts
    assert "certified envelope after t_entry (validated)" in texts
    assert "t_entry: region entered" in texts
    assert any("400 s" in t.get_text() for t in ax.texts)


def test_follower_legend_lists_only_what_is_drawn() -> None:
    fig = followerfig.build_follower_figure(_sim(), _agent(tightened=False), None, "fake")
    ax = fig.axes[0]
    texts = _texts(ax)
    assert not [t for t in texts if "Theorem 3" in t]
    assert {ln.get_linestyle() for ln in _lines(ax)} == {"-"}
    fig2 = followerfig.build_follower_figure(_sim(), _agent(), None, "fake")
    assert "Theorem 3 tightened (unforced system)" in _texts(fig2.axes[0])
    assert "Theorem 3 as printed (unforced system)" not in _texts(fig2.axes[0])


def test_follower_figures_say_which_followers_they_show() -> None:
    agents = [
        SimpleNamespace(id=k, rate=SimpleNamespace(exact_local=1.0 / k)) for k in range(2, 32)
    ]
    cert = SimpleNamespace(agents=agents)
    shown, words = followerfig.shown_followers(cert)
    assert [a.id for a in shown] == list(range(31, 31 - followerfig.FIGURES_MAX, -1))
    assert words == f"one of the {followerfig.FIGURES_MAX} slowest of 30 followers"
    few, none = followerfig.shown_followers(SimpleNamespace(agents=agents[:3]))
    assert len(few) == 3 and none == ""


def test_trajectory_colours_do_not_repeat_past_nine_agents() -> None:
    from bearcert.output import figures
    from matplotlib.colors import to_rgba

    n = 15
    t = np.linspace(0, 5, 10)
    p = np.zeros((len(t), n, 3)) + np.arange(n)[None, :, None]
    sim = SimpleNamespace(
        t=t, edges=[(k, k - 1) for k in range(2, n + 1)], ids=list(range(1, n + 1)), p=p
    )
    fig = figures.build_trajectory_figure(sim, p, "fifteen")
    handles = fig.legends[0].legend_handles[:n]
    assert len({to_rgba(h.get_color()) for h in handles}) == n
