"""Command-line helpers shared by ``cli.py`` and ``output/design_cli.py``: the spec named by
``SPEC`` / ``--example``, and printing JSON or text."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def load_spec_arg(args: argparse.Namespace):
    """The spec of ``SPEC`` or ``--example NAME`` (default: the bundled paper-pyramid)."""
    from .. import examples
    from ..errors import SpecError
    from ..spec import load_spec

    if args.spec and args.example:
        raise SpecError("SPEC/--example", "give a spec file or --example, not both")
    if args.spec:
        return load_spec(args.spec)
    return examples.load(args.example or examples.DEFAULT)


def emit(
    args: argparse.Namespace, payload: dict | Callable[[], dict], text: str | Callable[[], str]
) -> None:
    """Print the JSON document with ``--json``, the text otherwise.  Either may be given as a
    function that builds it, so that only the printed one is built (issue #27: certify's JSON
    document took ~0.1 s of a text run, its certified times computed a second time)."""
    from .io import to_json

    if args.json:
        print(to_json(payload() if callable(payload) else payload))
    else:
        print(text() if callable(text) else text)
