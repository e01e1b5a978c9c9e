"""proofs_check: outcomes, counterexamples re-evaluated without sympy, and the deciders."""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from bearcert.cli import main
from bearcert.proofs_check.claims._symbols import lyapunov_identity, lyapunov_matrices
from bearcert.proofs_check.core import (
    ARGUED,
    EV_ARGUMENT,
    NUMERIC,
    PROVEN,
    REFUTED,
    UNDECIDED,
    Domain,
    decide_zero,
    proj,
    unit_vector,
)
from bearcert.proofs_check.registry import REGISTRY

# claims that must exist (the registry itself is the list that is checked for a decision)
REQUIRED = [
    "lemma1.pe_direction",
    "thm1.convergence",
    "thm1.cascade",
    "gains.equivalence",
    "lemmaA1.multi_neighbor",
    "cascade.hypothesis_H",
    "cascade.tie_factor",
    "thm2.cascade_step",
    "section5.not_bearing_rigid",
    "section5.rate_order",
    "pe.rotation_window",
    "pe.rotation_average",
    "prop.cascade_tight",
    "thm3.numeric_sanity",
    "rotating.error_equations",
    "rotating.linear_form",
    "rotating.cap_norm",
    "rotating.cap_angle",
    "validated.integral_bound",
    "validated.resonant_bound",
    "validated.first_exit",
    "proj.identities",
    "lemma1.two_directions",
    "remark.similarity_bearings",
    "thm1.estimator_error",
    "closedloop.cascade_B",
    "lyapunov.identity",
    "gains.psd",
    "lemma2.gamma2",
    "lemma2.alpha_bound",
    "lemmaA1.identity",
    "lemmaA1.factorisation",
    "lemmaA1.lambda_M",
    "lemmaA1.gamma",
    "lemmaA2.factorisations",
    "lemmaA2.hypothesis",
    "lemmaA2.tight_c",
    "thm3.young",
    "thm3.sigma",
    "thm3.rate",
    "thm3.tightened",
    "prop.cascade",
    "section5.gains",
    # issue #28: the missing claims
    "section5.relaxed_rigid",
    "remark.static_not_pe",
    "thm3.lambda_sigma",
    "lemmaA1.statement",
    # issue #28: Lemmas A1 and A2 as printed, once their proofs are corrected
    "lemmaA1.as_printed",
    "lemmaA2.statement",
]


def _num(cex: dict[str, str]) -> dict[str, float]:
    """The exact rational entries of a counterexample, as floats for numpy (parsed here)."""
    from fractions import Fraction

    out = {}
    for k, v in cex.items():
        try:
            out[k] = float(Fraction(v))
        except ValueError:
            continue  # an arb ball of the value (checked where it matters)
    return out


@pytest.fixture(scope="module")
def results(proofs_results):
    """run_checks() of every claim (tests/conftest.py: once per session, shared with
    test_certify's proofs report check)."""
    return {r.check.id: r for r in proofs_results}


# the only claims allowed to stay undecided, each for a stated reason
UNDECIDED_BY_DESIGN = {"cascade.hypothesis_H", "thm2.cascade_step"}
NUMERIC_BY_DESIGN = {"thm3.numeric_sanity", "section5.rate_order"}


def test_every_claim_registered_and_decided(results) -> None:
    assert set(REQUIRED) <= set(REGISTRY)
    assert set(results) == set(REGISTRY)
    for cid, r in results.items():
        assert r.outcome is not None, r.error
        if cid in UNDECIDED_BY_DESIGN:
            assert r.outcome.status == UNDECIDED, cid
        elif cid in NUMERIC_BY_DESIGN:
            assert r.outcome.status == NUMERIC, cid
        else:
            assert r.outcome.status in (PROVEN, ARGUED, REFUTED), (cid, r.outcome.summary)


def test_no_bare_proven_with_a_prose_step(results) -> None:
    for cid, r in results.items():
        o = r.outcome
        assert o.steps, f"{cid} lists no steps"
        prose = [s for s in o.steps if s.role == "claim" and s.evidence == EV_ARGUMENT]
        if prose:
            assert o.status != PROVEN, cid
            if o.status == ARGUED:
                assert (
                    o.summary.startswith(f"proven, {len(prose)} step")
                    and prose[0].name in o.summary
                )
        if o.status == PROVEN:
            assert all(
                s.status == PROVEN and s.evidence != EV_ARGUMENT
                for s in o.steps
                if s.role == "claim"
            )


def test_corrections_are_proven(results) -> None:
    for r in results.values():
        if r.outcome and r.outcome.status == REFUTED and r.outcome.correction:
            assert r.outcome.correction_status in (PROVEN, ARGUED), r.check.id


def test_refutations_come_from_a_refuted_step(results) -> None:
    for cid, r in results.items():
        if r.outcome.status == REFUTED:
            bad = [s for s in r.outcome.steps if s.role == "claim" and s.status == REFUTED]
            assert bad and bad[0].counterexample == r.outcome.counterexample, cid


# ---- every refutation's counterexample, re-evaluated numerically with numpy only ----
def test_gamma2_counterexample_numeric(results) -> None:
    cex = _num(results["lemma2.gamma2"].outcome.counterexample)
    kp, kd = cex["kp"], cex["kd"]
    paper = kp * (kd - kp * kd**2 / 4 - 1) / (kd * (kp + kd - 1))
    # lambda_M from the matrix M of Lemma A1 built numerically: its smallest eigenvalue bounds it
    c1, c2, c3 = kd - 1 / kd, kp / 2, kp / kd
    lam_M = (c1 * c3 - c2**2) / (c1 + c3)
    assert paper < 0 < lam_M  # the printed gamma_2 is negative at the paper's own gains
    y = np.array([0.3, -0.4, np.sqrt(1 - 0.25)])
    K = np.array([[0, -y[2], y[1]], [y[2], 0, -y[0]], [-y[1], y[0], 0]])
    M = np.block([[c3 * np.eye(3), c2 * K], [-c2 * K, c1 * np.eye(3)]])
    assert np.linalg.eigvalsh(M).min() >= lam_M - 1e-12


def test_lemmaA1_gamma_counterexample_numeric(results) -> None:
    c = _num(results["lemmaA1.gamma"].outcome.counterexample)
    e1, e2 = np.eye(3)[0], np.eye(3)[1]
    pi = np.eye(3) - np.outer(e1, e1)
    Gamma = np.block([[c["c3"] * pi, c["c2"] * pi], [c["c2"] * pi, c["c1"] * np.eye(3)]])
    x = np.concatenate([c["x1_tilde"] * e1, c["x2_tilde"] * e2])
    Sigma = np.block([[pi, np.zeros((3, 3))], [np.zeros((3, 3)), np.eye(3)]])
    lam = (c["c1"] * c["c3"] - c["c2"] ** 2) / (c["c1"] + c["c3"])
    assert x @ Gamma @ x < lam * c["alpha"] ** 2 * (x @ Sigma @ x)


def test_lemmaA2_factorisation_counterexample_numeric(results) -> None:
    c = _num(results["lemmaA2.factorisations"].outcome.counterexample)
    y1 = np.array([c["y1_1"], c["y1_2"], c["y1_3"]])
    y2 = np.array([c["y2_1"], c["y2_2"], c["y2_3"]])
    S = 2 * np.eye(3) - np.outer(y1, y1) - np.outer(y2, y2)
    Z, I = np.zeros((3, 3)), np.eye(3)
    A = np.block([[Z, -I], [c["c4"] * S, c["c5"] * I]])
    H = np.block([[S, Z], [Z, c["m"] * I]])
    D = np.block(
        [[c["c4"] ** 2 * I, c["c4"] * c["c5"] * I], [c["c4"] * c["c5"] * I, (c["c5"] ** 2 + 1) * I]]
    )
    assert np.abs(A.T @ A - H @ D @ H).max() > 0.5


def test_lemmaA2_hypothesis_counterexample_numeric(results) -> None:
    c = _num(results["lemmaA2.hypothesis"].outcome.counterexample)
    assert c["c3"] * c["c5"] > c["c4"] ** 2  # the lemma's hypothesis holds
    pi = np.diag([1.0, 1.0, 0.0])
    Q = np.block([[c["c3"] * pi, c["c2"] * pi], [c["c2"] * pi, c["m"] * c["c1"] * np.eye(3)]])
    x = np.array([c[f"x{k}"] for k in range(1, 7)])
    assert x @ Q @ x < 0 and abs(x @ Q @ x - c["xQx"]) < 1e-9
    S = pi
    A = np.block([[np.zeros((3, 3)), -np.eye(3)], [c["c4"] * S, c["c5"] * np.eye(3)]])
    for cc in (1.0, 10.0, 1e3, 1e6):  # no c works: Q has a negative direction
        assert np.linalg.eigvalsh(cc * Q - A.T @ A).min() < 0


def test_every_refutation_has_a_numeric_test(results) -> None:
    refuted = {cid for cid, r in results.items() if r.outcome and r.outcome.status == REFUTED}
    assert refuted == {
        "lemma2.gamma2",
        "lemmaA1.gamma",
        "lemmaA1.as_printed",  # its numeric test: tests/test_proofs_appendix.py
        "lemmaA2.factorisations",
        "lemmaA2.hypothesis",
    }


# ---- the deciders ----
def test_sign_flipped_Q_is_refuted() -> None:
    kp, kd = sp.symbols("kp kd", positive=True)
    y = unit_vector("y")
    A, P, Q = lyapunov_matrices(1, proj(y))
    wrong = Q.copy()
    wrong[0:3, 3:6] = -wrong[0:3, 3:6]  # flip the sign of the kp/2 pi block
    status, cex, _ = lyapunov_identity(wrong, A, P, Domain(unit_vectors=[y], positive=[kp, kd]))
    assert status == REFUTED and cex is not None
    # the counterexample is exact: a rational point of the sphere, checked here in Fractions
    from fractions import Fraction

    g = [Fraction(cex[f"y{k}"]) for k in (1, 2, 3)]
    assert sum(x * x for x in g) == 1
    status_true, _, _ = lyapunov_identity(Q, A, P, Domain(unit_vectors=[y], positive=[kp, kd]))
    assert status_true == PROVEN


def test_odd_powers_of_unit_component_are_proven() -> None:
    y = unit_vector("y")
    d = Domain(unit_vectors=[y])
    # y3^3 = y3 (1 - y1^2 - y2^2) on the sphere: naive substitution of y3^2 leaves y3^3 behind
    assert decide_zero(y[2] ** 3 - y[2] * (1 - y[0] ** 2 - y[1] ** 2), d)[0] == PROVEN
    assert (
        decide_zero(y[2] ** 5 * y[0] - y[0] * y[2] * (1 - y[0] ** 2 - y[1] ** 2) ** 2, d)[0]
        == PROVEN
    )
    assert decide_zero(y[2] ** 3 - y[2], d)[0] == REFUTED


def test_cli_proofs_json_and_report(tmp_path, capsys) -> None:
    rep = tmp_path / "p.md"
    assert (
        main(
            [
                "proofs",
                "--json",
                "--quiet",
                "--only",
                "lemma2.gamma2",
                "thm3.young",
                "--report",
                str(rep),
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema_version"] >= 2 and doc["bearcert_version"]
    out = doc["claims"]
    assert [d["id"] for d in out] == ["lemma2.gamma2", "thm3.young"]
    assert out[0]["status"] == "refuted" and "correction" in out[0] and "counterexample" in out[0]
    assert all(
        d["steps"] and {"name", "status", "evidence", "detail"} <= set(d["steps"][0]) for d in out
    )
    text = rep.read_text()
    assert text.index("lemma2.gamma2") < text.index("thm3.young")  # errata first


def test_cli_proofs_unknown_id(capsys) -> None:
    assert main(["proofs", "--only", "nope", "--quiet"]) == 2
    assert "--only" in capsys.readouterr().err


# ---- what certify rests on (proofs_check.status) and the ids analysis/ cites
def test_known_status_table_is_fresh(results) -> None:
    from bearcert.proofs_check.status import KNOWN, effective

    assert set(KNOWN) == set(results)
    for cid, r in results.items():
        assert KNOWN[cid] == effective(r.outcome), f"proofs_check/status.py KNOWN[{cid!r}] is stale"


def test_certify_dependencies_exist_and_H_is_listed() -> None:
    from bearcert.proofs_check.status import (
        DEPENDS_ON_FOR_CERTIFY,
        DEPENDS_ON_FOR_VALIDATED,
        KNOWN,
        rests_on,
    )

    assert set(DEPENDS_ON_FOR_CERTIFY + DEPENDS_ON_FOR_VALIDATED) <= set(KNOWN)
    rests = {d["id"]: d for d in rests_on()}
    assert rests["cascade.hypothesis_H"]["status"] == UNDECIDED
    assert all(d["status"] != PROVEN for d in rests.values())


def test_every_id_cited_in_analysis_exists_and_is_usable(results) -> None:
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "analysis"
    prefixes = {cid.split(".")[0] for cid in results}
    # not after a "/": docs/validated.md is a path, not the claim id "validated.md"
    pat = re.compile(r"(?<![/\w])(" + "|".join(sorted(prefixes)) + r")\.([A-Za-z_][A-Za-z0-9_]*)\b")
    import io
    import tokenize

    cited = set()
    for f in root.rglob(
        "*.py"
    ):  # ids cited in strings, docstrings and comments (not attribute access)
        toks = tokenize.generate_tokens(io.StringIO(f.read_text()).readline)
        for tok in toks:
            if tok.type in (tokenize.STRING, tokenize.COMMENT):
                text = re.sub(r"\{[^{}]*\}", "", tok.string)  # drop f-string fields
                cited |= {f"{a}.{b}" for a, b in pat.findall(text)}
    import importlib

    def is_code_name(
        cid: str,
    ) -> bool:  # "gains.check_gains" in a docstring names a function, not a claim
        mod, name = cid.split(".", 1)
        for pkg in (
            "bearcert.model",
            "bearcert.model.validated",
            "bearcert.certificate",
            "bearcert",
        ):
            try:
                if hasattr(importlib.import_module(f"{pkg}.{mod}"), name):
                    return True
            except ImportError:
                continue
        return False

    cited = {c for c in cited if c in results or not is_code_name(c)}
    missing = sorted(c for c in cited if c not in results)
    assert not missing, f"analysis/ cites unknown claim ids: {missing}"
    for cid in cited:
        o = results[cid].outcome
        if o.status == REFUTED:  # an erratum: analysis must use the (proven) correction
            assert o.correction and o.correction_status in (PROVEN, ARGUED), cid


# ---- mu for rotations in exact arithmetic
def test_exact_mu_rotation_against_the_closed_form() -> None:
    from fractions import Fraction

    from bearcert.model.pe import window_average_at_zero
    from bearcert.proofs_check.exact_pe import certify_mu_rotation

    cases = [
        ([["0", "-1", "0"]], [0, 0, 1]),
        ([["-0.3660254037844386", "-0.3660254037844386", "-1"]], [0, 0, 1]),
        ([["1", "0", "0"], ["0", "1", "1"]], [1, 2, 2]),
    ]
    for ds, axis in cases:
        cert = certify_mu_rotation(ds, axis, angle_over_pi=1)
        m0 = sum(
            np.eye(3) - np.outer(d, d) / (d @ d)
            for d in (np.array([float(v) for v in x]) for x in ds)
        )
        lam = np.linalg.eigvalsh(
            window_average_at_zero(
                m0, np.array(axis, float) / np.linalg.norm(axis), 0.4, np.pi / 0.4
            )
        )[0]
        assert cert.proven and cert.mu_q <= Fraction(lam) and lam - float(cert.mu_q) < 1e-6
        assert cert.evidence == "exact + interval"
        # the other side: a level just above lambda_min is not certified
        above = certify_mu_rotation(ds, axis, angle_over_pi=1, mu_float=lam * (1 + 1e-3) + 1e-3)
        assert above.mu_q <= Fraction(lam)


def test_exact_mu_rotation_rejects_a_level_above_lambda_min() -> None:
    import sympy as sp
    from bearcert.proofs_check.steps import ldl_psd

    # A(0) for one bearing e1 rotating about e3 over a half period: diag(1 - 1/2, 1/2, 1) + (2/pi) S1 = diag(1/2, 1/2, 1)
    A = sp.diag(sp.Rational(1, 2), sp.Rational(1, 2), 1)
    assert ldl_psd(A - sp.Rational(1, 2) * sp.eye(3))[0]
    assert not ldl_psd(A - (sp.Rational(1, 2) + sp.Rational(1, 10**12)) * sp.eye(3))[0]


def test_exact_mu_rotation_random_float_data_against_mpmath(monkeypatch) -> None:
    """Issue #17 made exact_pe use flint rationals and one Weyl-bounded check at the box centre.
    On random float data (exact binary values) mu_q must stay below lambda_min(A(0)) computed
    independently at 40 digits (mpmath quadrature of R(t)^T M0 R(t)), within 1e-7 of it; with the
    centre check disabled the vertex fallback certifies the same level."""
    from fractions import Fraction

    import mpmath
    from bearcert.proofs_check import exact_pe

    rng = np.random.default_rng(11)
    axis = [0.2, 0.1, 1.0]
    for _ in range(4):
        ds = [list(rng.normal(size=3)) for _ in range(int(rng.integers(1, 4)))]
        cert = exact_pe.certify_mu_rotation(ds, axis, angle_over_pi=1)
        with mpmath.workdps(40):
            a = mpmath.matrix(axis) / mpmath.norm(mpmath.matrix(axis))
            K = mpmath.matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            M0 = mpmath.zeros(3, 3)
            for d in ds:
                d = mpmath.matrix([mpmath.mpf(x) for x in d])
                M0 += mpmath.eye(3) - d * d.T / (d.T * d)[0]

            def entry(i, j):
                def f(th):
                    R = mpmath.eye(3) + mpmath.sin(th) * K + (1 - mpmath.cos(th)) * K * K
                    return (R.T * M0 * R)[i, j]

                return mpmath.quad(f, [0, mpmath.pi]) / mpmath.pi

            A = mpmath.matrix(3, 3)
            for i in range(3):
                for j in range(3):
                    A[i, j] = entry(i, j)
            lam = min(mpmath.eigsy(A)[0])
        assert cert.proven
        assert Fraction(cert.mu_q) <= Fraction(str(mpmath.nstr(lam, 30)))
        assert float(lam) - float(cert.mu_q) < 1e-7
        assert "centre" in cert.detail
        monkeypatch.setattr(exact_pe, "_frobenius_upper", lambda M: exact_pe.fmpq(10**90))
        fallback = exact_pe.certify_mu_rotation(ds, axis, angle_over_pi=1)
        monkeypatch.undo()
        assert fallback.proven and fallback.mu_q == cert.mu_q and "vertex" in fallback.detail


def test_frobenius_upper_bound_is_an_upper_bound() -> None:
    from bearcert.proofs_check.exact_pe import _frobenius_upper
    from flint import fmpq

    rng = np.random.default_rng(3)
    for _ in range(50):
        M = [
            [fmpq(*np.float64(x).as_integer_ratio()) for x in row]
            for row in rng.normal(size=(3, 3))
        ]
        s = _frobenius_upper(M)
        f2 = sum((x * x for row in M for x in row), fmpq(0))
        assert s * s >= f2 and float(s) <= 1.01 * float(f2) ** 0.5 + 1e-12


def test_no_counterexample_of_any_claim_is_a_float(results) -> None:
    """#28: every counterexample of every claim and step is exact text (rational or Arb ball)."""
    from fractions import Fraction

    seen = 0
    for cid, r in results.items():
        for cex in [r.outcome.counterexample] + [s.counterexample for s in r.outcome.steps]:
            for k, v in (cex or {}).items():
                seen += 1
                assert isinstance(v, str), (cid, k, v)
                if v.startswith("["):
                    assert "+/-" in v, (cid, k, v)
                elif k != "shape_mismatch":
                    assert not any(ch in v for ch in ".eE"), (cid, k, v)
                    Fraction(v)
    assert seen >= 20
