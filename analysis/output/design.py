"""Output of the designer stages (``tune``, ``sweep``): tables, JSON payloads, the tuned TOML
file, CSV / Parquet, heat maps and a Markdown summary."""

from __future__ import annotations

import csv
import io
import re
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from ..certificate.sweep import SweepPoint, SweepResult
from ..certificate.tune import TuneResult, decimal_text
from ..errors import SpecError
from ..spec import parse_spec
from .io import write_atomic


def _g(x: float | None, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x, fmt)


# ----------------------------------------------------------------------------- tune
def tune_text(res: TuneResult) -> str:
    """The before/after table (exact local rates; the slowest follower decides the formation)."""
    pen = res.objective != "rate" and res.weight > 0
    head = f"{'agent':>5} {'kp':>9} {'kd':>9} {'rate':>9}   {'kp*':>9} {'kd*':>9} {'rate*':>9} {'x':>6}"
    if pen:
        head += f" {res.objective:>10} {res.objective + '*':>10}"
    lines = [
        f"tune {res.spec.name}: objective {res.objective}"
        + (f" (rate / {res.objective}^{res.weight:g})" if pen else " (exact local rate)")
        + f", margin {res.margin:g} inside kd > 1/m, kp < 4/m - 4/(kd^2 m^3)",
        head,
    ]
    for f in res.followers:
        row = (
            f"{f.agent:>5} {float(f.kp_before):>9.4g} {float(f.kd_before):>9.4g} "
            f"{f.rate_before:>9.4g}   {decimal_text(f.kp):>9} {decimal_text(f.kd):>9} "
            f"{f.rate:>9.4g} {f.gain:>6.2f}"
        )
        if pen:
            row += f" {_g(f.penalty_before):>10} {_g(f.penalty):>10}"
        lines.append(row)
    lines.append(
        f"slowest follower's exact local rate (linearisation, not a certified rate): "
        f"{res.rate_before:.4g} -> {res.rate_after:.4g} 1/s "
        f"(rates: {res.followers[0].method}; * = tuned)"
    )
    lines += tune_check_lines(res)
    from .tuneview import unchecked_warning

    warning = unchecked_warning(res)
    if warning:
        lines.insert(0, warning)
        lines.append(warning)
    return "\n".join(lines)


def tune_check_lines(res: TuneResult) -> list[str]:
    """Which candidate the validated route certified and why the others were rejected."""
    out = [f"validated check (work budget; {res.budget:g} s safety net): {res.check}"]
    for k, c in enumerate(res.candidates):
        mark = "certified" if c.certified else "rejected"
        ttc = f"; certified 0.1% in {c.time_to_converge:.4g} s" if c.time_to_converge else ""
        gains = ", ".join(
            f"{f.agent}: {decimal_text(f.kp)}/{decimal_text(f.kd)}" for f in c.followers
        )
        out.append(f"  {k + 1}. {mark} ({c.seconds:.1f} s) {c.label} [kp/kd {gains}]")
        out.append(f"     {c.reason}{ttc}")
    return out


def tune_json(res: TuneResult) -> dict:
    from .jsonout import document

    return document("tune", {
        "spec": res.spec.name,
        "objective": res.objective,
        "weight": res.weight,
        "margin": res.margin,
        "rate_before": res.rate_before,
        "rate_after": res.rate_after,
        "followers": [
            {
                "agent": f.agent,
                "m": f.m,
                "before": {
                    "kp": float(f.kp_before),
                    "kd": float(f.kd_before),
                    "exact_local_rate": f.rate_before,
                    "penalty": f.penalty_before,
                },
                "after": {
                    "kp": decimal_text(f.kp),
                    "kd": decimal_text(f.kd),
                    "exact_local_rate": f.rate,
                    "penalty": f.penalty,
                },
                "method": f.method,
                "kd_margin": float(f.kd_margin),
                "kp_margin": float(f.kp_margin),
            }  # fmt: skip
            for f in res.followers
        ],
        "certified": res.certified,
        "check": res.check,
        "budget": res.budget,
        "chosen": res.chosen,
        "candidates": [
            {
                "label": c.label,
                "certified": c.certified,
                "reason": c.reason,
                "seconds": c.seconds,
                "kept": list(c.kept),
                "time_to_converge_0.1%": c.time_to_converge,
                "gains": {
                    str(f.agent): {"kp": decimal_text(f.kp), "kd": decimal_text(f.kd)}
                    for f in c.followers
                },
            }
            for c in res.candidates
        ],
    })


_AGENT_HEADER = re.compile(r"^\s*\[\[\s*agent\s*\]\]\s*(#.*)?$")
_TABLE_HEADER = re.compile(r"^\s*\[")
_ID = re.compile(r"^\s*id\s*=\s*(\d+)\s*(#.*)?$")


def tuned_toml(original: str, res: TuneResult) -> str:
    """The original TOML text with the tuned followers' ``kp``/``kd`` values replaced (comments and
    layout kept).  The result is parsed again and must give exactly the tuned spec's gains and
    otherwise the same formation; a layout this cannot edit raises SpecError."""
    gains = {f.agent: (decimal_text(f.kp), decimal_text(f.kd)) for f in res.followers}
    lines = original.splitlines(keepends=True)
    out: list[str] = []
    block: list[str] | None = None

    def flush(block: list[str]) -> None:
        aid = next((int(mm.group(1)) for ln in block if (mm := _ID.match(ln))), None)
        if aid in gains:
            for name, value in zip(("kp", "kd"), gains[aid]):
                pat = re.compile(rf"^(\s*{name}\s*=\s*)([^#\r\n]*?)(\s*(#.*)?)(\r?\n)?$")
                for q, ln in enumerate(block):
                    mm = pat.match(ln)
                    if mm:
                        block[q] = mm.group(1) + value + (mm.group(3) or "") + (mm.group(5) or "")
                        break
        out.extend(block)

    for ln in lines:
        if _AGENT_HEADER.match(ln):
            if block is not None:
                flush(block)
            block = [ln]
        elif block is not None and _TABLE_HEADER.match(ln):
            flush(block)
            block = None
            out.append(ln)
        elif block is not None:
            block.append(ln)
        else:
            out.append(ln)
    if block is not None:
        flush(block)
    text = "".join(out)
    try:
        again = parse_spec(text, "<tuned>")
    except SpecError as exc:  # pragma: no cover - the edit only replaces numbers
        raise SpecError("-o", f"the tuned file does not parse ({exc})") from exc
    same = [(a.id, a.kp, a.kd) for a in again.agents] == [
        (a.id, a.kp, a.kd) for a in res.tuned.agents
    ] and again.motion == res.tuned.motion
    if not same:
        raise SpecError(
            "-o", "could not rewrite the gains in this spec's layout (write kp/kd as 'kp = value' "
            "lines in each [[agent]] table)",
        )  # fmt: skip
    return text


def tune_figure(res: TuneResult, folder: str | Path) -> list[Path]:
    """One PNG per tuned follower: the exact local rate over the (kp, kd) plane, the admissible
    boundary kp = 4/m - 4/(kd^2 m^3), kd = 1/m, the original and the chosen gains."""
    from .figures import _plt, _save

    plt = _plt()
    paths = []
    for f in res.followers:
        if f.grid is None:
            continue
        g = f.grid
        kp, kd = np.array(g.kp), np.array(g.kd)
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        rate = np.where(np.asarray(g.rate) > 0, g.rate, np.nan)
        mesh = ax.pcolormesh(kp, kd, rate, shading="auto", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="exact local rate [1/s]")
        ax.contourf(kp, kd, ~np.asarray(g.admissible), levels=[0.5, 1.5], colors="none",
                    hatches=["//"])  # fmt: skip
        kk = np.geomspace(max(kd.min(), 1.0 / f.m * (1 + 1e-9)), kd.max(), 300)
        ax.plot(4.0 / f.m - 4.0 / (kk**2 * f.m**3), kk, "w-", lw=1.5,
                label="kp = 4/m - 4/(kd^2 m^3)")  # fmt: skip
        ax.axhline(1.0 / f.m, color="w", ls="--", lw=1.2, label="kd = 1/m")
        ax.plot(float(f.kp_before), float(f.kd_before), "rs", ms=7,
                label=f"before ({f.rate_before:.3g} 1/s)")  # fmt: skip
        ax.plot(float(f.kp), float(f.kd), "r*", ms=13, label=f"tuned ({f.rate:.3g} 1/s)")
        ax.set_yscale("log")
        ax.set_xlim(kp.min(), kp.max())
        ax.set_ylim(kd.min(), kd.max())
        ax.set_xlabel("kp")
        ax.set_ylabel("kd")
        ax.set_title(f"{res.spec.name}: agent {f.agent} (m = {f.m}); hatched: outside the margin")
        ax.legend(fontsize=7, loc="upper right")
        fig.tight_layout()
        path = Path(folder) / f"tune-agent{f.agent}.png"
        _save(fig, path)
        plt.close(fig)
        paths.append(path)
    return paths


# ----------------------------------------------------------------------------- sweep
_COLUMNS = [f.name for f in fields(SweepPoint)]


def sweep_csv(res: SweepResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_COLUMNS)
    for p in res.points:
        w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v)
                    for v in (getattr(p, c) for c in _COLUMNS)])  # fmt: skip
    return buf.getvalue()


def write_sweep_table(res: SweepResult, path: str | Path) -> Path:
    """CSV, or Parquet when the path ends in .parquet (needs pyarrow)."""
    path = Path(path)
    if path.suffix == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:
            raise SpecError(
                "--out", "Parquet output needs pyarrow (pip install pyarrow); use .csv"
            ) from exc
        table = pa.Table.from_pylist([asdict(p) for p in res.points])
        buf = pa.BufferOutputStream()
        pq.write_table(table, buf)
        write_atomic(path, buf.getvalue().to_pybytes())
    else:
        write_atomic(path, sweep_csv(res))
    return path


def _grid(res: SweepResult, attr: str) -> np.ndarray:
    """Per (kd, kp) cell, the worst (smallest) value over the initial conditions."""
    nk, nd = len(res.kp_values), len(res.kd_values)
    out = np.full((nd, nk), np.nan)
    per = max(res.ics, 1)
    for p in res.points:
        cell = p.index // per
        a, b = divmod(cell, nk)
        v = getattr(p, attr)
        if v is None:
            v = np.nan
        out[a, b] = v if np.isnan(out[a, b]) else min(out[a, b], v)
    return out


def sweep_figures(res: SweepResult, folder: str | Path) -> list[Path]:
    """Heat maps over the (kp, kd) grid (verdict, exact local, certified and measured rates) and,
    with sampled initial conditions, the measured rate against the initial radius."""
    from .figures import _plt, _save
    from .sweepview import draw_verdict_map

    plt = _plt()
    paths = []
    folder = Path(folder)
    if len(res.kp_values) > 1 and len(res.kd_values) > 1:
        fig, axes = plt.subplots(2, 2, figsize=(10, 8))
        for ax, (attr, label) in zip(
            axes.ravel(),
            [("verdict", ""),
             ("exact_local", "exact local rate [1/s]"),
             ("certified", "certified rate, tightened Theorem 3 [1/s]"),
             ("measured", "measured rate (simulation) [1/s]")],
        ):  # fmt: skip
            ax.set_xlabel("kp")
            ax.set_ylabel("kd")
            if attr == "verdict":
                draw_verdict_map(ax, res)
                continue
            mesh = ax.pcolormesh(res.kp_values, res.kd_values, _grid(res, attr), shading="auto",
                                 cmap="viridis")  # fmt: skip
            fig.colorbar(mesh, ax=ax, label=label)
            ax.set_title(label, fontsize=9)
        fig.suptitle(f"{res.spec.name} sweep" + (f" (agent {res.agent})" if res.agent else ""))
        fig.tight_layout()
        paths.append(folder / "sweep-heatmaps.png")
        _save(fig, paths[-1])
        plt.close(fig)
    if res.ics:
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        r = [p.ic_radius for p in res.points if p.ic_radius is not None]
        m = [p.measured if p.measured is not None else np.nan for p in res.points
             if p.ic_radius is not None]  # fmt: skip
        bad = [p.ic_radius for p in res.points if p.ic_radius is not None and p.collision]
        ax.plot(r, m, "o", ms=4, label="measured rate")
        if bad:
            ax.plot(bad, [0.0] * len(bad), "rx", label="collision")
        ax.set_xlabel("initial displacement radius")
        ax.set_ylabel("measured rate [1/s]")
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(folder / "sweep-ics.png")
        _save(fig, paths[-1])
        plt.close(fig)
    return paths


def _point(p: SweepPoint | None) -> str:
    if p is None:
        return "-"
    where = []
    if p.kp is not None:
        where.append(f"kp = {p.kp:g}")
    if p.kd is not None:
        where.append(f"kd = {p.kd:g}")
    if p.ic is not None:
        where.append(f"initial condition {p.ic} (radius {p.ic_radius:.3g})")
    if p.collision:
        what = "collision"
    elif p.convergence == "not yet converged":
        what = (f"not converged by the end of the run (too short to tell; exact local rate "
                f"{_g(p.exact_local)} 1/s)")  # fmt: skip
    else:
        what = f"measured rate {_g(p.measured)} 1/s" + (
            ", does not converge" if p.convergence == "not converging" else ""
        )
    return f"{', '.join(where) or 'the spec as given'}: {p.verdict}, {what}"


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def sweep_text(res: SweepResult) -> str:
    from ..certificate.sweep import verdict_name

    grid = [f"{len(res.kd_values)} kd x {len(res.kp_values)} kp"] if res.kp_values or res.kd_values else []
    grid += [_plural(res.ics, "initial condition")] if res.ics else []
    grid += [f"agent {res.agent} only"] if res.agent else []
    counts = res.counts
    lines = [
        f"sweep {res.spec.name}: {_plural(len(res.points), 'point')}"
        + (f" ({', '.join(grid)})" if grid else "")
        + f", cross-check simulations of {res.tf:g} s, routes {','.join(res.routes)}",
        "number of points per verdict: "
        + ", ".join(f"{k} {v}" for k, v in reversed(counts.items()) if v or k != "INVALID"),
        f"share CERTIFIED {res.share_certified:.1%}, CERTIFIED or SUPPORTED {res.share_supported:.1%}",
        f"collisions: {sum(p.collision for p in res.points)}",
        f"worst point: {_point(res.worst)}",
    ]
    if "validated" not in res.routes:
        lines.append("(the validated route was not run: no point can be CERTIFIED; see --routes)")
    if any(verdict_name(p.verdict) == "NOT_CERTIFIED" for p in res.points):
        lines.append("why a point is NOT_CERTIFIED: the 'detail' column of sweep.csv")
    if res.roa_certified is not None:
        lines.append(
            f"certified region of attraction radius (proof: the validated route from the box of "
            f"initial states): {res.roa_certified:.4g}"
        )
    elif res.ics:
        lines.append(f"certified region of attraction radius: none ({res.roa_certified_detail})")
    if res.roa_radius is not None:
        lines.append(
            f"estimated region of attraction radius (sampled, not a bound): {res.roa_radius:.4g}"
            + (" (every sample converged)" if res.roa_radius == res.radius else "")
        )
    return "\n".join(lines)


def sweep_json(res: SweepResult) -> dict:
    from .jsonout import document

    return document("sweep", {
        "spec": res.spec.name,
        "points": [asdict(p) for p in res.points],
        "kp_values": list(res.kp_values),
        "kd_values": list(res.kd_values),
        "agent": res.agent,
        "ics": res.ics,
        "radius": res.radius,
        "seed": res.seed,
        "tf": res.tf,
        "routes": list(res.routes),
        "counts": res.counts,
        "share_certified": res.share_certified,
        "share_certified_or_supported": res.share_supported,
        "roa_radius_estimate": res.roa_radius,
        "roa_radius_certified": res.roa_certified,
        "roa_radius_certified_detail": res.roa_certified_detail,
    })


def sweep_markdown(res: SweepResult, figures: list[Path] | None = None, command: str = "") -> str:
    lines = [f"# Sweep of {res.spec.name}", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    lines += ["```", sweep_text(res), "```", ""]
    lines += [
        "Rates are the slowest follower's (1/s): *exact local* of the linearisation, *certified* by "
        "the tightened Theorem 3, *measured* on the simulated closed loop (simulation evidence). "
        "The region-of-attraction radius is estimated from the sampled initial conditions.",
        "",
        "| # | kp | kd | ic | radius | verdict | exact local | certified | measured | collision |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in res.points[:200]:
        lines.append(
            f"| {p.index} | {_g(p.kp, 'g')} | {_g(p.kd, 'g')} | {'-' if p.ic is None else p.ic} | "
            f"{_g(p.ic_radius)} | {p.verdict} | {_g(p.exact_local)} | {_g(p.certified)} | "
            f"{_g(p.measured)} | {'yes' if p.collision else 'no'} |"
        )
    if len(res.points) > 200:
        lines.append(f"\n({len(res.points) - 200} more points in the CSV)")
    for f in figures or []:
        lines += ["", f"![{f.stem}]({f.name})"]
    return "\n".join(lines) + "\n"
