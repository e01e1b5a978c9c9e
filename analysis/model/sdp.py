"""SDP certificates with cvxpy + Clarabel, each re-checked before it counts.

A solver status other than ``optimal`` is never a certificate (cvxpy maps Clarabel's
AlmostSolved to ``optimal_inaccurate``, and MaxIterations to ``user_limit``: both rejected).
The returned value is re-checked by an independent eigenvalue computation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..tolerances import SDP_RECHECK_TOL as RECHECK_TOL


@dataclass(frozen=True)
class SDPResult:
    value: float | None
    status: str
    recheck: float | None  # the same quantity from numpy eigenvalues
    certified: bool
    detail: str


def _solve(problem) -> str:
    import cvxpy as cp

    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        return f"solver_error: {exc}"
    return str(problem.status)


def pe_sdp(averages: np.ndarray) -> SDPResult:
    """maximise mu s.t. A_k - mu I >= 0 for every window average A_k (stack (K, 3, 3))."""
    import cvxpy as cp

    mu = cp.Variable()
    cons = [cp.Constant((a + a.T) / 2) - mu * np.eye(3) >> 0 for a in averages]
    prob = cp.Problem(cp.Maximize(mu), cons)
    status = _solve(prob)
    recheck = float(np.linalg.eigvalsh(averages).min())
    if status != cp.OPTIMAL or mu.value is None:
        return SDPResult(None, status, recheck, False, f"solver status {status}: not a certificate")
    val = float(mu.value)
    # the SDP optimum must be feasible (A_k - val I PSD up to tolerance) and match the eigenvalue
    feasible = float(np.linalg.eigvalsh(averages - val * np.eye(3)).min()) >= -RECHECK_TOL
    agree = abs(val - recheck) <= RECHECK_TOL * max(1.0, abs(recheck))
    ok = feasible and agree
    return SDPResult(
        val,
        status,
        recheck,
        ok,
        f"status {status}; re-check min eigenvalue {recheck:.10g}; |diff| {abs(val - recheck):.2g} (tol {RECHECK_TOL})",
    )


def c_sdp(Qs: list[np.ndarray], Ws: list[np.ndarray]) -> SDPResult:
    """minimise c s.t. c Q_s - W_s >= 0 for the 2x2 blocks at s = 0 and s = m."""
    import cvxpy as cp

    c = cp.Variable()
    cons = [c * cp.Constant(q) - cp.Constant(w) >> 0 for q, w in zip(Qs, Ws)]
    prob = cp.Problem(cp.Minimize(c), cons)
    status = _solve(prob)
    if status != cp.OPTIMAL or c.value is None:
        return SDPResult(None, status, None, False, f"solver status {status}: not a certificate")
    val = float(c.value)
    worst = min(float(np.linalg.eigvalsh(val * q - w)[0]) for q, w in zip(Qs, Ws))
    ok = worst >= -RECHECK_TOL * max(1.0, val)
    return SDPResult(
        val,
        status,
        worst,
        ok,
        f"status {status}; min eigenvalue of c Q - A^T A at the optimum {worst:.3g}",
    )
