"""Issue #15: what a newcomer trips on -- each defect seen, as a regression test."""

from __future__ import annotations

import json
import subprocess
import sys

from bearcert import examples
from bearcert.cli import main

from .helpers import two_agent_spec

TRANSLATING = """
name = "translating"
[motion]
translation = { kind = "linear", value = [0, 0, 0], velocity = [0.2, 0, 0] }
[[agent]]
id = 1
desired = [0, 0, 0]
[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
desired = [0, 1, 0]
position = [0.3, 1.2, 0]
"""


def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_simulate_says_when_the_error_does_not_decay(tmp_path, capsys) -> None:
    # constant bearings with one neighbour: not PE, the error levels off instead of decaying
    rc = main(["simulate", _write(tmp_path, TRANSLATING), "--tf", "30"])
    out = capsys.readouterr().out
    assert "NOT CONVERGING: agent 2" in out and rc == 1


def test_simulate_of_a_converging_formation_exits_0(capsys) -> None:
    assert main(["simulate", "--example", "paper-pyramid", "--tf", "60"]) == 0
    assert "NOT CONVERGING" not in capsys.readouterr().out


def test_closed_pipe_is_not_an_internal_error() -> None:
    run = subprocess.run(
        f"{sys.executable} -m bearcert check --json | head -3",
        shell=True,
        capture_output=True,
        text=True,
    )
    assert "internal error" not in run.stderr and "Traceback" not in run.stderr
    assert run.stdout.splitlines()[0] == "{"


def test_window_longer_than_the_horizon_is_an_input_error(tmp_path, capsys) -> None:
    text = examples.text("orbit-expr").replace("period = 6.283185307179586", "horizon = 10")
    assert "horizon = 10" in text
    assert main(["rates", _write(tmp_path, text), "--window", "20"]) == 2
    err = capsys.readouterr().err
    assert "--window" in err and "horizon" in err and "internal error" not in err


def test_coordinates_beyond_the_documented_limit_are_rejected(tmp_path, capsys) -> None:
    text = two_agent_spec().replace("desired = [0, 1, 0]", "desired = [9e11, 1, 0]")
    assert main(["check", _write(tmp_path, text)]) == 2
    err = capsys.readouterr().err
    assert "agent[2].desired[0]" in err and "1e+06" in err


def test_rates_on_a_non_pe_spec_says_why(tmp_path, capsys) -> None:
    assert main(["rates", _write(tmp_path, TRANSLATING)]) == 1
    out = capsys.readouterr().out
    assert "agent 2: no Theorem 3 rate: the desired bearings are not PE (mu = 0" in out


def test_reproduction_line_keeps_window_and_tf(capsys) -> None:
    main(["certify", "--window", "5", "--tf", "10", "--json", "--quiet", "--routes", "cascade"])
    out = json.loads(capsys.readouterr().out)
    assert out["reproduction"].startswith("bearcert certify --window 5 --tf 10 --routes cascade"), (
        out["reproduction"]
    )


def test_unknown_route_is_an_input_error(capsys) -> None:
    assert main(["certify", "--routes", "validatd", "--quiet"]) == 2
    assert "--routes" in capsys.readouterr().err


def test_window_help_states_its_default(capsys) -> None:
    try:
        main(["pe", "--help"])
    except SystemExit:
        pass
    out = " ".join(capsys.readouterr().out.split())
    assert "see README" not in out and "half a rotation period" in out


def test_follower_starting_on_its_neighbour_is_an_input_error(tmp_path, capsys) -> None:
    text = two_agent_spec(position="[0, 0, 0]")  # the leader is at its desired [0, 0, 0]
    assert main(["certify", _write(tmp_path, text), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "agent[2].position" in err and "agent 1" in err and "RuntimeWarning" not in err


def test_init_writes_a_starter_spec_that_loads(tmp_path, capsys) -> None:
    from bearcert.spec import load_spec

    path = tmp_path / "starter.toml"
    assert main(["init", str(path)]) == 0
    spec = load_spec(path)
    assert [a.id for a in spec.agents] == [1, 2, 3] and spec.agent(3).neighbors == (1, 2)
    assert main(["init", str(path)]) == 2  # never overwritten silently
    assert "--force" in capsys.readouterr().err


def test_examples_show_prints_a_bundled_spec(capsys) -> None:
    assert main(["examples", "--show", "paper-pyramid"]) == 0
    assert capsys.readouterr().out == examples.text("paper-pyramid")
    assert main(["examples", "--show", "nope"]) == 2


def test_certify_says_when_the_run_ended_before_convergence(capsys) -> None:
    # paper-pyramid's agents 3 and 4 are far from converged after 30 s (the paper's Fig. 3)
    main(["certify", "--tf", "30", "--quiet", "--routes", "cascade"])
    out = capsys.readouterr().out
    assert "not converged by t = 30 s" in out and "agent 4" in out and "--tf" in out
    main(["certify", "--tf", "300", "--quiet", "--routes", "cascade"])
    assert "not converged" not in capsys.readouterr().out
