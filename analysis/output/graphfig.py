"""The sensing graph as a PNG (issue #29 item 4): agents in columns by topological depth from the
leader (Definition 2: a leader-follower graph is acyclic, so "i senses j" always points to a
smaller depth), arrows i -> j for "agent i measures agent j".  An edge between neighbouring
columns is a straight arrow; an edge that skips a column is curved, with a bend chosen so that it
passes no other agent's node, so every edge of the graph is visible (a follower sensing [1, 2]
does not look like a chain).  The title is wrapped to the figure's width.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

# bulges tried for an edge that skips a column: the arc's distance from the straight line at its
# middle, in layout steps (matplotlib's arc3 "rad" is twice this over the edge's length)
BULGES = (0.35, -0.35, 0.6, -0.6, 0.85, -0.85, 1.2, -1.2)
LABELLED_MAX = 60  # beyond this many agents the nodes are dots without labels
SEARCH_MAX = 400  # beyond this many agents every skipping edge gets the first bend (no search)
_INCH_PER_STEP = 0.9  # one column / one row of the layout, in inches (same scale on both axes)


def depths(spec) -> dict[int, int]:
    """Topological depth of every agent: 0 for the leader, else 1 + the largest depth of the
    agents it senses (longest path to the leader).  A graph with a cycle (not leader-follower)
    keeps depth 0 for the agents on or after the cycle."""
    import networkx as nx

    g = nx.DiGraph()
    g.add_nodes_from(a.id for a in spec.agents)
    g.add_edges_from((a.id, j) for a in spec.agents for j in a.neighbors)
    depth = {n: 0 for n in g.nodes}
    if nx.is_directed_acyclic_graph(g):
        for n in reversed(list(nx.topological_sort(g))):  # sensed agents before their sensors
            for m in g.predecessors(n):
                depth[m] = max(depth[m], depth[n] + 1)
    return depth


def layout(spec) -> dict[int, tuple[float, float]]:
    """Column = depth, rows centred; inside a column the agents are ordered by the mean row of
    the agents they sense (barycentre heuristic), which keeps edges short and few crossings."""
    depth = depths(spec)
    nb = {a.id: list(a.neighbors) for a in spec.agents}
    layers: dict[int, list[int]] = {}
    for n in sorted(depth):
        layers.setdefault(depth[n], []).append(n)
    pos: dict[int, tuple[float, float]] = {}
    for d in sorted(layers):
        nodes = layers[d]
        if d > 0:

            def key(n: int) -> tuple[float, int]:
                ys = [pos[j][1] for j in nb[n] if j in pos]
                return (-float(np.mean(ys)) if ys else 0.0, n)  # rows run top to bottom

            nodes = sorted(nodes, key=key)
        for k, n in enumerate(nodes):
            pos[n] = (float(d), (len(nodes) - 1) / 2 - k)
    return pos


def _arc(p: np.ndarray, q: np.ndarray, rad: float, samples: int = 41) -> np.ndarray:
    """Points of matplotlib's ``arc3`` connection from p to q (a quadratic Bezier whose control
    point is the midpoint moved by rad * (dy, -dx)), in the coordinates of p and q."""
    d = q - p
    c = (p + q) / 2 + rad * np.array([d[1], -d[0]])
    s = np.linspace(0.0, 1.0, samples)[:, None]
    return (1 - s) ** 2 * p + 2 * (1 - s) * s * c + s**2 * q


def clearance(path: np.ndarray, others: np.ndarray) -> float:
    """Smallest distance from the points of ``path`` to the points ``others`` (inf if none)."""
    if len(others) == 0:
        return float("inf")
    diff = path[:, None, :] - others[None, :, :]
    return float(np.sqrt((diff**2).sum(-1)).min())


def choose_bends(
    pos: dict[int, tuple[float, float]], edges: list[tuple[int, int]], radius: float
) -> dict[tuple[int, int], float]:
    """The bend (arc3 ``rad``) of each edge: 0 between neighbouring columns (no node lies strictly
    between two columns), else the first of :data:`BULGES` whose arc keeps ``radius`` away from
    every other node (the one with the largest clearance when none does).  Coordinates are those
    of ``pos``, which are drawn at the same scale on both axes."""
    xy = {n: np.asarray(p, dtype=float) for n, p in pos.items()}
    ids = list(xy)
    pts = np.array([xy[n] for n in ids])
    cols = pts[:, 0]
    out: dict[tuple[int, int], float] = {}
    skipping = 0
    for i, j in edges:
        p, q = xy[i], xy[j]
        if abs(p[0] - q[0]) <= 1.0:
            out[(i, j)] = 0.0
            continue
        length = float(np.hypot(*(q - p)))
        if len(pos) > SEARCH_MAX:
            out[(i, j)] = 2 * BULGES[0] / length
            continue
        lo, hi = sorted((p[0], q[0]))
        mask = (cols > lo - 1) & (cols < hi + 1)
        others = np.array([pts[k] for k in np.flatnonzero(mask) if ids[k] not in (i, j)])
        others = others.reshape(-1, 2)
        # alternate the side the first try bends to, so that long edges do not pile up
        sign = -1.0 if skipping % 2 else 1.0
        skipping += 1
        best, best_gap = sign * 2 * BULGES[0] / length, -1.0
        for rad in (sign * 2 * h / length for h in BULGES):
            gap = clearance(_arc(p, q, rad)[2:-2], others)
            if gap > radius:
                best = rad
                break
            if gap > best_gap:
                best, best_gap = rad, gap
        out[(i, j)] = best
    return out


def build_graph_figure(spec):
    """The sensing-graph figure (not saved); returns (figure, positions, bends)."""
    import networkx as nx

    from .figstyle import _plt

    plt = _plt()
    g = nx.DiGraph()
    g.add_nodes_from(a.id for a in spec.agents)
    edges = [(a.id, j) for a in spec.agents for j in a.neighbors]
    g.add_edges_from(edges)
    leader = spec.leader.id
    pos = layout(spec)
    n = len(spec.agents)
    cols = max(x for x, _ in pos.values()) + 1
    labelled = n <= LABELLED_MAX
    # node radius in layout steps: 500 pt^2 markers at 0.9 inch per step when labelled
    radius = 0.17 if labelled else 0.12
    bends = choose_bends(pos, edges, 1.6 * radius)
    pts = [np.asarray(p) for p in pos.values()]
    pts += [_arc(np.asarray(pos[i]), np.asarray(pos[j]), r) for (i, j), r in bends.items() if r]
    ys = np.vstack(pts)[:, 1]
    y0, y1 = float(ys.min()) - 0.45, float(ys.max()) + 0.45
    x0, x1 = -0.5, cols - 0.5
    # the same number of inches per layout step on both axes (bends are chosen in layout units),
    # shrunk as a whole when the graph is large
    step = min(_INCH_PER_STEP, 11.0 / (x1 - x0), 8.0 / (y1 - y0))
    width, height = max(6.0, step * (x1 - x0)), step * (y1 - y0) + 0.8
    fig = plt.figure(figsize=(width, height))
    ax_w, ax_h = step * (x1 - x0) / width, step * (y1 - y0) / height
    ax = fig.add_axes(((1 - ax_w) / 2, 0.05 / height, ax_w, ax_h))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    node_size = (2 * radius * step * 72) ** 2  # marker area in pt^2 (diameter in points)
    nx.draw_networkx_nodes(
        g,
        pos,
        ax=ax,
        node_color=["#f4a582" if v == leader else "#92c5de" for v in g.nodes],
        node_size=node_size,
    )
    if labelled:
        nx.draw_networkx_labels(g, pos, ax=ax, font_size=8)
    by_bend: dict[float, list[tuple[int, int]]] = {}
    for e in edges:
        by_bend.setdefault(bends[e], []).append(e)
    for rad, group in sorted(by_bend.items()):
        nx.draw_networkx_edges(
            g,
            pos,
            edgelist=group,
            ax=ax,
            arrows=True,
            arrowsize=10,
            node_size=node_size,
            connectionstyle=f"arc3,rad={rad}",
            width=1.0 if labelled else 0.4,
        )
    ax.set_axis_off()
    title = (
        f"{spec.name}: sensing graph, {n} agents in {int(cols)} columns by depth "
        "(arrow i -> j: agent i measures agent j; leader orange)"
    )
    chars = max(30, int(width * 72 / (0.6 * 9)))  # ~0.6 em per character at 9 pt
    fig.suptitle("\n".join(textwrap.wrap(title, chars)), fontsize=9, y=1 - 0.08 / height, va="top")
    return fig, pos, bends


def graph_figure(spec, folder: str | Path, stem: str) -> Path:
    """Write ``<stem>-graph.png`` into ``folder`` (see :func:`build_graph_figure`)."""
    from .figstyle import _plt, _save

    fig, _pos, _bends = build_graph_figure(spec)
    path = Path(folder) / f"{stem}-graph.png"
    _save(fig, path)
    _plt().close(fig)
    return path
