"""What the everyday commands import (issue #27: `bearcert certify` against the import floor).

A fresh interpreter runs the command's code and reports which heavy packages ended up in
``sys.modules``: a stage that does not need sympy, networkx, cvxpy, matplotlib or dask must not
pay their import (sympy alone is ~0.35 s of a ~1.2 s floor on this machine)."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("sympy", "networkx", "cvxpy", "matplotlib", "dask", "bearcert.model.validated.route")


def _loaded_after(code: str) -> list[str]:
    probe = (
        "import json, sys\n"
        + code
        + f"\nprint(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_cli_import_pulls_no_heavy_package() -> None:
    assert _loaded_after("import bearcert.cli") == []


def test_certify_without_the_validated_route_imports_no_sympy_networkx_cvxpy() -> None:
    """The Theorem 3 routes and the cross-check: exact mu by flint rationals (sympy only as the
    fallback of exact_pe), the structure checks without networkx (a valid graph), no SDP through
    cvxpy, no figures, no validated route; the verdict is the one the bundled example has."""
    code = (
        "from bearcert import examples\n"
        "from bearcert.certificate.certify import certify\n"
        "c = certify(examples.load('paper-pyramid'), routes=['as_printed', 'tightened', 'cascade'])\n"
        "assert c.verdict.value == 'SUPPORTED', c.verdict\n"
    )
    assert _loaded_after(code) == []
