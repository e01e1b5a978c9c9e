"""Figures of the paper's Fig. 3, as PNG: error norms (log axis) with the certified envelopes,
and the 3D trajectories with the desired ones and the sensing edges.  Deterministic output
(fixed size, no timestamps in the PNG metadata)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .figstyle import (  # noqa: F401  (re-exported: design.py, tests)
    _STYLE_TEXT,
    MAX_LEGEND_AGENTS,
    _agent_colours,
    _agent_entry,
    _edge_label,
    _outside_legend,
    _plt,
    _save,
)
from .graphfig import graph_figure  # noqa: F401  (re-exported: report.py, tests)


def build_error_figure(
    sim, envelopes: dict[int, list[tuple[str, float, float, float]]], title: str
):
    """The error-norm figure as a matplotlib Figure (not saved): colour = follower, line style =
    simulated error / Theorem 3 envelope as printed / tightened, each style explained once.

    ``envelopes[i]`` lists (label, overshoot, rate, x0) per certificate of follower i, label
    ``"as printed"`` or ``"tightened"``: the envelope is overshoot * x0 * exp(-rate t).
    """
    from matplotlib.lines import Line2D

    plt = _plt()
    fig, ax = plt.subplots(figsize=(9.0, 4.4), layout="constrained")
    followers: dict[int, list[int]] = {}
    for i, j in sim.edges:
        followers.setdefault(i, []).append(j)
    order = sorted(followers)
    many = len(order) > MAX_LEGEND_AGENTS
    colour = {i: "tab:blue" for i in order} if many else _agent_colours(plt, order)
    styles: list[str] = ["simulated"]
    for k, (i, _j) in enumerate(sim.edges):
        err = np.maximum(sim.edge_errors[:, k], 1e-16)
        ax.semilogy(sim.t, err, color=colour[i], lw=0.8 if many else 1.4, alpha=0.6 if many else 1)
    for i in order:
        for label, over, rate, x0 in envelopes.get(i, []):
            if label not in _STYLE_TEXT:
                continue
            ls = _STYLE_TEXT[label][0]
            ax.semilogy(sim.t, over * x0 * np.exp(-rate * sim.t), color=colour[i], lw=0.9, ls=ls)
            if label not in styles:
                styles.append(label)
    if many:
        handles = [Line2D([], [], color="tab:blue", lw=1.4, label=f"{len(order)} followers")]
    else:
        handles = [
            Line2D([], [], color=colour[i], lw=2.0, label=_agent_entry(i, followers[i]))
            for i in order
        ]
    handles += [
        Line2D([], [], color="0.3", lw=1.2, ls=_STYLE_TEXT[s][0], label=_STYLE_TEXT[s][1])
        for s in ("simulated", "as printed", "tightened")
        if s in styles
    ]
    ax.set_xlabel("t [s]")
    ax.set_ylabel("||x~(i,j)(t)|| (log scale)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    _outside_legend(ax, handles)
    return fig


def error_figure(
    sim, envelopes: dict[int, list[tuple[str, float, float, float]]], path: Path, title: str
) -> None:
    """``envelopes[i]`` lists (label, overshoot, rate, x0) per certificate of follower i."""
    plt = _plt()
    fig = build_error_figure(sim, envelopes, title)
    _save(fig, path)
    plt.close(fig)


def build_trajectory_figure(sim, desired: np.ndarray, title: str):
    """3D trajectories (solid, colour = agent), desired trajectories (dashed, the agent's colour),
    sensing edges at the final time (black); the legend, beside the axes, names all three."""
    from matplotlib.lines import Line2D

    plt = _plt()
    fig = plt.figure(figsize=(8.4, 5.4))
    ax = fig.add_axes((0.0, 0.02, 0.64, 0.9), projection="3d")
    idx = {a: k for k, a in enumerate(sim.ids)}
    leaders = set(sim.ids) - {i for i, _ in sim.edges}
    many = len(sim.ids) > MAX_LEGEND_AGENTS
    colour = {a: "tab:blue" for a in sim.ids} if many else _agent_colours(plt, list(sim.ids))
    for k, aid in enumerate(sim.ids):
        ax.plot(sim.p[:, k, 0], sim.p[:, k, 1], sim.p[:, k, 2], color=colour[aid], lw=1.2)
        ax.plot(
            desired[:, k, 0], desired[:, k, 1], desired[:, k, 2],
            color=colour[aid], ls="--", lw=0.7, alpha=0.9,
        )  # fmt: skip
    for i, j in sim.edges:
        a, b = sim.p[-1, idx[i]], sim.p[-1, idx[j]]
        ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color="k", ls="-", lw=1.0)
    for aid in sorted(leaders):  # a star at the leader's start and end: visible when it is static
        k = idx[aid]
        ends = sim.p[[0, -1], k]
        ax.plot(
            ends[:, 0], ends[:, 1], ends[:, 2], ls="none", marker="*", ms=11, color=colour[aid],
            markeredgecolor="k", markeredgewidth=0.6,
        )  # fmt: skip
    if many:
        handles = [Line2D([], [], color="tab:blue", lw=1.2, label=f"{len(sim.ids)} agents")]
    else:
        handles = [
            Line2D(
                [], [], color=colour[a], lw=2.0, label=f"agent {a}" + " (leader)" * (a in leaders),
                marker="*" if a in leaders else None, ms=9, markeredgecolor="k",
                markeredgewidth=0.6,
            )
            for a in sim.ids
        ]  # fmt: skip
    handles += [
        Line2D([], [], color="0.3", lw=1.2, ls="-", label="trajectory p_i(t)"),
        Line2D([], [], color="0.3", lw=0.9, ls="--", label="desired trajectory p_i*(t)"),
        Line2D([], [], color="k", lw=1.0, label=f"sensing edges at t = {sim.t[-1]:.4g} s"),
    ]
    # positions are in the spec's length unit (the spec declares none; times are in s)
    ax.set_xlabel("x [spec length unit]", fontsize=8)
    ax.set_ylabel("y [spec length unit]", fontsize=8)
    ax.set_zlabel("z [spec length unit]", fontsize=8)
    ax.set_title(title)
    fig.legend(
        handles=handles,
        loc="center left",
        bbox_to_anchor=(0.66, 0.5),
        fontsize=7,
        ncol=1 if len(handles) <= 24 else 2,
        framealpha=0.9,
    )
    return fig


def trajectory_figure(sim, desired: np.ndarray, path: Path, title: str) -> None:
    """3D trajectories (solid), desired trajectories (dashed), final sensing edges (black)."""
    plt = _plt()
    fig = build_trajectory_figure(sim, desired, title)
    _save(fig, path)
    plt.close(fig)


def envelopes_for(rep) -> dict[int, list[tuple[str, float, float, float]]]:
    out = {}
    for r, c in zip(rep.rates, rep.checks):
        out[r.agent] = [
            (cert.variant.replace("_", " "), cert.overshoot, cert.rate, c.x0)
            for cert in (r.printed, r.tightened)
            if cert is not None
        ]
    return out


def write_figures(rep, folder: str | Path, stem: str) -> list[Path]:
    folder = Path(folder)
    e_path = folder / f"{stem}-errors.png"
    u_path = folder / f"{stem}-unforced.png"
    t_path = folder / f"{stem}-trajectories.png"
    error_figure(rep.closed, {}, e_path, f"{rep.spec.name}: closed-loop error norms")
    error_figure(
        rep.unforced,
        envelopes_for(rep),
        u_path,
        f"{rep.spec.name}: unforced errors vs certified envelopes",
    )
    if rep.closed.p is None:  # states not kept (large formation): no 3-D figure
        return [e_path, u_path]
    desired = rep.traj.positions(rep.closed.t)
    trajectory_figure(rep.closed, desired, t_path, f"{rep.spec.name}: trajectories")
    return [e_path, u_path, t_path]


def __getattr__(name: str):
    """``build_follower_figure`` / ``validated_figures`` moved to :mod:`.followerfig`."""
    if name in ("build_follower_figure", "validated_figures", "shown_followers"):
        from . import followerfig

        return getattr(followerfig, name)
    raise AttributeError(name)
