"""The verdict heat map of a sweep (issue #29 item 8): one colour per verdict, named in a legend,
NOT_CERTIFIED in its own colour; with sampled initial conditions a cell shows the worst verdict
over them.  The legend gives each verdict's number of points (labelled as counts), not a colour
bar: a verdict is a category, not a level."""

from __future__ import annotations

import numpy as np

from ..certificate.sweep import VERDICT_ORDER, verdict_name

VERDICT_COLOURS = {
    "CERTIFIED": "#1a7f37",  # green
    "SUPPORTED": "#9ad18b",  # light green
    "INCONCLUSIVE": "#d4a72c",  # amber
    "NOT_CERTIFIED": "#cf222e",  # red
    "INVALID": "#6e7781",  # grey
}


def verdict_grid(res) -> np.ndarray:
    """Per (kd, kp) cell, the index in VERDICT_ORDER of the worst verdict over the initial
    conditions (NaN for a cell without points)."""
    nk, nd = len(res.kp_values), len(res.kd_values)
    out = np.full((nd, nk), np.nan)
    per = max(res.ics, 1)
    for p in res.points:
        a, b = divmod(p.index // per, nk)
        v = float(VERDICT_ORDER.index(verdict_name(p.verdict)))
        out[a, b] = v if np.isnan(out[a, b]) else min(out[a, b], v)
    return out


def draw_verdict_map(ax, res) -> None:
    """The categorical verdict map on ``ax`` with a legend naming every verdict that occurs."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    cmap = ListedColormap([VERDICT_COLOURS[v] for v in VERDICT_ORDER])
    norm = BoundaryNorm(np.arange(len(VERDICT_ORDER) + 1) - 0.5, cmap.N)
    ax.pcolormesh(res.kp_values, res.kd_values, verdict_grid(res), shading="auto", cmap=cmap,
                  norm=norm)  # fmt: skip
    counts = res.counts
    handles = [
        Patch(facecolor=VERDICT_COLOURS[v], label=f"{v}: {n} point{'' if n == 1 else 's'}")
        for v in reversed(VERDICT_ORDER)
        if (n := counts.get(v, 0))
    ]
    ax.legend(handles=handles, fontsize=7, loc="upper right", title="verdict (count)",
              title_fontsize=7)  # fmt: skip
    worst = " (worst over the initial conditions)" if res.ics else ""
    ax.set_title(f"verdict per gain pair{worst}", fontsize=9)
