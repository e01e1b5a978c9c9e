"""Spec validation: each malformed spec is an input error naming the field."""

from __future__ import annotations

import pytest
from bearcert import examples
from bearcert.cli import main
from bearcert.errors import SpecError
from bearcert.spec import parse_spec

from .helpers import two_agent_spec

BASE = examples.text("paper-pyramid")


def _replace(old: str, new: str, count: int = 1) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, count)


MALFORMED = [
    # (spec text, field named in the message, words of the problem)
    (_replace("kd = 10.0", "kd = -1"), "agent[2].kd", "must be > 0, got -1"),
    (_replace("kp = 3.0", "kp = 0"), "agent[2].kp", "must be > 0"),
    (_replace("kp = 3.0", 'kp = "3"'), "agent[2].kp", "must be a number, got string"),
    (_replace("kp = 3.0", "kp = nan"), "agent[2].kp", "finite"),
    (_replace("kd = 10.0", "kd = inf"), "agent[2].kd", "finite"),
    (
        _replace("desired = [0, 1, 0]", "desired = [0, 1]"),
        "agent[2].desired",
        "3 components, got 2",
    ),
    (
        _replace("position = [-1, 2, 1]", "position = [-1, 2, nan]"),
        "agent[2].position[2]",
        "finite",
    ),
    (_replace("velocity = [0, 1, 0]", "velocity = 5"), "agent[2].velocity", "array of 3 numbers"),
    (_replace("id = 3", "id = 2"), "agent#3.id", "duplicate id 2"),
    (_replace("neighbors = [1]", "neighbors = [7]"), "agent[2].neighbors[0]", "unknown agent id 7"),
    (_replace("axis = [0, 0, 1]", "axis = [0, 0, 0]"), "motion.rotation.axis", "nonzero"),
    (_replace("rate = 0.4", 'rate = "fast"'), "motion.rotation.rate", "must be a number"),
    (_replace("kd = 10.0", "kd = 10.0\ncolour = 'red'"), "agent[2].colour", "unknown key"),
    (_replace('name = "paper-pyramid"', 'name = "x"\nauthor = "me"'), "author", "unknown key"),
    (
        _replace('kind = "constant", value = 1.0', 'kind = "wobbly", value = 1.0'),
        "motion.scale.kind",
        "'constant' or 'sinusoidal'",
    ),
    (
        _replace(
            "[[agent]]\nid = 1                         # the leader: no neighbors",
            "[[agent]]\nid = 1\nneighbors = [4]\nkp = 1\nkd = 2",
        ),
        "agent",
        "no leader",
    ),
    (_replace("id = 2", "id = true"), "agent#2.id", "must be an integer"),
    (_replace("id = 2", "id = 0"), "agent#2.id", "must be in 1..1e9"),
    (_replace("kp = 3.0\n", "", 1), "agent[2].kp", "required for a follower"),
    (_replace("desired = [0, 1, 0]\n", ""), "agent[2].desired", "required key is missing"),
    (
        _replace(
            'translation = { kind = "constant", value = [0, 0, 0] }',
            'translation = { kind = "linear", value = [0, 0, 0] }',
        ),
        "motion.translation.velocity",
        "required",
    ),
    (_replace("neighbors = [1]", "neighbors = [1, 1]"), "agent[2].neighbors", "twice"),
    (_replace("kp = 3.0", "kp = 1e400"), "agent[2].kp", "<= 1e12"),
    (_replace("kp = 3.0", "kp = 1e-300"), "agent[2].kp", "1e-12"),
    (BASE[: len(BASE) // 2] + "[[agent", "<spec>", "not valid TOML"),
    ('name = "x"\n[[agent]]\nid = 1\ndesired = [0,0,0]\n', "agent", "at least 2 agents"),
    (
        two_agent_spec(
            extra_motion='scale = { kind = "sinusoidal", mean = 1, amplitude = 1, frequency = 1 }'
        ),
        "motion.scale.amplitude",
        "s(t) > 0",
    ),
    (
        two_agent_spec().replace("desired = [0, 1, 0]", 'trajectory = ["t", "0", "0"]'),
        "agent[2].trajectory",
        "only allowed",
    ),
]


@pytest.mark.parametrize(("text", "field", "words"), MALFORMED, ids=[m[1] for m in MALFORMED])
def test_malformed_spec_names_field(text: str, field: str, words: str) -> None:
    with pytest.raises(SpecError) as info:
        parse_spec(text)
    assert info.value.field == field, str(info.value)
    assert words in info.value.problem, str(info.value)


@pytest.mark.parametrize(
    ("text", "field", "words"), MALFORMED[:16], ids=[m[1] for m in MALFORMED[:16]]
)
def test_malformed_spec_cli_exit_2(tmp_path, capsys, text: str, field: str, words: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert err.count("\n") == 1, err  # one clear line


def test_gains_exact_from_decimal_text() -> None:
    spec = parse_spec(two_agent_spec(kp="0.1", kd="0.3"))
    from fractions import Fraction

    assert spec.agent(2).kp == Fraction(1, 10)
    assert spec.agent(2).kd == Fraction(3, 10)


def test_every_example_parses() -> None:
    assert {"paper-pyramid", "static-pyramid", "lff-5"} <= set(examples.names())
    for name in examples.names():
        spec = examples.load(name)
        assert spec.name == name


def test_unknown_example_is_input_error(capsys) -> None:
    assert main(["check", "--example", "nope"]) == 2
    assert "--example" in capsys.readouterr().err


def test_missing_file_is_input_error(capsys) -> None:
    assert main(["check", "/nonexistent/spec.toml"]) == 2
    assert "cannot read file" in capsys.readouterr().err
