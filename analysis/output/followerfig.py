"""Per-follower figures of the report (issue #29 item 5), consistent with the certificate.

For follower i, on a log scale against t [s]:

- the simulated closed-loop edge errors ||x~_ij(t)|| (evidence), drawn until they first fall to
  the integrator's resolution (the global-error bound of the cross-check,
  :func:`bearcert.certificate.crosscheck.numerical_error_bound`); the band below that level is
  shaded, since a simulated value there is integration noise, not a decay;
- the validated route's certified bound, as the certificate states it: on [0, t_entry] the
  enclosure's per-piece bound (interval arithmetic), from t_entry on the envelope
  C exp(-r t) (exact cascade comparison), t_entry marked by a vertical line.  The time axis
  extends past the end of the run when t_entry lies beyond it, so the envelope is always seen;
- the Theorem 3 envelopes of the unforced system (grey), which bound a different system and
  are drawn for comparison only.

Only what is drawn gets a legend entry.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .figstyle import _agent_colours, _edge_label, _outside_legend, _plt

# how far past the last entry time the axis runs when the validated route entered late
_PAST_ENTRY = 1.15
FIGURES_MAX = 12  # follower figures per report: the slowest followers beyond this


def resolution(sim, i: int, j: int) -> np.ndarray:
    """The integrator's resolution of ||x~_ij(t)|| at each sample: the cross-check's global-error
    bound for agent i plus the one for agent j (both states are integrated in the closed loop)."""
    from ..certificate.crosscheck import numerical_error_bound

    return numerical_error_bound(sim, i) + numerical_error_bound(sim, j)


def _resolved(err: np.ndarray, floor: np.ndarray) -> int:
    """Number of leading samples before the error first reaches the resolution floor."""
    below = np.flatnonzero(err <= floor)
    return int(below[0]) if len(below) else len(err)


def _validated_parts(v, a) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray, float, Any]]:
    """Per edge of follower ``a``: (piece times, enclosure bounds, entry time, envelope)."""
    if v is None or a.id not in v.followers:
        return {}
    out = {}
    for env in v.followers[a.id].envelopes:
        b = np.asarray(v.pieces_bound.get(env.edge, ()), dtype=float)
        tp = np.asarray(v.pieces_t, dtype=float)[: len(b) + 1]
        entry = float(tp[-1]) if len(b) else 0.0
        out[env.edge] = (tp, b, entry, env)
    return out


def build_follower_figure(sim, a, v, name: str, subtitle: str = ""):
    """Follower ``a``'s figure (not saved), see the module docstring.  ``v`` is the validated
    certificate (None when it did not apply); ``subtitle`` says which followers the report shows
    when it shows only some.  Colour = edge (one legend entry each), line style = kind."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.4, 3.8), layout="constrained")
    colour: dict[int, Any] = _agent_colours(plt, list(a.neighbors))
    parts = _validated_parts(v, a)
    entries = sorted({p[2] for p in parts.values()})
    t_end = float(sim.t[-1])
    if entries and entries[-1] * _PAST_ENTRY > t_end:
        t_end = entries[-1] * _PAST_ENTRY
    grid = np.linspace(0.0, t_end, 801)
    kinds: list[str] = []
    drawn: list[float] = []  # every value drawn, for the y limits
    floors = []
    for k, j in enumerate(a.neighbors):
        err = np.asarray(sim.edge_error(a.id, j), dtype=float)
        edge_floor = resolution(sim, a.id, j)
        floors.append(edge_floor)
        n = _resolved(err, edge_floor)
        if n > 0:
            # a wide translucent band under the certified bounds, which can be as tight as it
            ax.semilogy(sim.t[:n], err[:n], color=colour[j], lw=3.0, alpha=0.45)
            drawn += [float(err[:n].min()), float(err[:n].max())]
            kinds.append("simulated")
        if (a.id, j) in parts:
            tp, b, entry, env = parts[(a.id, j)]
            if len(b):
                ax.semilogy(
                    tp, np.append(b, b[-1]), color=colour[j], lw=1.0, ls=(0, (5, 1.5, 1, 1.5)),
                    drawstyle="steps-post", zorder=3,
                )  # fmt: skip
                drawn += [float(b.min()), float(b.max())]
                kinds.append("enclosure")
            after = grid[grid >= entry]
            if len(after):
                y = env.constant * np.exp(-env.rate * after)
                ax.semilogy(after, y, color=colour[j], lw=1.1, ls="-.", zorder=3)
                drawn += [float(y.min()), float(y.max())]
                kinds.append("validated")
        x0 = float(err[0])
        for kind, over, rate, ls in (
            ("tightened", a.overshoot_tightened, a.rate.tightened, "--"),
            ("as printed", a.overshoot_as_printed, a.rate.as_printed, ":"),
        ):
            if over is not None and rate is not None and k == 0 and x0 > 0:
                y = over * x0 * np.exp(-rate * grid)
                ax.semilogy(grid, y, color="0.4", lw=0.9, ls=ls)
                drawn += [float(y.min()), float(y.max())]
                kinds.append(kind)
    floor: np.ndarray | None = np.max(floors, axis=0) if floors else None
    positive = [x for x in drawn if x > 0 and np.isfinite(x)]
    top = 3.0 * max(positive) if positive else 1.0
    bottom = min(positive) / 3.0 if positive else 1e-12
    if floor is not None:
        bottom = min(bottom, float(floor.min()) / 10.0)
        ax.fill_between(sim.t, bottom, floor, color="0.85", lw=0, zorder=0)
        kinds.append("floor")
    for t in entries:
        ax.axvline(t, color="0.2", lw=0.8)
        right = t > 0.7 * t_end  # the label on the side with room
        ax.annotate(
            f"t_entry = {t:.4g} s", (t, 1.0), xycoords=("data", "axes fraction"),
            xytext=(-3 if right else 3, -3), textcoords="offset points", fontsize=7, va="top",
            ha="right" if right else "left",
        )  # fmt: skip
    if entries:
        kinds.append("entry")
    ax.set_ylim(bottom, top)
    ax.set_xlim(0.0, t_end)
    handles: list = [
        Line2D([], [], color=colour[j], lw=2.0, label=_edge_label(a.id, j)) for j in a.neighbors
    ]
    text: dict[str, tuple[Any, str]] = {
        "simulated": ("-", "simulated (closed loop)"),
        "enclosure": ((0, (5, 1.5, 1, 1.5)), "certified bound before t_entry (enclosure)"),
        "validated": ("-.", "certified envelope after t_entry (validated)"),
        "tightened": ("--", "Theorem 3 tightened (unforced system)"),
        "as printed": (":", "Theorem 3 as printed (unforced system)"),
    }
    for kind, (style, label) in text.items():
        if kind in kinds:
            wide = kind == "simulated"
            handles.append(
                Line2D([], [], color="0.3", lw=3.0 if wide else 1.2, alpha=0.45 if wide else 1.0,
                       ls=style, label=label)
            )  # fmt: skip
    if "entry" in kinds:
        handles.append(
            Line2D(
                [], [], color="0.2", ls="none", marker="|", ms=10, label="t_entry: region entered"
            )
        )
    if "floor" in kinds:
        handles.append(Patch(color="0.85", label="below the integrator's resolution"))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("||x~(i,j)(t)|| (log scale)")
    ax.set_title(f"{name}: follower {a.id}" + (f" ({subtitle})" if subtitle else ""))
    ax.grid(True, which="both", alpha=0.3)
    _outside_legend(ax, handles)
    return fig


def shown_followers(cert) -> tuple[list, str]:
    """The followers that get a figure and, when that is not all of them, the words saying which:
    all of them up to :data:`FIGURES_MAX`, else the slowest by exact local rate (then id)."""
    agents = list(cert.agents)
    if len(agents) <= FIGURES_MAX:
        return agents, ""
    slow = sorted(agents, key=lambda a: (a.rate.exact_local or 0.0, a.id))[:FIGURES_MAX]
    return slow, f"one of the {FIGURES_MAX} slowest of {len(agents)} followers"


def validated_figures(cert, folder, stem: str) -> list:
    """One figure per shown follower (:func:`shown_followers`), ``<stem>-follower-<id>.png``."""
    from pathlib import Path

    from .figstyle import _save

    sim = getattr(cert.sim, "closed", None)
    if sim is None or not cert.agents:
        return []
    plt = _plt()
    v = cert.validated if cert.validated is not None and cert.validated.ok else None
    agents, subtitle = shown_followers(cert)
    paths = []
    for a in agents:
        fig = build_follower_figure(sim, a, v, cert.spec.name, subtitle)
        path = Path(folder) / f"{stem}-follower-{a.id}.png"
        _save(fig, path)
        plt.close(fig)
        paths.append(path)
    return paths
