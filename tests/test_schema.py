"""Issue #15: the JSON Schema of the spec format (analysis/spec.schema.json) agrees with spec.py.

Both directions: every spec bearcert accepts (bundled examples, the `bearcert init` starter,
generated formations, boundary values) validates against the schema, and mutated specs (unknown
key, wrong type, missing required field, out-of-range value) are rejected by the schema AND by
``Spec.from_dict``.  The few checks a schema cannot express are pinned in ``GAPS`` (accepted by the
schema, rejected by spec.py) and listed in the schema's ``$comment``.
"""

from __future__ import annotations

import copy
import io
import json
import tomllib

import jsonschema
import pytest
from bearcert import examples
from bearcert.cli import main
from bearcert.errors import SpecError
from bearcert.schema import print_schema, schema_text, spec_schema
from bearcert.spec import Spec
from hypothesis import given, settings
from hypothesis import strategies as st

from .strategies import formations

VALIDATOR = jsonschema.Draft202012Validator(spec_schema())


def schema_ok(data) -> bool:
    return VALIDATOR.is_valid(data)


def spec_ok(data) -> bool:
    try:
        Spec.from_dict(data)
    except SpecError:
        return False
    return True


# ----------------------------------------------------------------------------- the file itself
def test_schema_is_a_valid_draft_2020_12_schema() -> None:
    schema = spec_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)
    assert spec_schema() is not spec_schema()  # a fresh copy: callers may mutate theirs


def test_print_schema_writes_the_shipped_json() -> None:
    out = io.StringIO()
    assert print_schema(out) == 0
    assert out.getvalue() == schema_text()
    assert json.loads(out.getvalue()) == spec_schema()


def test_bearcert_schema_command_prints_it(capsys) -> None:
    """``bearcert schema`` prints the shipped schema."""
    from bearcert import cli

    assert "schema" in cli.COMMANDS
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == spec_schema()


def test_schema_closes_every_table_spec_py_closes() -> None:
    """additionalProperties: false at the top, in each motion kind, rotation and agent."""
    s = spec_schema()
    d = s["$defs"]
    assert s["additionalProperties"] is False
    for name in ("similarityMotion", "expressionMotion", "rotation", "agent"):
        assert d[name]["additionalProperties"] is False, name
    for name in ("scale", "translation"):
        assert all(b["then"]["additionalProperties"] is False for b in d[name]["allOf"]), name


# ----------------------------------------------------------------------------- accepted specs
@pytest.mark.parametrize("name", examples.names())
def test_every_bundled_example_validates(name: str) -> None:
    data = tomllib.loads(examples.text(name))
    errors = [e.message for e in VALIDATOR.iter_errors(data)]
    assert errors == []


def test_init_starter_spec_validates(tmp_path) -> None:
    path = tmp_path / "starter.toml"
    assert main(["init", str(path)]) == 0
    data = tomllib.loads(path.read_text())
    assert [e.message for e in VALIDATOR.iter_errors(data)] == []
    assert spec_ok(data)


@st.composite
def expression_specs(draw):
    """Valid expression-motion specs: agents on circles of their own radii and heights."""
    n = draw(st.integers(2, 5))
    agents = []
    for k in range(1, n + 1):
        r = draw(st.sampled_from(["0.5", "1", "1.5", "2"]))
        z = f"{k * 0.4:.1f}"
        a = {"id": k, "trajectory": [f"{r}*cos(t)", f"{r}*sin(t) + 0.1*t^2", z]}
        if k > 1:
            a |= {"neighbors": [k - 1], "kp": 3.0, "kd": 10.0}
        agents.append(a)
    end = draw(st.sampled_from([("period", 6.283185307179586), ("horizon", 20)]))
    return {"name": "expr", "motion": {"kind": "expression", end[0]: end[1]}, "agent": agents}


@given(formations(max_agents=7, admissible=None))
def test_generated_formations_validate(f) -> None:
    data = tomllib.loads(f.text)
    assert spec_ok(data)
    assert [e.message for e in VALIDATOR.iter_errors(data)] == []


@settings(max_examples=20)
@given(expression_specs())
def test_generated_expression_specs_validate(data) -> None:
    assert spec_ok(data)
    assert [e.message for e in VALIDATOR.iter_errors(data)] == []


def _two(**agent2) -> dict:
    return {
        "name": "two",
        "agent": [
            {"id": 1, "desired": [0, 0, 0]},
            {"id": 2, "neighbors": [1], "kp": 1, "kd": 3, "desired": [0, 1, 0]} | agent2,
        ],
    }


BOUNDARY_VALID = {
    "coordinate 1e6": _two(position=[1e6, -1e6, 0]),
    "coordinate 1e-12": _two(position=[1e-12, 1, 0]),
    "kp 1e4": _two(kp=1e4),
    "kd 1e-12": _two(kd=1e-12),
    "id 1e9": {
        "name": "n",
        "agent": [
            {"id": 1_000_000_000, "desired": [0, 0, 0]},
            {"id": 5, "neighbors": [1_000_000_000], "kp": 1, "kd": 3, "desired": [0, 1, 0]},
        ],
    },
    "rate -100": _two() | {"motion": {"rotation": {"axis": [1, 1, 0], "rate": -100}}},
    "frequency 100, 0": _two()
    | {
        "motion": {
            "scale": {"kind": "sinusoidal", "mean": 2, "amplitude": -1.9, "frequency": 100},
            "translation": {
                "kind": "sinusoidal",
                "value": [0, 0, 0],
                "amplitude": [1, 0, 0],
                "frequency": 0,
                "phase": 3,
            },
        }
    },
    "name of 200 characters": _two() | {"name": "n" * 200, "description": "d" * 4000},
    "explicit similarity kind, no rotation": _two() | {"motion": {"kind": "similarity"}},
    "leader listed last, neighbors = []": {
        "name": "n",
        "agent": [
            {"id": 2, "neighbors": [1], "kp": 1, "kd": 3, "desired": [0, 1, 0]},
            {"id": 1, "neighbors": [], "desired": [0, 0, 0]},
        ],
    },
    "leader with gains": _two()
    | {"agent": [{"id": 1, "kp": 2, "kd": 2, "desired": [0, 0, 0]}, _two()["agent"][1]]},
}


@pytest.mark.parametrize("case", list(BOUNDARY_VALID))
def test_boundary_values_are_accepted_by_both(case: str) -> None:
    data = BOUNDARY_VALID[case]
    assert spec_ok(data), case
    assert [e.message for e in VALIDATOR.iter_errors(data)] == [], case


def test_period_may_be_a_number_or_an_expression() -> None:
    """The schema accepts ``period = "2*pi"`` (a constant expression, no t) and numbers; a period
    in t, or one that is not an expression, is rejected."""
    base = tomllib.loads(examples.text("orbit-expr"))
    for period, ok in (
        (6.283185307179586, True),
        ("2*pi", True),
        ("2 * pi / 1.5", True),
        ("sqrt(2)*pi", True),
        ("2*pi*t", False),
        ("t", False),
        ("two pi", False),
        ("", False),
        (0, False),
        ("__import__('os')", False),
    ):
        data = copy.deepcopy(base)
        data["motion"]["period"] = period
        assert schema_ok(data) is ok, period


# ----------------------------------------------------------------------------- rejected specs
def _agents(d) -> list:
    return d["agent"] if isinstance(d, dict) else d


def _follower(d, k: int) -> dict:
    fol = [a for a in _agents(d) if a.get("neighbors")]
    return fol[k % len(fol)]


def _leader(d) -> dict:
    return next(a for a in _agents(d) if not a.get("neighbors"))


def _set(path: str, value):
    """A mutation setting d[path] (dotted; 'F' is a follower, 'L' the leader)."""

    def mutate(d: dict, k: int) -> None:
        keys = path.split(".")
        node = d
        for key in keys[:-1]:
            node = _follower(node, k) if key == "F" else _leader(node) if key == "L" else node[key]
        node[keys[-1]] = value(node) if callable(value) else value

    return mutate


def _del(path: str):
    def mutate(d: dict, k: int) -> None:
        keys = path.split(".")
        node = d
        for key in keys[:-1]:
            node = _follower(node, k) if key == "F" else _leader(node) if key == "L" else node[key]
        del node[keys[-1]]

    return mutate


SIM_MUTATIONS = {
    # unknown keys
    "unknown top-level key": _set("colour", "red"),
    "unknown motion key": _set("motion.speed", 1),
    "period in a similarity motion": _set("motion.period", 5),
    "unknown rotation key": _set("motion.rotation.omega", 1),
    "unknown agent key": _set("agent.F.mass", 1.0),
    "velocity in a constant translation": _set(
        "motion.translation", {"kind": "constant", "value": [0, 0, 0], "velocity": [1, 0, 0]}
    ),
    "phase in a constant scale": _set("motion.scale", {"kind": "constant", "value": 1, "phase": 0}),
    "trajectory in a similarity motion": _set("agent.F.trajectory", ["t", "0", "0"]),
    # wrong types
    "name is a number": _set("name", 5),
    "description is an array": _set("description", ["a"]),
    "motion is a string": _set("motion", "rotating"),
    "agent is a table": _set("agent", {"id": 1, "desired": [0, 0, 0]}),
    "id is a string": _set("agent.F.id", "2"),
    "id is a boolean": _set("agent.L.id", True),
    "id is a fraction": _set("agent.F.id", 2.5),
    "neighbors is a number": _set("agent.F.neighbors", lambda a: a["neighbors"][0]),
    "neighbor is a string": _set("agent.F.neighbors", lambda a: [str(a["neighbors"][0])]),
    "kp is a string": _set("agent.F.kp", "3.0"),
    "kd is a boolean": _set("agent.F.kd", True),
    "desired is a string": _set("agent.F.desired", "origin"),
    "position has a string": _set("agent.F.position", [0, "a", 0]),
    "velocity is a table": _set("agent.F.velocity", {"x": 0}),
    "rate is a string": _set("motion.rotation.rate", "fast"),
    "rotation is a number": _set("motion.rotation", 0.4),
    "scale kind is a number": _set("motion.scale", {"kind": 1, "value": 1}),
    "translation kind unknown": _set(
        "motion.translation", {"kind": "circular", "value": [0, 0, 0]}
    ),
    "motion kind unknown": _set("motion.kind", "helix"),
    # missing required fields
    "no name": _del("name"),
    "no agent": _del("agent"),
    "agent without id": _del("agent.F.id"),
    "follower without kp": _del("agent.F.kp"),
    "follower without kd": _del("agent.F.kd"),
    "agent without desired": _del("agent.L.desired"),
    "rotation without axis": _del("motion.rotation.axis"),
    "rotation without rate": _del("motion.rotation.rate"),
    "linear translation without velocity": _set(
        "motion.translation", {"kind": "linear", "value": [0, 0, 0]}
    ),
    "sinusoidal scale without amplitude": _set(
        "motion.scale", {"kind": "sinusoidal", "mean": 1.5, "frequency": 0.2}
    ),
    "scale without kind": _set("motion.scale", {"value": 1}),
    "no leader": _set("agent.L.neighbors", lambda a: [a["id"]]),
    # out of range
    "desired 9e11 (issue #15)": _set("agent.F.desired", lambda a: [9e11, 1, 0]),
    "position 2e6": _set("agent.F.position", [0, 2e6, 0]),
    "coordinate beyond 1e12": _set("agent.L.desired", [0, 0, -1e13]),
    "coordinate 1e-13": _set("agent.F.position", [1e-13, 1, 1]),
    "vector of 2": _set("agent.F.desired", [0, 1]),
    "vector of 4": _set("agent.F.velocity", [0, 1, 0, 0]),
    "kp above 1e4": _set("agent.F.kp", 2e4),
    "kd = 0": _set("agent.F.kd", 0),
    "kp < 0": _set("agent.F.kp", -1.0),
    "rate 150": _set("motion.rotation.rate", 150),
    "rate -101": _set("motion.rotation.rate", -101.0),
    "axis zero": _set("motion.rotation.axis", [0, 0, 0]),
    "axis 1e-10": _set("motion.rotation.axis", [1e-10, 0, 1e-12]),
    "scale value 0": _set("motion.scale", {"kind": "constant", "value": 0}),
    "scale frequency 101": _set(
        "motion.scale", {"kind": "sinusoidal", "mean": 1.5, "amplitude": 0.3, "frequency": 101}
    ),
    "scale frequency < 0": _set(
        "motion.scale", {"kind": "sinusoidal", "mean": 1.5, "amplitude": 0.3, "frequency": -0.1}
    ),
    "translation frequency 1000": _set(
        "motion.translation",
        {"kind": "sinusoidal", "value": [0, 0, 0], "amplitude": [1, 0, 0], "frequency": 1e3},
    ),
    "name of 201 characters": _set("name", "n" * 201),
    "blank name": _set("name", "  \t"),
    "description of 4001 characters": _set("description", "d" * 4001),
    "id 0": _set("agent.L.id", 0),
    "id 2e9": _set("agent.L.id", 2_000_000_000),
    "one agent": _set("agent", lambda d: [_leader(d)]),
    "neighbor listed twice": _set("agent.F.neighbors", lambda a: [a["neighbors"][0]] * 2),
}

EXPR_MUTATIONS = {
    "period and horizon": lambda d, k: d["motion"].update({"period": 6.5, "horizon": 10}),
    "neither period nor horizon": lambda d, k: [
        d["motion"].pop(x, None) for x in ("period", "horizon")
    ],
    "period 0": lambda d, k: d["motion"].update({"period": 0}),
    "horizon < 0": lambda d, k: [
        d["motion"].pop("period", None),
        d["motion"].update({"horizon": -1}),
    ],
    "rotation in an expression motion": _set("motion.rotation", {"axis": [0, 0, 1], "rate": 1}),
    "desired in an expression motion": _set("agent.F.desired", [0, 0, 0]),
    "agent without trajectory": _del("agent.L.trajectory"),
    "trajectory of 2": _set("agent.F.trajectory", ["t", "0"]),
    "trajectory component a number": _set("agent.F.trajectory", ["t", 1.0, "0"]),
    "trajectory with code": _set("agent.F.trajectory", ["__import__('os').system('x')", "0", "0"]),
    "trajectory with ;": _set("agent.F.trajectory", ["t; 1", "0", "0"]),
    "trajectory empty": _set("agent.F.trajectory", [" ", "0", "0"]),
    "trajectory of 501 characters": _set("agent.F.trajectory", ["t" + "+t" * 250, "0", "0"]),
    "unknown function": _set("agent.F.trajectory", ["sec(t)", "0", "0"]),
}


@settings(max_examples=120)
@given(
    formations(max_agents=5, admissible=None),
    st.sampled_from(sorted(SIM_MUTATIONS)),
    st.integers(0, 10),
)
def test_mutated_similarity_specs_are_rejected_by_both(f, mutation: str, k: int) -> None:
    data = tomllib.loads(f.text)
    data.setdefault("motion", {}).setdefault(
        "translation", {"kind": "constant", "value": [0, 0, 0]}
    )
    data["motion"].setdefault("scale", {"kind": "constant", "value": 1.0})
    assert schema_ok(data) and spec_ok(data)  # the unmutated spec is valid for both
    bad = copy.deepcopy(data)
    SIM_MUTATIONS[mutation](bad, k)
    assert not schema_ok(bad), f"schema accepts: {mutation}"
    assert not spec_ok(bad), f"spec.py accepts: {mutation}"


@settings(max_examples=40)
@given(expression_specs(), st.sampled_from(sorted(EXPR_MUTATIONS)), st.integers(0, 10))
def test_mutated_expression_specs_are_rejected_by_both(data, mutation: str, k: int) -> None:
    bad = copy.deepcopy(data)
    EXPR_MUTATIONS[mutation](bad, k)
    assert not schema_ok(bad), f"schema accepts: {mutation}"
    assert not spec_ok(bad), f"spec.py accepts: {mutation}"


def test_every_mutation_is_rejected_at_least_once_deterministically() -> None:
    """The same mutations on fixed specs (no hypothesis), so each one is exercised every run."""
    sim = tomllib.loads(examples.text("breathing-pyramid"))
    expr = tomllib.loads(examples.text("orbit-expr"))
    for table, base in ((SIM_MUTATIONS, sim), (EXPR_MUTATIONS, expr)):
        for name, mutate in table.items():
            bad = copy.deepcopy(base)
            mutate(bad, 0)
            assert (schema_ok(bad), spec_ok(bad)) == (False, False), name


# ----------------------------------------------------------------------------- known gaps
def _dup_ids(d: dict, k: int) -> None:
    d["agent"][2]["id"] = d["agent"][1]["id"]


GAPS = {
    "duplicate ids": _dup_ids,
    "unknown neighbor id": _set("agent.F.neighbors", [99]),
    "|amplitude| >= mean": _set(
        "motion.scale", {"kind": "sinusoidal", "mean": 1.0, "amplitude": 1.0, "frequency": 0.2}
    ),
    "integer-valued float id": _set("agent.F.id", lambda a: float(a["id"])),
    "axis of norm 6e-10": _set("motion.rotation.axis", [6e-10, 0, 0]),
    "follower starts on its neighbour": lambda d, k: d["agent"][1].update(
        {"position": [0, 0, 0], "velocity": [0, 0, 0]}
    ),
    "period expression <= 0": lambda d, k: d.update(
        {"motion": {"kind": "expression", "period": "-2*pi"}, "agent": EXPR_AGENTS}
    ),
}
EXPR_AGENTS = tomllib.loads(examples.text("orbit-expr"))["agent"]


@pytest.mark.parametrize("gap", list(GAPS))
def test_documented_gaps_schema_accepts_spec_py_rejects(gap: str) -> None:
    """What a schema cannot express (listed in its $comment): bearcert rejects these, the schema
    does not.  If one starts to fail, update the list and the $comment."""
    data = tomllib.loads(examples.text("paper-pyramid"))
    GAPS[gap](data, 0)
    assert schema_ok(data), gap
    assert not spec_ok(data), gap
    comment = spec_schema()["$comment"]
    word = {
        "duplicate ids": "unique",
        "unknown neighbor id": "neighbor id is an agent",
        "|amplitude| >= mean": "|scale.amplitude| < scale.mean",
        "integer-valued float id": "3.0 passes",
        "axis of norm 6e-10": "norm >= 1e-9",
        "follower starts on its neighbour": "starts on a neighbour",
        "period expression <= 0": "positive finite value",
    }[gap]
    assert word in comment


def test_expression_grammar_is_a_gap_not_a_hole() -> None:
    """Tokens the parser knows in an order it rejects ("sin t"): the schema checks tokens only,
    spec.py rejects; a token it does not know is rejected by both (see EXPR_MUTATIONS)."""
    data = tomllib.loads(examples.text("orbit-expr"))
    data["agent"][1]["trajectory"] = ["sin t", "0", "0"]
    assert schema_ok(data)
    assert not spec_ok(data)
    assert "grammar of analysis/expr.py" in spec_schema()["$comment"]


# ----------------------------------------------------------------------------- random leaves
HOSTILE = [
    0,
    -1,
    1.5,
    101,
    10001,
    2e6,
    1e13,
    1e-13,
    1e-12,
    "x",
    "2*pi",
    True,
    [],
    {},
    [0, 0, 0],
    [1, 2],
    {"kind": "constant"},
    1_000_000_001,
]
GAP_REASONS = (
    "unknown agent id",
    "duplicate id",
    "so that s(t) > 0",
    "coincides with",
    "must be a nonzero vector",
    "must be an integer, got number",
    "must be an agent id (integer), got number",
)


def _leaves(node, path=()):
    if isinstance(node, dict):
        for key, v in node.items():
            yield from _leaves(v, path + (key,))
    elif isinstance(node, list):
        for q, v in enumerate(node):
            yield from _leaves(v, path + (q,))
    yield path


def spec_error(data) -> str | None:
    try:
        Spec.from_dict(data)
    except SpecError as exc:
        return str(exc)
    return None


@settings(max_examples=150)
@given(formations(max_agents=4, admissible=None), st.data())
def test_schema_and_spec_py_agree_on_random_leaf_replacements(f, data) -> None:
    """Replace any node of a valid spec with a hostile value: the schema and spec.py agree, except
    for the documented gaps (schema accepts, spec.py rejects for one of GAP_REASONS)."""
    spec = tomllib.loads(f.text)
    paths = [p for p in _leaves(spec) if p]
    path = data.draw(st.sampled_from(paths))
    value = data.draw(st.sampled_from(HOSTILE))
    bad = copy.deepcopy(spec)
    node = bad
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = copy.deepcopy(value)
    err = spec_error(bad)
    if schema_ok(bad) == (err is None):
        return
    assert schema_ok(bad) and err is not None, f"schema rejects a spec bearcert accepts: {path}"
    assert any(r in err for r in GAP_REASONS), f"undocumented gap at {path} = {value!r}: {err}"
