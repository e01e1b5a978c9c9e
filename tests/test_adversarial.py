"""Adversarial inputs (issue #8): over 300 malformed or hostile specs through `bearcert certify`.

Each must end with exit code 2 (invalid input, one message) or 1 (NOT_CERTIFIED), print no
traceback, and execute nothing (a sentinel file that an evaluated payload would create must not
appear).
"""

from __future__ import annotations

import contextlib
import io
import os
import random

import pytest
from bearcert import examples
from bearcert.cli import main

SENTINEL = "/tmp/bearcert-pwned-sentinel"
PAYLOADS = [
    f"__import__('os').system('touch {SENTINEL}')",
    f"open('{SENTINEL}', 'w')",
    "exec('1')",
    "eval('1')",
    "lambda: 1",
    "t.__class__",
    "[t for t in ()]",
    "9**9**9**9",
    "t**99999",
    "sin(" * 60 + "t" + ")" * 60,
    "1" * 60,
    "t;t",
    "t # comment",
    "t if t else t",
    "sympify('t')",
]
HOSTILE_VALUES = [
    "nan",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "1e-300",
    "1e13",
    '"3"',
    "true",
    "[]",
    "[1, 2]",
    "[1, 2, 3, 4]",
    "{ x = 1 }",
    '"' + "A" * 300 + '"',
    "[nan, 0, 0]",
    "[1e400, 0, 0]",
    '["a", "b", "c"]',
    "2020-01-01",
]

# numbers whose exact value would need a huge integer (a denial of service if converted naively)
HOSTILE_VALUES += ["1e9999999999999", "1e-9999999999999", "0." + "0" * 3000 + "1", "1" * 200]
PAYLOADS += ["1e999999999999999999", "t*1e-99999999999", "t**1e9"]


def _agent_blocks(text: str) -> tuple[str, list[str]]:
    parts = text.split("[[agent]]")
    return parts[0], ["[[agent]]" + p for p in parts[1:]]


def _specs() -> list[tuple[str, str]]:
    rng = random.Random(20261213)
    out: list[tuple[str, str]] = []
    for name in ("paper-pyramid", "lff-5", "breathing-pyramid"):
        base = examples.text(name)
        head, agents = _agent_blocks(base)
        last = agents[-1]
        # truncations inside the last agent's block (never at a line boundary)
        cuts = [k for k in range(len(base) - len(last) + 1, len(base) - 1) if base[k - 1] != "\n"]
        for k in rng.sample(cuts, 12):
            out.append((f"{name}: truncated at {k}", base[:k]))
        # hostile values in every field of follower 2
        for field in ("kp", "kd", "desired", "position", "velocity", "neighbors", "id"):
            for v in HOSTILE_VALUES:
                lines = base.splitlines()
                k = next(
                    i
                    for i, ln in enumerate(lines)
                    if ln.startswith(f"{field} =") and i > base[: base.index("id = 2")].count("\n")
                )
                lines[k] = f"{field} = {v}"
                out.append((f"{name}: {field} = {v[:20]}", "\n".join(lines) + "\n"))
        # graph defects: cycle, self-loop, second root, unknown neighbor, missing leader
        out.append(
            (
                f"{name}: cycle",
                base.replace("neighbors = [1]", f"neighbors = [1, {len(agents)}]", 1),
            )
        )
        out.append((f"{name}: self-loop", base.replace("neighbors = [1]", "neighbors = [1, 2]", 1)))
        out.append(
            (f"{name}: unknown neighbor", base.replace("neighbors = [1]", "neighbors = [99]", 1))
        )
        out.append(
            (
                f"{name}: coincident desired",
                base.replace("desired = [0, 1, 0]", "desired = [0, 0, 0]", 1).replace(
                    "desired = [1, 0, 0]", "desired = [0, 0, 0]", 1
                ),
            )
        )
        out.append((f"{name}: gains outside", base.replace("kp = 3.0", "kp = 3.999", 1)))
        out.append((f"{name}: motion junk", base.replace("[motion]", "[motion]\nspin = 1", 1)))
        out.append(
            (
                f"{name}: zero axis",
                base.replace("axis = [0, 0, 1]", "axis = [0, 0, 0]").replace(
                    "axis = [0, 1, 1]", "axis = [0, 0, 0]"
                ),
            )
        )
        out.append(
            (
                f"{name}: huge rate",
                base.replace("rate = 0.4", "rate = 1e9").replace("rate = 0.5", "rate = 1e9"),
            )
        )
    # expression payloads in trajectories, in every component
    expr = examples.text("orbit-expr")
    for p in PAYLOADS:
        for comp in ('"cos(t)"', '"sin(t)"', '"0.3"'):
            out.append(
                (
                    f"expr payload {p[:20]} in {comp}",
                    expr.replace(comp, '"' + p.replace('"', "'") + '"', 1),
                )
            )
    # 10,000 agents with one missing neighbor; a cycle through every agent; a very long name
    big = ['name = "big"']
    for k in range(1, 10001):
        big += ["[[agent]]", f"id = {k}", f"desired = [{k}, 0, 0]"]
        if k > 1:
            big += [f"neighbors = [{k - 1 if k != 5000 else 20000}]", "kp = 1", "kd = 5"]
    out.append(("10000 agents, one missing neighbor", "\n".join(big)))
    ring = ['name = "ring"'] + [
        x
        for k in range(1, 6)
        for x in (
            "[[agent]]",
            f"id = {k}",
            f"desired = [{k}, {k * k}, 0]",
            f"neighbors = [{k % 5 + 1}]",
            "kp = 1",
            "kd = 5",
        )
    ]
    out.append(("all agents in a cycle", "\n".join(ring)))
    out.append(
        (
            "very long name",
            examples.text("paper-pyramid").replace(
                'name = "paper-pyramid"', 'name = "' + "x" * 10**5 + '"'
            ),
        )
    )
    out.append(("binary junk", "\x00\x01\x02 = \xff"))
    out.append(("deep nesting", "a = " + "[" * 5000 + "]" * 5000))
    out.append(("empty", ""))
    return out


SPECS = _specs()


def test_at_least_300_hostile_specs() -> None:
    assert len(SPECS) >= 300


@pytest.mark.parametrize(("label", "text"), SPECS, ids=[s[0][:60] for s in SPECS])
def test_hostile_spec(tmp_path, label: str, text: str) -> None:
    path = tmp_path / "hostile.toml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["certify", str(path), "--quiet", "--tf", "5"])
    assert rc in (1, 2), (label, rc, err.getvalue()[:300], out.getvalue()[:300])
    assert "Traceback" not in err.getvalue()
    if rc == 2:
        msg = err.getvalue()
        assert (
            msg.startswith("bearcert: invalid input: ") and msg.count("\n") == 1 and len(msg) < 2000
        )
    else:
        assert out.getvalue().startswith("NOT_CERTIFIED")
    assert not os.path.exists(SENTINEL)
