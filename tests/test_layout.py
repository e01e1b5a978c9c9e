"""Issue #11: the layout shows the pipeline, imports go one way, one model per run, a public API
with docstrings, closed status sets, and no generic top-level import names."""

from __future__ import annotations

import ast
import inspect
import subprocess
import sys
import tomllib
from pathlib import Path

import bearcert
import pytest
from bearcert.status import Evidence, SimMode, Status, Verdict

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "analysis"
# layer of each part of the package: a module may import only from its own layer or lower ones
LAYER = {"base": 0, "model": 1, "certificate": 2, "output": 3, "cli": 4}
BASE = {"__init__", "errors", "status", "tolerances", "spec", "spectoml", "expr", "examples",
        "schema"}  # fmt: skip


def _layer(rel: tuple[str, ...]) -> str:
    if rel[0] in ("model", "certificate", "output"):
        return rel[0]
    name = rel[0].removesuffix(".py")
    if name in ("cli", "__main__"):
        return "cli"
    if name == "proofs_check":
        return "base"
    assert name in BASE, f"module {name} at the top of analysis/ has no layer"
    return "base"


def _imports(path: Path) -> list[tuple[str, ...]]:
    """Targets of relative imports, as paths inside the package."""
    rel = path.relative_to(PKG).with_suffix("").parts
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = list(rel[: len(rel) - node.level])
            target = base + (node.module.split(".") if node.module else [])
            if not target:
                target = [a.name for a in node.names]
            out.append(tuple(target))
    return out


def test_imports_go_one_way() -> None:
    back = []
    for path in PKG.rglob("*.py"):
        src = _layer(path.relative_to(PKG).parts)
        for target in _imports(path):
            if target in (("__version__",),):
                continue
            dst = _layer(target)
            if LAYER[dst] > LAYER[src]:
                back.append(f"{path.relative_to(ROOT)} imports {'.'.join(target)} ({src} -> {dst})")
    assert not back, "imports against the pipeline direction:\n" + "\n".join(back)


def _module_graph():
    """Import graph between the modules of analysis/ (relative imports, also the ones inside
    functions; not the ones under ``if TYPE_CHECKING:``, which never run), nodes as paths inside
    the package; a ``from .x import name`` of a module ``x.name`` points at that module."""
    import networkx as nx

    mods = {p.relative_to(PKG).with_suffix("").parts for p in PKG.rglob("*.py")}
    mods = {m[:-1] if m[-1] == "__init__" else m for m in mods}
    g = nx.DiGraph()
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG).with_suffix("").parts
        src = rel[:-1] if rel[-1] == "__init__" else rel
        g.add_node(src)
        tree = ast.parse(path.read_text())
        typing_only = {  # imports under `if TYPE_CHECKING:` are never executed
            id(n)
            for block in ast.walk(tree)
            if isinstance(block, ast.If) and ast.unparse(block.test).endswith("TYPE_CHECKING")
            for stmt in block.body
            for n in ast.walk(stmt)
        }
        for node in ast.walk(tree):
            if not (isinstance(node, ast.ImportFrom) and node.level) or id(node) in typing_only:
                continue
            pkg = rel[: len(rel) - node.level]
            base = tuple(pkg) + (tuple(node.module.split(".")) if node.module else ())
            for a in node.names:
                target = base + (a.name,) if base + (a.name,) in mods else base
                if target in mods and target != src:
                    g.add_edge(src, target)
    return g


def _node_layer(n: tuple[str, ...]) -> str:
    if n[0] in ("model", "certificate", "output"):
        return n[0]
    return "cli" if n[0] in ("cli", "__main__") else "base"


def test_no_import_cycle_inside_a_layer() -> None:
    """Within a layer (model, certificate, output, the base modules) the imports form no cycle,
    not even through function-level imports (issue #23: certify.py and certificate/validated.py
    imported each other; the shared types are now in certificate/results.py)."""
    import networkx as nx

    g = _module_graph()
    cycles = []
    for layer in ("base", "model", "certificate", "output"):
        sub = g.subgraph(n for n in g if n and _node_layer(n) == layer)
        cycles += [" -> ".join(".".join(m) for m in c) for c in nx.simple_cycles(sub)]
    assert not cycles, "import cycles inside a layer:\n" + "\n".join(sorted(cycles))


def test_the_cycle_check_sees_a_function_level_import() -> None:
    """The graph above includes imports made inside functions (the old certify <-> validated
    cycle was one), so the test above can fail."""
    g = _module_graph()
    assert g.has_edge(("certificate", "validated"), ("certificate", "results"))  # inside a function
    assert g.has_edge(("certificate", "certify"), ("certificate", "validated"))


def test_every_package_folder_is_installed() -> None:
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())
    listed = set(conf["tool"]["setuptools"]["packages"])
    found = {"bearcert"} | {
        "bearcert." + ".".join(p.parent.relative_to(PKG).parts)
        for p in PKG.rglob("__init__.py")
        if p.parent != PKG
    }
    found |= {
        "bearcert.proofs_check"
        + "".join("." + x for x in p.parent.relative_to(ROOT / "proofs_check").parts)
        for p in (ROOT / "proofs_check").rglob("__init__.py")
    }
    assert found == listed


def test_one_model_per_certify(paper_pyramid_run) -> None:
    # certify(paper-pyramid, tf=30.0) with DesiredTrajectory.__init__ counted, once per session
    # (tests/conftest.py; test_newcomer_api and test_validated_route read the same certificate)
    cert, made = paper_pyramid_run
    assert cert.agents and made == ("paper-pyramid",)


def test_public_names_have_docstrings() -> None:
    missing = []
    for name in bearcert.__all__:
        if name == "__version__":
            continue
        obj = getattr(bearcert, name)
        doc = inspect.getdoc(obj)
        if not doc or len(doc) < 20:
            missing.append(name)
        if inspect.isclass(obj):
            for meth, fn in vars(obj).items():
                if not meth.startswith("_") and callable(fn) and not inspect.getdoc(fn):
                    missing.append(f"{name}.{meth}")
    assert not missing, f"public names without a docstring: {missing}"


def test_closed_sets() -> None:
    with pytest.raises(ValueError):
        Status("fail")
    with pytest.raises(ValueError):
        Evidence("numerical")
    with pytest.raises(ValueError):
        Verdict("certified")
    with pytest.raises(ValueError):
        SimMode("unforcd")
    from bearcert.certificate.certify import Hypothesis, HypothesisKind

    with pytest.raises(ValueError):
        Hypothesis("x", None, "fail", "exact", "how", "detail", kind=HypothesisKind.PE)
    with pytest.raises(ValueError):
        Hypothesis("x", None, "fails", "exact", "how", "detail", kind="assumption 3")
    with pytest.raises(TypeError):  # the kind is required: no hypothesis without an identity
        Hypothesis("x", None, "fails", "exact", "how", "detail")  # type: ignore[call-arg]
    assert {v: v.exit_code for v in Verdict} == {
        Verdict.CERTIFIED: 0,
        Verdict.NOT_CERTIFIED: 1,
        Verdict.INCONCLUSIVE: 3,
        Verdict.SUPPORTED: 5,
    }


def test_simulate_rejects_unknown_mode() -> None:
    from bearcert.model.simulate import simulate

    with pytest.raises(ValueError):
        simulate(bearcert.examples.load("paper-pyramid"), 1.0, mode="unforcd")


def test_certificate_is_frozen() -> None:
    import dataclasses

    cert = bearcert.certify(bearcert.examples.load("static-pyramid"), tf=2.0, routes=())
    with pytest.raises(dataclasses.FrozenInstanceError):
        cert.verdict = Verdict.CERTIFIED  # type: ignore[misc]
    assert isinstance(cert.agents, tuple) and isinstance(cert.hypotheses, tuple)


def test_spec_from_dict_and_with_gains() -> None:
    text_spec = bearcert.examples.load("paper-pyramid")
    data = {
        "name": "two",
        "motion": {"rotation": {"axis": [0, 0, 1], "rate": 0.4}},
        "agent": [
            {"id": 1, "desired": [0, 0, 0]},
            {"id": 2, "neighbors": [1], "kp": 3.0, "kd": 10.0, "desired": [0, 1, 0]},
        ],
    }
    spec = bearcert.Spec.from_dict(data)
    assert spec.agent(2).kp == 3 and spec.agent(2).kd == 10
    faster = text_spec.with_gains(kp={3: 2.5}, kd=6)
    assert [(a.kp, a.kd) for a in faster.followers] == [(3, 6), (2.5, 6), (3, 6)]
    assert faster.source_sha256 != text_spec.source_sha256
    with pytest.raises(bearcert.SpecError, match=r"agent\[2\]\.kd"):
        text_spec.with_gains(kd=-1)
    with pytest.raises(bearcert.SpecError, match=r"kp\[1\]"):
        text_spec.with_gains(kp={1: 2})  # the leader has no gains
    with pytest.raises(bearcert.SpecError, match=r"agent#2"):
        bearcert.Spec.from_dict({**data, "agent": [data["agent"][0], {"neighbors": [1]}]})
    toml = (PKG / "examples" / "paper-pyramid.toml").read_text()
    assert bearcert.load_spec(toml).agents == text_spec.agents


def test_every_json_output_has_versions(capsys) -> None:
    import json

    from bearcert.cli import main

    for cmd in (
        ["check"],
        ["pe"],
        ["rates"],
        ["simulate", "--tf", "2"],
        ["certify", "--tf", "2", "--routes", "as_printed"],
        ["proofs", "--only", "gains.psd"],
    ):
        main([*cmd, "--json"] if cmd[0] != "proofs" else [*cmd, "--json"])
        doc = json.loads(capsys.readouterr().out)
        assert isinstance(doc, dict), cmd
        assert doc["schema_version"] >= 1 and doc["bearcert_version"] == bearcert.__version__, cmd


def test_api_from_a_folder_with_a_decoy_analysis_package(tmp_path) -> None:
    decoy = tmp_path / "analysis"
    decoy.mkdir()
    (decoy / "__init__.py").write_text("raise ImportError('decoy analysis package imported')\n")
    (tmp_path / "proofs_check.py").write_text("raise ImportError('decoy proofs_check')\n")
    code = (
        "import bearcert; "
        "spec = bearcert.load_spec(bearcert.examples.text('paper-pyramid')); "
        "print(bearcert.certify(spec, tf=2.0, routes=()).verdict)"
    )
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() in {v.value for v in Verdict}
    cli = subprocess.run(
        [sys.executable, "-m", "bearcert", "check", "--example", "paper-pyramid"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert cli.returncode == 0, cli.stderr
    assert "leader-follower" in cli.stdout


def test_motion_family_is_one_interface_not_kind_branches() -> None:
    """Issue #11 item 2: the motion family is selected once (trajectory.MOTIONS); no stage
    compares the spec's ``motion.kind`` string or reaches into one implementation's fields."""
    import ast

    from bearcert.model.trajectory import MOTIONS, ExpressionMotion, Motion, SimilarityMotion

    assert {"similarity": SimilarityMotion, "expression": ExpressionMotion} == MOTIONS
    assert all(issubclass(c, Motion) for c in MOTIONS.values())
    root = Path(__file__).resolve().parents[1] / "analysis"
    offenders = []
    for path in root.rglob("*.py"):
        rel = path.relative_to(root).as_posix()
        if rel == "spec.py":  # the parser reads the kind it validates
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                consts = [
                    c.value for c in [node.left, *node.comparators] if isinstance(c, ast.Constant)
                ]
                if {"similarity", "expression"} & set(consts):
                    offenders.append(f"{rel}:{node.lineno}")
            if isinstance(node, ast.Attribute) and node.attr in {"axis", "rate", "p0"}:
                base = node.value
                if (
                    isinstance(base, ast.Name)
                    and base.id == "traj"
                    or (isinstance(base, ast.Attribute) and base.attr == "traj")
                ):
                    offenders.append(f"{rel}:{node.lineno} (traj.{node.attr})")
    assert not offenders, offenders


def test_every_motion_implements_the_interface() -> None:
    """Both implementations give the same answers where the families overlap: a planar circle
    written as an expression motion equals the similarity motion of the same formation."""
    import math

    import bearcert
    import numpy as np
    from bearcert.model.trajectory import DesiredTrajectory

    w = 0.4
    sim = bearcert.Spec.from_dict(
        {
            "name": "circle-similarity",
            "motion": {"kind": "similarity", "rotation": {"axis": [0, 0, 1], "rate": w}},
            "agent": [
                {"id": 1, "desired": [0, 0, 0]},
                {"id": 2, "desired": [1, 0, 0], "neighbors": [1], "kp": 3, "kd": 10},
            ],
        }
    )
    # p*(t) = R(t)^T p*(0) with R(t) = exp(w t [z]x): (cos wt, -sin wt, 0)
    expr = bearcert.Spec.from_dict(
        {
            "name": "circle-expression",
            "motion": {"kind": "expression", "period": 2 * math.pi / w},
            "agent": [
                {"id": 1, "trajectory": ["0", "0", "0"]},
                {
                    "id": 2,
                    "neighbors": [1],
                    "kp": 3,
                    "kd": 10,
                    "trajectory": [f"cos({w}*t)", f"-sin({w}*t)", "0"],
                },
            ],
        }
    )
    a, b = DesiredTrajectory(sim), DesiredTrajectory(expr)
    assert a.rotation is not None and b.rotation is None
    ts = np.linspace(0.0, 10.0, 23)
    for x, y in zip(a.states(ts), b.states(ts)):
        np.testing.assert_allclose(x, y, atol=1e-12)
    for x, y in zip(a.relative_states(ts, levels=3), b.relative_states(ts, levels=3)):
        np.testing.assert_allclose(x, y, atol=1e-12)
    for t in (0.0, 1.3, 7.7):
        for x, y in zip(a.states_at(t), b.states_at(t)):
            np.testing.assert_allclose(x, y, atol=1e-12)
    e = a.edges[0]
    lo, hi = b.distance_range(e)
    assert a.distance_range(e) == (1.0, 1.0) and abs(lo - 1) < 1e-12 and abs(hi - 1) < 1e-12
