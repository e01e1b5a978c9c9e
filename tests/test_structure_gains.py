"""Structure (Definition [def:relaxedLFF]), exact gain inequalities and bearing rigidity."""

from __future__ import annotations

import json
import subprocess
import sys
from fractions import Fraction

import pytest
from bearcert import examples
from bearcert.cli import main
from bearcert.model.gains import check_gains, kp_bound
from bearcert.model.graph import check_structure
from bearcert.spec import parse_spec


def _chain(neighbors: dict[int, list[int]]) -> str:
    parts = ['name = "g"\n[motion]\nrotation = { axis = [0, 0, 1], rate = 0.4 }\n']
    for aid, nbrs in neighbors.items():
        parts.append(f"[[agent]]\nid = {aid}\ndesired = [{aid}, {aid * aid % 7}, {aid % 3}]\n")
        if nbrs:
            parts.append(f"neighbors = {nbrs}\nkp = 1.0\nkd = 5.0\n")
    return "".join(parts)


def test_paper_pyramid_check_json(capsys) -> None:
    assert main(["check", "--example", "paper-pyramid", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["structure"]["leader_follower"] and out["structure"]["minimal"]
    assert [a["m"] for a in out["agents"]] == [1, 1, 1]
    for a in out["agents"]:
        kd_c, kp_c = a["conditions"]
        assert kd_c["holds"] and kp_c["holds"]
        assert Fraction(kp_c["rhs"]["exact"]) == Fraction(396, 100)  # 4 - 4/kd^2 = 3.96 (Section 5)
    assert out["bearing_rigidity"]["infinitesimally_rigid"] is False


def test_lff5_is_lff_not_minimal() -> None:
    s = check_structure(examples.load("lff-5"))
    assert s.leader_follower and s.lff and not s.minimal


def test_renumbering_keeps_user_ids() -> None:
    spec = parse_spec(_chain({7: [], 3: [9], 9: [7], 5: [3, 9]}))
    s = check_structure(spec)
    assert s.leader_follower
    assert s.order == (7, 9, 3, 5)
    for aid in s.order:
        assert all(s.rank[j] < s.rank[aid] for j in spec.agent(aid).neighbors)


def test_cycle_reported_with_agents() -> None:
    s = check_structure(parse_spec(_chain({1: [], 2: [1, 4], 3: [2], 4: [3]})))
    assert not s.leader_follower
    assert any("cycle" in p and all(str(k) in p for k in (2, 3, 4)) for p in s.problems)


def test_self_loop_reported() -> None:
    s = check_structure(parse_spec(_chain({1: [], 2: [1, 2]})))
    assert not s.leader_follower and any("agent 2" in p and "self-loop" in p for p in s.problems)


def test_second_root_reported() -> None:
    s = check_structure(parse_spec(_chain({1: [], 2: [1], 3: []})))
    assert not s.leader_follower and any("1, 3" in p for p in s.problems)


def test_cycle_gives_exit_1(tmp_path, capsys) -> None:
    p = tmp_path / "cyc.toml"
    p.write_text(_chain({1: [], 2: [1, 3], 3: [2]}))
    assert main(["check", str(p)]) == 1
    assert "cycle" in capsys.readouterr().out


@pytest.mark.parametrize("m", [1, 2, 3, 5])
def test_kp_boundary_both_sides(m: int) -> None:
    kd = Fraction(7, 2)
    bound = kp_bound(kd, m)
    assert bound == Fraction(4, m) - Fraction(4, 1) / (kd**2 * m**3)
    eps = Fraction(1, 10**9)
    assert check_gains(2, m, bound - eps, kd).kp_condition.holds
    assert not check_gains(2, m, bound, kd).kp_condition.holds  # strict inequality
    assert not check_gains(2, m, bound + eps, kd).kp_condition.holds
    assert check_gains(2, m, bound - eps, kd).kp_condition.margin == eps


@pytest.mark.parametrize("m", [1, 2, 4])
def test_kd_boundary_both_sides(m: int) -> None:
    eps = Fraction(1, 10**9)
    kp = Fraction(1, 100)
    assert check_gains(2, m, kp, Fraction(1, m) + eps).kd_condition.holds
    assert not check_gains(2, m, kp, Fraction(1, m)).kd_condition.holds
    assert not check_gains(2, m, kp, Fraction(1, m) - eps).kd_condition.holds


def test_gain_failure_names_agent_and_inequality(tmp_path, capsys) -> None:
    text = examples.text("paper-pyramid").replace("kp = 3.0", "kp = 3.97", 1)
    p = tmp_path / "g.toml"
    p.write_text(text)
    assert main(["check", str(p)]) == 1
    out = capsys.readouterr().out
    assert "agent 2: gain condition kp < 4/m - 4/(kd^2 m^3) fails" in out


def test_help_does_not_import_heavy_libraries() -> None:
    code = (
        "import sys; from bearcert.cli import main; rc = main(['--help']) if False else None;"
        "import bearcert.cli as c; c.build_parser().format_help();"
        "print(','.join(m for m in ('cvxpy','sympy','scipy','matplotlib') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == ""


def test_console_script_runs() -> None:
    r = subprocess.run(
        ["bearcert", "check", "--example", "lff-5", "--json"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["structure"]["leader_first_follower"] is True


def test_triangle_is_bearing_rigid_path_is_not() -> None:
    import numpy as np
    from bearcert.model.rigidity import bearing_rigidity

    pos = {1: np.array([0.0, 0, 0]), 2: np.array([1.0, 0, 0]), 3: np.array([0.0, 1, 0])}
    tri = bearing_rigidity(pos, [(2, 1), (3, 1), (3, 2)])
    assert tri.rigid and tri.rank == 5 == tri.required
    path = bearing_rigidity(pos, [(2, 1), (3, 2)])
    assert not path.rigid and path.rank == 4
