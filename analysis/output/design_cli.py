"""Command-line front ends of ``bearcert tune`` and ``bearcert sweep`` (wired into cli.py's
COMMANDS and _EXTRA_ARGS; the spec arguments come from cli._add_spec_args)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..status import ROUTES as _ROUTES
from .args import emit as _emit
from .args import load_spec_arg as _load


def add_tune_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", metavar="TUNED.toml", help="write the tuned spec (atomically)")
    p.add_argument("--objective", default="rate", choices=("rate", "overshoot", "effort"),
                   help="weigh the rate against the transient overshoot or the control effort")  # fmt: skip
    p.add_argument("--weight", type=float, default=None,
                   help="exponent w of rate / penalty^w (default 0 for 'rate', 1 otherwise)")  # fmt: skip
    p.add_argument("--margin", type=float, default=0.05,
                   help="relative margin kept inside the admissible gain region (default 0.05)")  # fmt: skip
    p.add_argument("--agent", type=int, action="append", metavar="ID",
                   help="tune only this follower (repeatable; default all)")  # fmt: skip
    p.add_argument("--grid", type=int, default=41, help="coarse grid points per axis (default 41)")
    p.add_argument(
        "--plot", metavar="DIR", help="write the rate maps over (kp, kd) as PNG into DIR"
    )
    p.add_argument("--budget", type=float, default=None, metavar="SECONDS",
                   help="seconds for the validated checks that back the gains off until they "
                   "are certified (default 60; 0: no check)")  # fmt: skip
    p.add_argument("--certify", action="store_true",
                   help="certify the tuned spec; the exit code is then its verdict's")  # fmt: skip
    p.add_argument("--no-compare", dest="compare", action="store_false",
                   help="skip the before/after certificates (certified and simulated numbers of "
                   "the original and the tuned spec; two certify runs)")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def cmd_tune(args: argparse.Namespace) -> int:
    from .. import examples
    from ..certificate.tune import tune
    from .design import tune_figure, tune_json, tune_text, tuned_toml
    from .io import write_atomic

    spec = _load(args)
    weight = args.weight if args.weight is not None else (0.0 if args.objective == "rate" else 1.0)
    res = tune(spec, objective=args.objective, weight=weight, margin=args.margin,
               agents=args.agent, grid=args.grid, budget=args.budget)  # fmt: skip
    if args.output:
        original = (
            Path(args.spec).read_text("utf-8")
            if args.spec
            else examples.text(args.example or examples.DEFAULT)
        )
        write_atomic(args.output, tuned_toml(original, res))
        print(f"bearcert: wrote {args.output}", file=sys.stderr)
    if args.plot:
        for path in tune_figure(res, args.plot):
            print(f"bearcert: wrote {path}", file=sys.stderr)
    payload, text = tune_json(res), tune_text(res)
    if args.compare:
        from ..certificate.tunecompare import compare
        from .tuneview import comparison_json, comparison_text

        say = None if args.quiet else (lambda m: print(f"bearcert: {m}", file=sys.stderr))
        cmp = compare(res, progress=say)
        payload["comparison"] = comparison_json(cmp)
        text += "\n\n" + "\n".join(comparison_text(cmp))
    code = 0
    if args.certify:
        from ..certificate.certify import certify

        cert = certify(res.tuned, None, 30.0)
        payload["certificate"] = {"verdict": cert.verdict.value, "reasons": list(cert.reasons)}
        text += f"\ntuned spec: {cert.verdict.value}" + "".join(f"\n  {r}" for r in cert.reasons)
        code = cert.exit_code
    _emit(args, payload, text)
    return code


def _count(n: int, noun: str) -> str:
    """``1 figure``, ``2 figures``."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _range(text: str | None, where: str) -> tuple[float, ...] | None:
    from ..certificate.sweep import grid_values
    from ..errors import SpecError

    if text is None:
        return None
    parts = text.split(":")
    try:
        if len(parts) == 1:
            return grid_values(float(parts[0]), float(parts[0]), 1, where)
        if len(parts) != 3:
            raise ValueError
        return grid_values(float(parts[0]), float(parts[1]), int(parts[2]), where)
    except ValueError:
        raise SpecError(where, f"expected A:B:N (or one value), got {text!r}") from None


def add_sweep_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--kp", metavar="A:B:N", help="kp grid: N values from A to B")
    p.add_argument("--kd", metavar="A:B:N", help="kd grid: N values from A to B")
    p.add_argument("--agent", type=int, metavar="ID", help="apply the gains to this follower only")
    p.add_argument("--ics", type=int, default=0, metavar="N", help="sampled initial conditions")
    p.add_argument("--radius", type=float, default=0.5, help="largest initial displacement")
    p.add_argument("--seed", type=int, default=0, help="seed of the initial conditions")
    p.add_argument("--tf", type=float, default=10.0, metavar="SECONDS",
                   help="simulated time per point (default 10)")  # fmt: skip
    p.add_argument("--routes", default=",".join(_ROUTES),
                   help="certificate routes per point (default: the ones certify runs, "
                   f"{','.join(_ROUTES)}, so that a point's verdict is certify's; leave out "
                   "'validated' for a faster sweep whose points are at most SUPPORTED)")  # fmt: skip
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="workers of the embedded LocalCluster (default 2)")  # fmt: skip
    p.add_argument("--scheduler", metavar="ADDRESS", help="use a running Dask scheduler")
    p.add_argument("--out", metavar="DIR", help="write sweep.csv (or --parquet), figures, sweep.md")
    p.add_argument("--parquet", action="store_true", help="table as Parquet (needs pyarrow)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..certificate.sweep import sweep
    from ..errors import SpecError
    from .design import sweep_figures, sweep_json, sweep_markdown, sweep_text, write_sweep_table
    from .io import write_atomic

    spec = _load(args)
    routes = tuple(x.strip() for x in args.routes.split(",") if x.strip())
    bad = [x for x in routes if x not in _ROUTES]
    if bad:
        raise SpecError("--routes", f"unknown route {bad[0]!r} (choose from {', '.join(_ROUTES)})")
    res = sweep(
        spec,
        kp=_range(args.kp, "--kp"),
        kd=_range(args.kd, "--kd"),
        agent=args.agent,
        ics=args.ics,
        radius=args.radius,
        seed=args.seed,
        tf=args.tf,
        routes=routes,
        scheduler=args.scheduler,
        n_workers=args.workers,
        progress=False if args.quiet else None,
    )
    if args.out:
        out = Path(args.out)
        table = write_sweep_table(res, out / ("sweep.parquet" if args.parquet else "sweep.csv"))
        figs = sweep_figures(res, out)
        write_atomic(out / "sweep.md", sweep_markdown(res, figs, " ".join(sys.argv[1:])))
        print(f"bearcert: wrote {table}, {out / 'sweep.md'} and {_count(len(figs), 'figure')}",
              file=sys.stderr)  # fmt: skip
    _emit(args, sweep_json(res), sweep_text(res))
    return 0
