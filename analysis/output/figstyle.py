"""Shared style of bearcert's figures (matplotlib backend, deterministic PNG, colours, labels,
legends): one module that figures.py, graphfig.py and followerfig.py all import, so that they do
not import each other (issue #23: no import cycle inside a layer)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .io import write_atomic


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    write_atomic(path, buf.getvalue())


# legends: one entry per agent (colour) and one per line style, placed outside the axes so that
# they never cover the data; past this many agents the per-agent entries would not fit and the
# lines share one entry
MAX_LEGEND_AGENTS = 20
_STYLE_TEXT = {
    "simulated": ("-", "simulated ||x~(i,j)(t)||"),
    "as printed": (":", "Theorem 3 envelope, as printed"),
    "tightened": ("--", "Theorem 3 envelope, tightened"),
}


def _edge_label(i: int, j: int) -> str:
    """``x~(i,j)``: unambiguous past agent 9 (never ``x~1110``)."""
    return f"x~({i},{j})"


def _agent_colours(plt, ids: list[int]) -> dict[int, Any]:
    """A distinct colour per agent: tab10 up to 10 agents; tab20 up to 20, its ten dark shades
    first so that neighbouring ids do not get two shades of one hue; then cycling."""
    if len(ids) <= 10:
        cmap, order = plt.get_cmap("tab10"), list(range(10))
    else:
        cmap, order = plt.get_cmap("tab20"), list(range(0, 20, 2)) + list(range(1, 20, 2))
    return {a: cmap(order[k % len(order)]) for k, a in enumerate(ids)}


def _agent_entry(i: int, js: list[int]) -> str:
    edges = [_edge_label(i, j) for j in js]
    if len(edges) > 3:
        edges = [edges[0], "...", edges[-1], f"({len(js)} edges)"]
    return f"agent {i}: " + ", ".join(edges)


def _outside_legend(ax, handles, fontsize: float = 7) -> None:
    """The legend to the right of the axes (never over the data), one or two columns."""
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        borderaxespad=0.0,
        fontsize=fontsize,
        ncol=1 if len(handles) <= 16 else 2,
        framealpha=0.9,
    )
