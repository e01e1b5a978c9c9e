"""A :class:`~bearcert.spec.Spec` back to TOML text that :func:`bearcert.spec.parse_spec` reads
to an equal spec (issue #29 item 9: ``Spec.to_toml()``; round trip tested in
``tests/test_newcomer_api.py``).

Floats are written by their shortest round-trip text (``repr``), gains (Fractions of a decimal
text) by their exact decimal, strings as TOML basic strings.  The rotation axis is written as
given (before normalisation).  Comments and the key order of the original file are not kept.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any


def toml_value(v: Any) -> str:
    """One TOML value: bool, int, float (finite), Fraction (a finite decimal), str, or a sequence."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v != v or v in (float("inf"), float("-inf")):
            raise ValueError(f"TOML has no value for a non-finite float ({v})")
        return repr(v)
    if isinstance(v, Fraction):
        return decimal_of(v)
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML value for {type(v).__name__}")


def toml_string(text: str) -> str:
    """A TOML basic string: quote and backslash escaped, control characters (and DEL) as
    \\uXXXX, everything else literal (TOML has no surrogate-pair escapes, unlike JSON)."""
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def decimal_of(q: Fraction) -> str:
    """The exact decimal text of a Fraction whose denominator is 2^a 5^b (every gain read from a
    decimal); a repeating one is refused (ValueError), never rounded."""
    den, twos, fives = q.denominator, 0, 0
    while den % 2 == 0:
        den, twos = den // 2, twos + 1
    while den % 5 == 0:
        den, fives = den // 5, fives + 1
    if den != 1:
        raise ValueError(f"{q} has no finite decimal text")
    digits = max(twos, fives)
    scaled = q * 10**digits  # an integer
    sign = "-" if scaled < 0 else ""
    n = str(abs(int(scaled)))
    if digits == 0:
        return f"{sign}{n}.0"
    n = n.rjust(digits + 1, "0")
    return f"{sign}{n[:-digits]}.{n[-digits:]}"


def _table(pairs: list[tuple[str, Any]]) -> str:
    return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in pairs) + " }"


def _similarity(m) -> list[str]:
    """p_i*(t) = c(t) + s(t) R(t)^T p_i*(0): rotation, scale, translation."""
    axis = m.axis_given if m.axis_given is not None else m.axis
    lines = [f"rotation = {_table([('axis', axis), ('rate', m.rate)])}"]
    s = m.scale
    if s.amplitude == 0.0 and s.kind == "constant":
        lines.append(f"scale = {_table([('kind', 'constant'), ('value', s.mean)])}")
    else:
        lines.append("scale = " + _table([
            ("kind", s.kind), ("mean", s.mean), ("amplitude", s.amplitude),
            ("frequency", s.frequency), ("phase", s.phase),
        ]))  # fmt: skip
    c = m.translation
    pairs: list[tuple[str, Any]] = [("kind", c.kind), ("value", c.value)]
    pairs += {
        "constant": [],
        "linear": [("velocity", c.velocity)],
        "sinusoidal": [("amplitude", c.amplitude), ("frequency", c.frequency), ("phase", c.phase)],
    }[c.kind]
    lines.append(f"translation = {_table(pairs)}")
    return lines


def _expression(m) -> list[str]:
    """Per-agent trajectories in t, with a declared period or horizon."""
    lines = ['kind = "expression"']
    if m.period is not None:
        lines.append(f"period = {toml_value(m.period_text or m.period)}")
    else:
        lines.append(f"horizon = {toml_value(m.horizon)}")
    return lines


_MOTION_LINES = {"similarity": _similarity, "expression": _expression}


def spec_to_toml(spec) -> str:
    """TOML text of ``spec`` (name, description, [motion], one [[agent]] table per agent)."""
    lines = [f"name = {toml_value(spec.name)}"]
    if spec.description:
        lines.append(f"description = {toml_value(spec.description)}")
    lines += ["", "[motion]", *_MOTION_LINES[spec.motion.kind](spec.motion)]
    for a in spec.agents:
        lines += ["", "[[agent]]", f"id = {a.id}"]
        if a.neighbors:
            lines.append(f"neighbors = {toml_value(list(a.neighbors))}")
        for key in ("kp", "kd"):
            if getattr(a, key) is not None:
                lines.append(f"{key} = {toml_value(getattr(a, key))}")
        for key in ("desired", "trajectory", "position", "velocity"):
            if getattr(a, key) is not None:
                lines.append(f"{key} = {toml_value(getattr(a, key))}")
    return "\n".join(lines) + "\n"
