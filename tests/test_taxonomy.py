"""Issue #23: one "could not prove" error, typed identities, deterministic budgets.

Each test here forces a path and checks its verdict and its named reason; none compares with
values produced by the code under test."""

from __future__ import annotations

import json

import pytest
from bearcert.cli import main
from bearcert.errors import NumericResolutionError
from bearcert.spec import parse_spec

# A valid spec that ended in exit 4 (issue #23): a short-horizon expression motion whose default
# window grid (0.002..2 times twice a tenth of the horizon) reaches windows the quadrature cannot
# resolve over the horizon.
SHORT_HORIZON = """
name = "short-horizon"
[motion]
kind = "expression"
horizon = 20

[[agent]]
id = 1
trajectory = ["0", "0", "0"]

[[agent]]
id = 2
neighbors = [1]
kp = 1e-6
kd = 1.05
trajectory = ["cos(t)", "sin(t)", "0.3"]
position = [1.3, 0.2, 0.5]
velocity = [0, 1, 0]
"""


def test_quadrature_resolution_error_is_fully_built() -> None:
    """pe_quadrature at a window too short for the span raises the typed error with its step,
    detail and agent (it raised a TypeError from a missing argument)."""
    from bearcert.model.formation import Formation
    from bearcert.model.pe import pe_quadrature

    traj = Formation(parse_spec(SHORT_HORIZON)).traj
    # 20 s horizon, T = 0.008 s: 2000 samples per window of h = 4e-6 s -> 5e6 samples > 2e6
    with pytest.raises(NumericResolutionError) as info:
        pe_quadrature(traj, 2, 0.008)
    assert info.value.agent == 2
    assert "Definition 1" in info.value.step
    assert "samples" in info.value.detail


def test_short_horizon_expression_spec_gets_a_verdict(tmp_path, capsys) -> None:
    path = tmp_path / "short.toml"
    path.write_text(SHORT_HORIZON)
    code = main(["certify", str(path), "--json", "--tf", "5"])
    out = json.loads(capsys.readouterr().out)
    assert code != 4
    # a finite horizon: at most SUPPORTED, with the finite-horizon steps named as reasons
    assert out["verdict"] == "SUPPORTED" and code == 5
    assert any("finite horizon" in r for r in out["reasons"])
