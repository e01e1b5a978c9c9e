"""Command-line helpers shared by ``cli.py`` and ``output/design_cli.py``: the spec named by
``SPEC`` / ``--example``, and printing JSON or text."""

from __future__ import annotations

import argparse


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


def emit(args: argparse.Namespace, payload: dict, text: str) -> None:
    """Print the JSON document with ``--json``, the text otherwise."""
    from .io import to_json

    print(to_json(payload) if args.json else text)
