"""PE levels, SDP certificates, gamma and c (issue #4)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from bearcert import examples
from bearcert.certificate.pecert import analyse_pe, window_averages_by_quadrature
from bearcert.cli import main
from bearcert.model.bounds import c_bound, gamma_bound, lambda_pair
from bearcert.model.gains import a_matrix, q_matrix
from bearcert.model.pe import pe_closed_form, pe_quadrature
from bearcert.model.sdp import pe_sdp
from bearcert.model.trajectory import DesiredTrajectory
from bearcert.spec import parse_spec
from hypothesis import given, settings
from hypothesis import strategies as st

from .helpers import assert_close


def _traj(name: str) -> DesiredTrajectory:
    return DesiredTrajectory(examples.load(name))


def test_paper_pyramid_agent2_mu_half() -> None:
    tr = _traj("paper-pyramid")
    T = math.pi / 0.4
    lvl = pe_closed_form(tr, 2, T)
    assert abs(lvl.lower - 0.5) <= 1e-9 and lvl.lower <= 0.5
    starts = np.linspace(0, 2 * math.pi / 0.4, 8, endpoint=False)
    sdp = pe_sdp(window_averages_by_quadrature(tr, 2, T, starts))
    assert sdp.status == "optimal" and sdp.certified
    assert abs(sdp.value - 0.5) <= 1e-9


def test_static_pyramid_not_pe_with_reason(capsys) -> None:
    assert main(["pe", "--example", "static-pyramid", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    for f in out["followers"]:
        assert not f["pe"] and f["mu"] <= 0
        assert "neither condition of Lemma 1" in f["lemma1"]["text"]


def test_closed_form_equals_sdp_equals_brute_force_eigenvalue() -> None:
    tr = _traj("paper-pyramid")
    T = 5.0
    lvl = pe_closed_form(tr, 4, T)
    starts = np.linspace(0, 2 * math.pi / 0.4, 64, endpoint=False)
    avgs = window_averages_by_quadrature(tr, 4, T, starts, n=4001)
    brute = float(np.linalg.eigvalsh(avgs).min())
    sdp = pe_sdp(avgs)
    assert sdp.certified
    assert_close(lvl.upper, brute, rtol=1e-7, what="closed form vs brute force")
    assert_close(sdp.value, brute, rtol=1e-6, what="SDP vs eigenvalue")
    # every window has the same spectrum for a constant-rate rotation
    assert np.ptp(np.linalg.eigvalsh(avgs)[:, 0]) < 1e-9


@settings(max_examples=25)
@given(
    rate=st.floats(0.1, 3.0).map(lambda x: round(x, 4)),
    frac=st.floats(0.05, 2.0),
    tilt=st.floats(0.0, 1.0).map(lambda x: round(x, 3)),
)
def test_quadrature_lower_bound_never_exceeds_closed_form(
    rate: float, frac: float, tilt: float
) -> None:
    text = examples.text("paper-pyramid").replace(
        "axis = [0, 0, 1], rate = 0.4", f"axis = [{tilt}, 0, 1], rate = {rate}"
    )
    tr = DesiredTrajectory(parse_spec(text))
    T = frac * 2 * math.pi / rate
    for agent in (2, 3, 4):
        exact = pe_closed_form(tr, agent, T)
        quad = pe_quadrature(tr, agent, T, per_window=400)
        assert quad.lower <= exact.upper + 1e-12, (agent, quad.lower, exact.upper)
        assert exact.upper - quad.lower < 0.01  # and it is not vacuous


def test_c_tight_is_valid_and_tight() -> None:
    rng = np.random.default_rng(3)
    for m, kp, kd in ((1, 3.0, 10.0), (2, 1.5, 5.0), (3, 0.4, 2.0)):
        from fractions import Fraction

        cb = c_bound(2, Fraction(str(kp)), Fraction(str(kd)), m)
        assert cb.exact_check and cb.tight <= cb.lemma
        for _ in range(200):  # random bearing configurations: c Q - A^T A >= 0
            g = rng.normal(size=(m, 3))
            g /= np.linalg.norm(g, axis=1, keepdims=True)
            S = sum(np.eye(3) - np.outer(x, x) for x in g)
            A, Q = a_matrix(kp, kd, S), q_matrix(kp, kd, S, m)
            assert np.linalg.eigvalsh(cb.tight * Q - A.T @ A).min() >= -1e-9 * cb.tight
        # coplanar bearings (s = m attained): a slightly smaller c fails
        ang = rng.uniform(0, 2 * np.pi, size=m) if m > 1 else np.zeros(1)
        S = sum(
            np.eye(3) - np.outer(v, v)
            for v in np.stack([np.cos(ang), np.sin(ang), 0 * ang], axis=1)
        )
        if m > 1:
            S = m * np.eye(3) - sum(
                np.outer(v, v) for v in np.stack([np.cos(ang), np.sin(ang), 0 * ang], axis=1)
            )
        A, Q = a_matrix(kp, kd, S), q_matrix(kp, kd, S, m)
        assert np.linalg.eigvalsh(0.999 * cb.tight * Q - A.T @ A).min() < 0


def test_gamma_tight_dominates_paper_route_and_is_valid() -> None:
    for kp, kd, m in ((3.0, 10.0, 1), (1.5, 5.0, 2)):
        lam_M, lam_min = lambda_pair(kp, kd, m)
        assert 0 < lam_M <= lam_min
        g = gamma_bound(2, kp, kd, m, 2.0, [(1.0, 1.5), (0.8, 0.9)])
        assert 0 < g.paper <= g.tight
        # lambda_min(M) is the smallest eigenvalue of the 6x6 M of Lemma A1 (numpy)
        from bearcert.model.gains import lyapunov_constants
        from bearcert.model.geometry import skew

        c1, c2, c3 = lyapunov_constants(kp, kd, m)
        K = skew(np.array([0.6, 0.0, 0.8]))
        M = np.block([[c3 * np.eye(3), c2 * K], [-c2 * K, c1 * np.eye(3)]])
        assert_close(np.linalg.eigvalsh(M).min(), lam_min, rtol=1e-10, what="lambda_min(M)")


def test_pe_json_fields(capsys) -> None:
    assert main(["pe", "--example", "lff-5", "--json", "--window", "3.0"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["window"] == 3.0
    f3 = next(f for f in out["followers"] if f["id"] == 3)
    assert f3["m"] == 2 and f3["lemma1"]["pair"] == [1, 2] and f3["lemma1"]["epsilon"] > 0
    assert f3["sdp"]["certified"] and abs(f3["sdp"]["mu"] - f3["mu"]) < 1e-6


def test_bad_window_is_input_error(capsys) -> None:
    assert main(["pe", "--window", "-1"]) == 2
    assert "--window" in capsys.readouterr().err


def test_expression_motion_labelled_quadrature() -> None:
    """Expression motions: analyse_pe reports the level proven on a cover of the proven period
    (validated), below the quadrature's attained value; the quadrature itself names its proven
    derivative bound."""
    from bearcert.model.pe import pe_quadrature
    from bearcert.model.trajectory import DesiredTrajectory

    spec = examples.load("orbit-expr")
    T, rows = analyse_pe(spec, with_sdp=False)
    traj = DesiredTrajectory(spec)
    for r in rows:
        quad = pe_quadrature(traj, r.agent, T)
        assert quad.method == "quadrature" and "derivative bound" in quad.coverage
        assert "proven" in quad.coverage
        assert r.level.method == "validated cover" and r.level.validated
        assert 0 < r.level.lower <= quad.upper


def test_coincident_desired_positions_is_input_error(tmp_path, capsys) -> None:
    text = examples.text("paper-pyramid").replace("desired = [0, 1, 0]", "desired = [0, 0, 0]")
    p = tmp_path / "c.toml"
    p.write_text(text)
    assert main(["pe", str(p)]) == 2
    err = capsys.readouterr().err
    assert "agents 2 and 1" in err and "t = 0" in err


@pytest.mark.parametrize("name", ["paper-pyramid", "lff-5", "breathing-pyramid"])
def test_sdp_agrees_with_closed_form_on_examples(name: str) -> None:
    _, rows = analyse_pe(examples.load(name))
    for r in rows:
        assert r.sdp.certified and abs(r.sdp.value - r.level.upper) < 1e-6
        assert r.c.sdp is not None and abs(r.c.sdp - r.c.tight) < 1e-5 * r.c.tight
