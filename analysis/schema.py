"""The JSON Schema (draft 2020-12) of the formation spec format (issue #15).

``spec.schema.json`` ships beside this module and describes what :mod:`bearcert.spec` accepts:
the top-level keys, the ``[motion]`` table (a similarity with rotation, scale and translation
sub-tables, or an expression motion with exactly one of ``period`` / ``horizon``), the
``[[agent]]`` tables and the bounds (numbers 0 or of magnitude in [1e-12, 1e12], coordinates
<= 1e6, gains <= 1e4, rates and frequencies <= 100 rad/s, ids <= 1e9, 2 to 20,000 agents),
with ``additionalProperties: false`` wherever spec.py rejects unknown keys.

A few checks need more than a schema (unique ids, neighbor ids that exist, |amplitude| < mean,
the expression grammar, ...); the schema's top-level ``$comment`` lists them.  They are made by
:func:`bearcert.spec.load_spec` only, so the schema may accept a spec that bearcert rejects, never
the other way round (``tests/test_schema.py`` checks both directions on generated specs).

This module reads the file only; validating with the schema needs the ``jsonschema`` package
(a test dependency, not a runtime one).
"""

from __future__ import annotations

import json
import sys
from importlib import resources
from typing import Any, TextIO

SCHEMA_FILE = "spec.schema.json"


def schema_text() -> str:
    """The schema as shipped (JSON text, UTF-8, ends with a newline)."""
    return (resources.files(__package__) / SCHEMA_FILE).read_text("utf-8")


def spec_schema() -> dict[str, Any]:
    """The JSON Schema of the spec format as a dict (a fresh copy on every call).

    Returns
    -------
    dict
        A draft 2020-12 schema; validate the dict a TOML spec parses to, e.g.
        ``jsonschema.Draft202012Validator(spec_schema()).validate(tomllib.loads(text))``.
    """
    return json.loads(schema_text())


def print_schema(stream: TextIO | None = None) -> int:
    """Write the schema to ``stream`` (default: stdout) for ``bearcert schema``; returns exit 0."""
    (stream or sys.stdout).write(schema_text())
    return 0
