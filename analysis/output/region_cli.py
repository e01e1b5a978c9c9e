"""``bearcert region``: text, JSON, figure and the command-line front end (issue #26)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .args import emit as _emit
from .args import load_spec_arg as _load


def add_region_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--around", choices=("desired", "initial"), default="desired",
                   help="centre of the ball of initial states: the desired state at t = 0 "
                   "(default) or the spec's initial state")  # fmt: skip
    p.add_argument("--max-radius", type=float, default=None, metavar="R",
                   help="largest radius searched (default: the longest desired neighbour distance)")  # fmt: skip
    p.add_argument("--search-budget", type=int, default=400, metavar="N",
                   help="initial states the falsification may simulate (default 400)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed of the falsification's directions")
    p.add_argument("--plot", metavar="DIR", help="write region.png into DIR")
    p.add_argument("--report", metavar="PATH.md", help="write a Markdown report (and its figure)")


def region_json(res) -> dict:
    from .. import __version__

    f = res.falsification
    cex = f.counterexample
    return {
        "schema_version": 1,
        "bearcert_version": __version__,
        "kind": "region",
        "name": res.name,
        "around": res.around,
        "r_cert": res.r_cert,
        "r_cert_evidence": "validated numerics (the validated route from a box of initial states)"
        if res.r_cert is not None
        else None,
        "r_cert_detail": res.cert_detail,
        "limiting": res.limiting,
        "r_fals": res.r_fals,
        "r_fals_evidence": "search (counterexample re-simulated at rtol 1e-11)"
        if res.r_fals is not None
        else None,
        "searched_to": f.r_max,
        "ratio": res.ratio,
        "collision_threshold": f.threshold,
        "counterexample": None
        if cex is None
        else {
            "radius": cex.radius,
            "kind": cex.kind,
            "pair": list(cex.pair) if cex.pair else None,
            "t": cex.t,
            "distance": cex.distance,
            "confirmed": cex.confirmed,
            "positions": {str(k): list(v) for k, v in cex.positions.items()},
            "velocities": {str(k): list(v) for k, v in cex.velocities.items()},
        },
        "route_runs": [{"radius": r.radius, "ok": r.ok, "detail": r.detail} for r in res.runs],
        "work": {"simulated_initial_states": f.simulated, "route_runs": len(res.runs)},
    }


def region_text(res) -> str:
    f = res.falsification
    lines = [f"{res.name}: region of initial conditions around the {res.around} state"]
    lines.append(
        "  every follower with ||p_i(0) - c_i|| <= r and ||v_i(0) - w_i|| <= r, the leader on "
        "its desired trajectory"
    )
    if res.r_cert is not None:
        lines.append(
            f"  certified radius  r_cert = {res.r_cert:.4g}  (proof: the validated route from the "
            "box of that radius; convergence with the certified envelopes and no collision)"
        )
    else:
        lines.append(f"  certified radius  none ({res.cert_detail})")
    if res.r_fals is not None:
        lines.append(
            f"  falsified radius  r_fals = {res.r_fals:.4g}  (search: a counterexample, "
            "re-simulated at rtol 1e-11)"
        )
    else:
        lines.append(
            f"  falsified radius  unknown beyond {f.r_max:.4g} (no counterexample in "
            f"{f.simulated} simulated initial states)"
        )
    if res.ratio is not None:
        lines.append(
            f"  the true radius lies in [{res.r_cert:.4g}, {res.r_fals:.4g}] "
            f"(ratio r_cert/r_fals = {res.ratio:.2g})"
        )
    if res.limiting:
        lines.append(f"  limiting step: {res.limiting}")
    cex = f.counterexample
    if cex is not None:
        lines.append(f"  counterexample: {cex.describe()}")
        lines.append("  paste into the spec to reproduce (per follower):")
        lines.extend("    " + x for x in cex.snippet().splitlines())
    lines.append(
        f"  work: {f.simulated} screened initial states, {len(res.runs)} validated-route runs"
    )
    return "\n".join(lines)


def region_figure(res, out_dir: str | Path) -> Path:
    """Screened initial states (radius vs smallest distance / threshold), r_cert, r_fals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .io import write_atomic

    f = res.falsification
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    r = [s.radius for s in f.samples]
    m = [max(s.margin, 1e-3) for s in f.samples]
    hit = [s.margin < 1.0 or s.diverged for s in f.samples]
    ax.scatter([x for x, h in zip(r, hit) if not h], [y for y, h in zip(m, hit) if not h],
               s=10, c="tab:blue", label="screened: no collision")  # fmt: skip
    ax.scatter([x for x, h in zip(r, hit) if h], [y for y, h in zip(m, hit) if h],
               s=14, c="tab:red", marker="x", label="screened: collision / divergence")  # fmt: skip
    ax.axhline(1.0, color="0.4", lw=0.8, ls=":", label="collision threshold")
    if res.r_cert is not None:
        ax.axvspan(0.0, res.r_cert, color="tab:green", alpha=0.15,
                   label=f"certified ball r <= {res.r_cert:.3g}")  # fmt: skip
    if res.r_fals is not None:
        ax.axvline(res.r_fals, color="tab:red", lw=1.2,
                   label=f"counterexample r = {res.r_fals:.3g}")  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlabel("radius r of the initial states (m, m/s)")
    ax.set_ylabel("closest approach / threshold")
    ax.set_title(f"{res.name}: initial conditions around the {res.around} state", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    path = Path(out_dir) / "region.png"
    write_atomic(path, buf.getvalue())
    return path


def region_summary(res) -> str:
    """One line for ``certify --region``: both radii, their ratio and what limits the first."""
    where = "around the desired state" if res.around == "desired" else "around the spec's initial state"
    cert = (
        f"r_cert = {res.r_cert:.4g} (proof: validated route from the box)"
        if res.r_cert is not None
        else "no radius certified"
    )
    f = res.falsification
    fals = (
        f"r_fals = {res.r_fals:.4g} (a counterexample, re-simulated)"
        if res.r_fals is not None
        else f"no counterexample up to {f.r_max:.4g}"
    )
    ratio = f", ratio {res.ratio:.2g}" if res.ratio is not None else ""
    return f"region of initial conditions {where}: {cert}; {fals}{ratio} (details: bearcert region)"


def region_markdown(res, figure: str | None, command: str) -> str:
    lines = [f"# Region of initial conditions: {res.name}", "", f"`{command}`", "", "```"]
    lines.append(region_text(res))
    lines.append("```")
    if figure:
        lines += ["", f"![screened initial states]({figure})"]
    return "\n".join(lines) + "\n"


def cmd_region(args: argparse.Namespace) -> int:
    from ..certificate.region import region
    from .io import write_atomic

    spec = _load(args)
    res = region(spec, args.around, r_max=args.max_radius, search_budget=args.search_budget,
                 seed=args.seed)  # fmt: skip
    fig = None
    if args.plot:
        fig = region_figure(res, args.plot)
        print(f"bearcert: wrote {fig}", file=sys.stderr)
    if args.report:
        rep = Path(args.report)
        fig = region_figure(res, rep.parent or Path("."))
        rel = fig.name
        write_atomic(rep, region_markdown(res, rel, "bearcert region " + " ".join(sys.argv[2:])))
        print(f"bearcert: wrote {rep} and {fig}", file=sys.stderr)
    _emit(args, region_json(res), region_text(res))
    return 0 if res.r_cert is not None else 3
