"""The catalogue of bundled formations, loaded by name (``--example NAME``).

Tests, the CLI and the reports all take their examples from here (one place, as PyRigi's
``frameworkDB`` does).  The TOML files live in ``analysis/examples/``.
"""

from __future__ import annotations

from importlib import resources

from .errors import SpecError
from .spec import Spec, parse_spec

DEFAULT = "paper-pyramid"


def names() -> list[str]:
    """Names of the bundled examples, sorted."""
    folder = resources.files(__package__) / "examples"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def text(name: str) -> str:
    """The TOML source of a bundled example."""
    if name not in names():
        raise SpecError("--example", f"unknown example {name!r}; known: {', '.join(names())}")
    return (resources.files(__package__) / "examples" / f"{name}.toml").read_text("utf-8")


def load(name: str) -> Spec:
    """Parse a bundled example by name."""
    return parse_spec(text(name), f"example:{name}")
