"""The ``bearcert`` command line.

Exit codes (../shared/DESIGN.md): 0 CERTIFIED / all checks hold, 1 NOT_CERTIFIED / a
hypothesis fails, 2 invalid input (spec or command line), 3 INCONCLUSIVE, 4 internal error
(a bug: please report it), 5 SUPPORTED (no hypothesis fails; some hold only on sampled,
finite-horizon or simulated evidence).  Heavy libraries (sympy, cvxpy, scipy) are imported inside the
commands, so ``bearcert --help`` stays fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from . import __version__
from .status import ROUTES

EXIT_OK, EXIT_FAIL, EXIT_INPUT, EXIT_INCONCLUSIVE, EXIT_INTERNAL = 0, 1, 2, 3, 4


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line, exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        raise SystemExit(_usage_error(f"{self.prog}: error: {message}"))


def _usage_error(msg: str) -> int:
    print(msg, file=sys.stderr)
    return EXIT_INPUT


def _add_spec_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "spec", nargs="?", help="formation spec (TOML); default: the bundled paper-pyramid"
    )
    p.add_argument(
        "--example", metavar="NAME", help="use a bundled example (see 'bearcert examples')"
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts instead of a table")


from .output.args import emit as _emit  # noqa: E402  (argparse only)
from .output.args import load_spec_arg as _load  # noqa: E402


# ----------------------------------------------------------------------------- commands
def cmd_examples(args: argparse.Namespace) -> int:
    from . import examples
    from .errors import SpecError

    if getattr(args, "show", None):
        if args.show not in examples.names():
            raise SpecError(
                "--show", f"unknown example {args.show!r} (one of {', '.join(examples.names())})"
            )
        print(examples.text(args.show), end="")
        return EXIT_OK

    rows = [(n, examples.load(n)) for n in examples.names()]
    if args.json:
        from .output.jsonout import document

        _emit(
            args,
            document(
                "examples",
                {
                    "examples": [
                        {"name": n, "description": s.description, "agents": len(s.agents)}
                        for n, s in rows
                    ]
                },
            ),
            "",
        )
    else:
        for n, s in rows:
            print(f"{n:<20} {len(s.agents):>3} agents  {s.description}")
    return EXIT_OK


def cmd_check(args: argparse.Namespace) -> int:
    from .certificate.check import run_check
    from .output.jsonout import check_json
    from .output.text import check_text

    res = run_check(_load(args))
    _emit(args, check_json(res), check_text(res))
    return EXIT_OK if res.ok else EXIT_FAIL


def _progress(args: argparse.Namespace):
    if getattr(args, "quiet", False):
        return None
    return lambda msg: print(f"bearcert: {msg}", file=sys.stderr, flush=True)


def cmd_proofs(args: argparse.Namespace) -> int:
    from .output.io import to_json, write_atomic
    from .proofs_check.registry import run_checks
    from .proofs_check.report import proofs_json, proofs_markdown, proofs_text

    say = _progress(args)
    results = run_checks(
        args.only,
        progress=(lambda cid: say(f"checking {cid}")) if say else None,
        # an export needs the certificate objects of this run: never from the cache
        cache=not (args.no_cache or getattr(args, "export", None)),
    )
    if args.report:
        write_atomic(args.report, proofs_markdown(results, __version__))
    if getattr(args, "export", None):
        from .proofs_check.export import export_certificates

        export_certificates(results, args.export)
    cached = [r.check.id for r in results if getattr(r, "cached", False)]
    text = proofs_text(results)
    if cached:  # proofs_check/cache.py: say which results were not recomputed in this run
        from .proofs_check.cache import cache_dir

        which = "all" if len(cached) == len(results) else ", ".join(cached)
        text += (
            f"\ncached: {len(cached)} of {len(results)} results ({which}) read from {cache_dir()}, "
            "stored by an earlier run of the same code; --no-cache checks them again"
        )
    print(to_json(proofs_json(results)) if args.json else text)
    return EXIT_INTERNAL if any(r.outcome is None for r in results) else EXIT_OK


def _proofs_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--report", metavar="PATH.md", help="write the Markdown report (atomically)")
    p.add_argument("--only", nargs="+", metavar="ID", help="run only these check ids")
    p.add_argument(
        "--export",
        metavar="DIR",
        help="write per claim the exact certificates (re-checked by python -m "
        "bearcert.proofs_check.recheck DIR)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument(
        "--no-cache",
        action="store_true",
        help="check every claim again instead of reading results from the user cache "
        "($XDG_CACHE_HOME/bearcert, or ~/.cache/bearcert)",
    )


def _window(args: argparse.Namespace, spec=None) -> float | None:
    from .errors import SpecError

    w = getattr(args, "window", None)
    if w is not None and not (w > 0 and w < 1e9):
        raise SpecError("--window", f"must be a positive number of seconds, got {w}")
    horizon = spec.motion.horizon if spec is not None else None
    if w is not None and horizon is not None and w >= horizon:
        raise SpecError(
            "--window", f"must be shorter than the motion's horizon of {horizon:g} s, got {w:g}"
        )
    return w


def cmd_pe(args: argparse.Namespace) -> int:
    from .certificate.pecert import analyse_pe
    from .output.jsonout import pe_json
    from .output.text import pe_text

    spec = _load(args)
    T, rows = analyse_pe(spec, _window(args, spec))
    _emit(args, pe_json(spec, T, rows), pe_text(spec, T, rows))
    if all(r.level.pe for r in rows):
        return EXIT_OK
    # a refutation needs a follower whose level is <= 0 for the windows attained; a lower bound
    # that only fails to separate a positive level from 0 is INCONCLUSIVE
    return EXIT_FAIL if any(r.level.refuted for r in rows) else EXIT_INCONCLUSIVE


def _window_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--window",
        type=float,
        metavar="T",
        help="PE window length T in seconds (default: pi/|w|, half a rotation period, for a "
        "rotating similarity motion; 1 s for constant bearings; half the declared period of an "
        "expression motion, or a tenth of its horizon)",
    )


def cmd_rates(args: argparse.Namespace) -> int:
    from .certificate.ratecert import analyse_rates
    from .certificate.times import cascade_times, convergence_times
    from .output.jsonout import rates_json
    from .output.text import rates_text

    spec = _load(args)
    T, rows = analyse_rates(spec, _window(args, spec))
    times = convergence_times(
        cascade_times(spec, rows), None, [r.agent for r in rows], CASCADE_TIMES_FROM
    )
    _emit(args, rates_json(spec, T, rows, times), rates_text(spec, T, rows, times))
    return EXIT_OK if all(r.printed is not None for r in rows) else EXIT_FAIL


CASCADE_TIMES_FROM = (
    "cascade envelope (Theorem 3 + Proposition), conditional on hypothesis H; "
    "'bearcert certify' gives the validated route's unconditional times"
)


def _tf(args: argparse.Namespace) -> float | None:
    from .errors import SpecError

    tf = getattr(args, "tf", None)
    if tf is not None and not (0 < tf <= 1e5):
        raise SpecError("--tf", f"must be a positive number of seconds <= 1e5, got {tf}")
    return tf


def cmd_simulate(args: argparse.Namespace) -> int:
    from .certificate.simcert import run_simulation
    from .certificate.times import cascade_times, convergence_times, simulated_times
    from .output.figures import write_figures
    from .output.jsonout import simulation_json
    from .output.text import not_decaying, simulation_text

    spec = _load(args)
    rep = run_simulation(spec, _tf(args), _window(args, spec))
    if args.plot:
        for path in write_figures(rep, args.plot, spec.name):
            print(f"bearcert: wrote {path}", file=sys.stderr)
    times = convergence_times(
        cascade_times(spec, rep.rates, rep.traj),
        simulated_times(rep.closed, spec.followers),
        [c.agent for c in rep.checks],
        CASCADE_TIMES_FROM,
        rep.tf,
    )
    _emit(args, simulation_json(rep, times), simulation_text(rep, times))
    return EXIT_OK if not not_decaying(rep) else EXIT_FAIL


def _sim_args(p: argparse.ArgumentParser) -> None:
    _window_arg(p)
    p.add_argument(
        "--tf",
        type=float,
        metavar="SECONDS",
        help="simulated time (default: 10 / slowest exact local rate, in [30, 300])",
    )
    p.add_argument("--plot", metavar="DIR", help="write the figures (PNG) into DIR")


def _command_line(args: argparse.Namespace) -> str:
    from pathlib import Path

    src = (
        f"--example {args.example}" if args.example else (Path(args.spec).name if args.spec else "")
    )
    parts = ["bearcert certify", src]
    if getattr(args, "window", None) is not None:
        parts.append(f"--window {args.window:g}")
    if getattr(args, "tf", None) is not None:
        parts.append(f"--tf {args.tf:g}")
    if getattr(args, "routes", None) and _routes(args) != ROUTES:
        parts.append(f"--routes {','.join(_routes(args))}")
    if getattr(args, "region", False):
        parts.append("--region")
    return " ".join(x for x in parts if x)


def cmd_certify(args: argparse.Namespace) -> int:
    from .certificate.certify import certify
    from .output.jsonout import certificate_json
    from .output.report import write_certificate_report
    from .output.text import certificate_text

    spec = _load(args)
    tf = _tf(args)
    command = _command_line(args)
    cert = certify(
        spec,
        _window(args, spec),
        tf,
        progress=_progress(args),
        routes=_routes(args),
        command=command,
    )
    region_line, region_doc = None, None
    if getattr(args, "region", False):
        from .certificate.region import region
        from .output.region_cli import region_json, region_summary

        reg = region(spec, "desired")
        region_line, region_doc = region_summary(reg), region_json(reg)
    if args.report:
        for path in write_certificate_report(cert, args.report, command, region_line):
            print(f"bearcert: wrote {path}", file=sys.stderr)
    if args.html:
        _write_html(args, cert, command)

    def doc() -> dict:
        out = certificate_json(cert, command)
        if region_doc is not None:
            out["region"] = region_doc
        return out

    def text() -> str:
        body = certificate_text(cert)
        return body if region_line is None else f"{body.rstrip()}\n{region_line}\n"

    _emit(args, doc, text)
    return cert.exit_code


def _write_html(args: argparse.Namespace, cert, command: str) -> None:
    """The HTML page of the report: of ``--report``'s file when given, else of a report written
    into a temporary folder (its figures inlined, the folder removed)."""
    import tempfile
    from pathlib import Path

    from .output.html import markdown_to_html
    from .output.io import write_atomic
    from .output.report import write_certificate_report

    def render(report: Path) -> str:
        text = report.read_text("utf-8")
        return markdown_to_html(text, cert.spec.name, report.parent, mermaid=args.mermaid)

    if args.report:
        page = render(Path(args.report))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            report = Path(tmp) / (Path(args.html).stem + ".md")
            write_certificate_report(cert, report, command)
            page = render(report)
    write_atomic(args.html, page)
    print(f"bearcert: wrote {args.html}", file=sys.stderr)


def cmd_report(args: argparse.Namespace) -> int:
    from pathlib import Path

    from . import examples
    from .certificate.certify import certify
    from .output.io import write_atomic
    from .output.report import write_certificate_report
    from .proofs_check.registry import run_checks
    from .proofs_check.report import proofs_markdown

    say = _progress(args)
    out = Path(args.all)
    for name in examples.names():
        if say:
            say(f"certifying {name}")
        cert = certify(examples.load(name), None, None)
        write_certificate_report(cert, out / f"{name}.md", f"bearcert certify --example {name}")
    if say:
        say("running the proofs suite")
    write_atomic(out / "proofs.md", proofs_markdown(run_checks(), __version__))
    print(f"wrote {len(examples.names())} certificate reports and proofs.md to {out}")
    return EXIT_OK


def _certify_args(p: argparse.ArgumentParser) -> None:
    _window_arg(p)
    p.add_argument(
        "--tf",
        type=float,
        metavar="SECONDS",
        help="simulated time of the cross-check (default 30 s, longer when the validated route "
        "certifies a time to 0.1%% beyond that: 1.2 x that time, at most 300 s)",
    )
    p.add_argument(
        "--report", metavar="PATH.md", help="write the Markdown report (figures beside it)"
    )
    p.add_argument(
        "--html",
        metavar="PATH.html",
        help="render the report as one self-contained HTML page (figures inlined); "
        "with or without --report",
    )
    p.add_argument(
        "--mermaid",
        action="store_true",
        help="with --html: draw the sensing graph with mermaid.js (loaded from its CDN) as well "
        "as the PNG",
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument(
        "--region",
        action="store_true",
        help="also bound the region of initial conditions around the desired state (a certified "
        "and a falsified radius, as 'bearcert region') and add a one-line summary",
    )
    p.add_argument(
        "--routes",
        metavar="LIST",
        default=",".join(ROUTES),
        help="comma-separated certificate routes to run (default: all of "
        + ", ".join(ROUTES)
        + "); the Theorem 3 routes always run, leave out 'validated' to skip the validated "
        "convergence certificate",
    )


def _routes(args: argparse.Namespace) -> tuple[str, ...]:
    from .errors import SpecError

    names = tuple(x.strip() for x in args.routes.split(",") if x.strip())
    bad = [x for x in names if x not in ROUTES]
    if bad:
        raise SpecError("--routes", f"unknown route {bad[0]!r} (choose from {', '.join(ROUTES)})")
    return names


def _report_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--all",
        metavar="DIR",
        required=True,
        help="regenerate every bundled example's report and proofs.md into DIR",
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


COMMANDS: dict[str, tuple[Callable[[argparse.Namespace], int], str]] = {
    "certify": (
        cmd_certify,
        "one verdict for a formation/gain choice (CERTIFIED / SUPPORTED / NOT_CERTIFIED / INCONCLUSIVE)",
    ),
    "report": (cmd_report, "regenerate the reports of every bundled example and of the proofs"),
    "simulate": (cmd_simulate, "simulate the closed loop and cross-check the certified envelopes"),
    "rates": (
        cmd_rates,
        "certified rates (Theorem 3 as printed and tightened), cascade, exact local rate",
    ),
    "pe": (
        cmd_pe,
        "PE levels mu of the desired bearings, Lemma 1 conditions, gamma and c per follower",
    ),
    "proofs": (
        cmd_proofs,
        "machine-check every claim of the paper (proven / refuted / undecided / numeric)",
    ),
    "check": (cmd_check, "structure, gain inequalities and bearing rigidity of a formation"),
    "examples": (cmd_examples, "list the bundled example formations"),
}


# the library's parameters (tune, sweep, certify) named in a SpecError, and their flags: the
# library raises with parameter names, only the command line speaks of flags
LIBRARY_FLAGS = {
    "budget": "--budget",
    "objective": "--objective",
    "weight": "--weight",
    "margin": "--margin",
    "grid": "--grid",
    "digits": "--digits",
    "agents": "--agent",
    "agent": "--agent",
    "kd_max": "--kd-max",
    "ics": "--ics",
    "radius": "--radius",
    "seed": "--seed",
    "tf": "--tf",
    "n_workers": "--workers",
    "routes": "--routes",
}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="bearcert",
        description="Certify the stability conditions of bearing-based leader-follower formation control "
        "(Tang, Cunha, Hamel, Silvestre).",
        epilog="exit codes: 0 certified/ok, 1 not certified, 2 invalid input, 3 inconclusive, "
        "4 internal error, 5 supported (no hypothesis fails, some rest on non-rigorous evidence)",
    )
    parser.add_argument("--version", action="version", version=f"bearcert {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (_, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == "examples":
            p.add_argument("--json", action="store_true", help="print JSON")
            p.add_argument(
                "--show", metavar="NAME", help="print a bundled spec (a template for your own)"
            )
        elif name == "init":
            p.add_argument("path", help="where to write the starter spec (.toml)")
            p.add_argument("--force", action="store_true", help="overwrite an existing file")
        elif name == "schema":
            p.add_argument(
                "--output",
                metavar="COMMAND",
                help="print the JSON Schema of a command's --json output instead (examples, "
                "check, pe, rates, simulate, certify, proofs, tune, sweep)",
            )
        elif name == "proofs":
            _proofs_args(p)
        elif name == "report":
            _report_args(p)
        else:
            _add_spec_args(p)
        _EXTRA_ARGS.get(name, lambda _p: None)(p)
    return parser


from .output import design_cli, region_cli  # noqa: E402  (argparse only; the stages load lazily)

STARTER = """# A bearcert formation spec (see the README's "Formation spec" section).
name = "my-formation"
description = "a leader and two followers on a rotating triangle"

[motion]                                      # p_i*(t) = c(t) + s(t) R(t)^T p_i*(0)
rotation = { axis = [0, 0, 1], rate = 0.4 }   # rad/s; rate = 0 gives constant bearings
scale = { kind = "constant", value = 1.0 }
translation = { kind = "constant", value = [0, 0, 0] }

[[agent]]
id = 1                 # the leader: no neighbors
desired = [0, 0, 0]    # p_1*(0)

[[agent]]
id = 2
neighbors = [1]        # agent 2 measures the bearing to agent 1
kp = 1.0               # needs kd > 1/m and kp < 4/m - 4/(kd^2 m^3), m = number of neighbors
kd = 3.0
desired = [0, 1, 0]
position = [0.1, 1.2, 0]   # optional initial position (default: the desired one)

[[agent]]
id = 3
neighbors = [1, 2]
kp = 0.5
kd = 2.0
desired = [0.9, 0.5, 0]
"""


def cmd_init(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .errors import SpecError
    from .output.io import write_atomic

    path = Path(args.path)
    if path.exists() and not args.force:
        raise SpecError("PATH", f"{path} exists (use --force to overwrite)")
    write_atomic(path, STARTER)
    print(f"bearcert: wrote {path}; try: bearcert certify {path}", file=sys.stderr)
    return EXIT_OK


COMMANDS["init"] = (cmd_init, "write a commented starter spec")


def cmd_schema(args: argparse.Namespace) -> int:
    from .schema import print_schema

    if getattr(args, "output", None):
        from .errors import SpecError
        from .output.outschema import COMMAND_OF, KINDS, schema_text

        kind = {v: k for k, v in COMMAND_OF.items()}.get(args.output, args.output)
        if kind not in KINDS:
            names = [COMMAND_OF.get(k, k) for k in KINDS]
            raise SpecError("--output", f"unknown command {args.output!r} (one of {', '.join(names)})")
        sys.stdout.write(schema_text(kind))
        return EXIT_OK
    return print_schema()


COMMANDS["schema"] = (
    cmd_schema,
    "print the JSON Schema (draft 2020-12) of the spec format, or of a command's --json output",
)
COMMANDS["tune"] = (
    design_cli.cmd_tune,
    "gains inside the admissible region that maximise the exact local rate",
)
COMMANDS["sweep"] = (
    design_cli.cmd_sweep,
    "certify over a gain grid and/or sampled initial conditions on dask.distributed",
)
COMMANDS["region"] = (
    region_cli.cmd_region,
    "how far off may the formation start: a certified and a falsified radius of initial states",
)

_EXTRA_ARGS: dict[str, Callable[[argparse.ArgumentParser], None]] = {
    "tune": design_cli.add_tune_args,
    "sweep": design_cli.add_sweep_args,
    "region": region_cli.add_region_args,
    "pe": _window_arg,
    "rates": _window_arg,
    "simulate": _sim_args,
    "certify": _certify_args,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return EXIT_INPUT
    from .errors import (
        BearcertError,
        BearingUndefinedError,
        CrossCheckError,
        NumericResolutionError,
        SimulationBudgetError,
        SpecError,
    )
    from .model.progress import configure

    configure(quiet=bool(getattr(args, "quiet", False)))
    try:
        return COMMANDS[args.command][0](args)
    except SpecError as exc:  # a library parameter is named by its flag here (issue #23)
        flag = LIBRARY_FLAGS.get(exc.field)
        text = f"{flag}: {exc.problem}" if flag is not None else str(exc)
        print(f"bearcert: invalid input: {text}", file=sys.stderr)
        return EXIT_INPUT
    except BearingUndefinedError as exc:
        print(f"bearcert: invalid input: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except (CrossCheckError, SimulationBudgetError, NumericResolutionError) as exc:  # INCONCLUSIVE
        print(f"bearcert: INCONCLUSIVE: {exc}", file=sys.stderr)
        return EXIT_INCONCLUSIVE
    except BearcertError as exc:  # collisions (Assumption 3)
        print(f"bearcert: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except BrokenPipeError:  # the reader closed the pipe (e.g. `| head`): not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except KeyboardInterrupt:
        print("bearcert: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line, never a traceback
        print(
            f"bearcert: internal error ({type(exc).__name__}: {exc}); please report it",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
