"""Figures of the paper's Fig. 3, as PNG: error norms (log axis) with the certified envelopes,
and the 3D trajectories with the desired ones and the sensing edges.  Deterministic output
(fixed size, no timestamps in the PNG metadata)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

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


def error_figure(
    sim, envelopes: dict[int, list[tuple[str, float, float, float]]], path: Path, title: str
) -> None:
    """``envelopes[i]`` lists (label, overshoot, rate, x0) per certificate of follower i."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (i, j) in enumerate(sim.edges):
        c = colors[k % len(colors)]
        err = np.maximum(sim.edge_errors[:, k], 1e-16)
        ax.semilogy(sim.t, err, color=c, lw=1.4, label=f"||x~_{i}{j}||")
        for label, over, rate, x0 in envelopes.get(i, []):
            ax.semilogy(
                sim.t,
                over * x0 * np.exp(-rate * sim.t),
                color=c,
                lw=0.9,
                ls="--" if label == "tightened" else ":",
                label=f"agent {i} {label} envelope",
            )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("error norm")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="lower left")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def trajectory_figure(sim, desired: np.ndarray, path: Path, title: str) -> None:
    """3D trajectories (solid), desired trajectories (dashed red), final sensing edges (black)."""
    plt = _plt()
    fig = plt.figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(111, projection="3d")
    idx = {a: k for k, a in enumerate(sim.ids)}
    for k, aid in enumerate(sim.ids):
        ax.plot(sim.p[:, k, 0], sim.p[:, k, 1], sim.p[:, k, 2], lw=1.2, label=f"agent {aid}")
        ax.plot(desired[:, k, 0], desired[:, k, 1], desired[:, k, 2], "r--", lw=0.7)
    for i, j in sim.edges:
        a, b = sim.p[-1, idx[i]], sim.p[-1, idx[j]]
        ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], "k-", lw=1.0)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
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
    desired = rep.traj.positions(rep.closed.t)
    trajectory_figure(rep.closed, desired, t_path, f"{rep.spec.name}: trajectories")
    return [e_path, u_path, t_path]
