"""SDP certificates with cvxpy + Clarabel, each re-checked before it counts.

A solver status other than ``optimal`` is never a certificate (cvxpy maps Clarabel's
AlmostSolved to ``optimal_inaccurate``, and MaxIterations to ``user_limit``: both rejected).
The returned value is re-checked by an independent eigenvalue computation.

Every result carries the solver status, and ``SDPResult.reason`` is the one-line reason (status
first) that a verdict depending on the SDP must quote: "SDP not a certificate: solver status
optimal_inaccurate (Clarabel AlmostSolved: ...)" instead of a bare "mu undecided".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..tolerances import SDP_RECHECK_TOL as RECHECK_TOL

# what cvxpy's status strings mean for Clarabel (cvxpy maps the native status onto these)
_STATUS_MEANING = {
    "optimal": "Clarabel Solved",
    "optimal_inaccurate": "Clarabel AlmostSolved: tolerances not reached",
    "user_limit": "Clarabel MaxIterations/MaxTime: stopped early",
    "infeasible": "primal infeasible",
    "unbounded": "dual infeasible",
    "infeasible_inaccurate": "Clarabel AlmostPrimalInfeasible",
    "unbounded_inaccurate": "Clarabel AlmostDualInfeasible",
}


def status_text(status: str) -> str:
    """``status (meaning)`` for a cvxpy status string, e.g. 'optimal_inaccurate (Clarabel
    AlmostSolved: ...)'."""
    meaning = _STATUS_MEANING.get(status)
    return f"{status} ({meaning})" if meaning else status


@dataclass(frozen=True)
class SDPResult:
    value: float | None
    status: str
    recheck: float | None  # the same quantity from numpy eigenvalues
    certified: bool
    detail: str
    why: str | None = None  # short cause when not certified (status, infeasible optimum, ...)

    @property
    def reason(self) -> str:
        """One line with the solver status, for any verdict or reason that depends on the SDP."""
        head = "SDP certificate" if self.certified else "SDP not a certificate"
        tail = f": {self.why}" if self.why and not self.certified else ""
        return f"{head} (solver status {status_text(self.status)}){tail}"


def _solve(problem) -> str:
    import cvxpy as cp

    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        return f"solver_error: {str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__}"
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
        return SDPResult(
            None,
            status,
            recheck,
            False,
            f"solver status {status_text(status)}: not a certificate",
            "status is not optimal" if status != cp.OPTIMAL else "no value returned",
        )
    val = float(mu.value)
    # the SDP optimum must be feasible (A_k - val I PSD up to tolerance) and match the eigenvalue
    slack = float(np.linalg.eigvalsh(averages - val * np.eye(3)).min())
    feasible = slack >= -RECHECK_TOL
    agree = abs(val - recheck) <= RECHECK_TOL * max(1.0, abs(recheck))
    ok = feasible and agree
    why = None
    if not feasible:
        why = f"optimum infeasible by {-slack:.2g} (tol {RECHECK_TOL})"
    elif not agree:
        why = f"optimum {val:.10g} differs from the re-check {recheck:.10g} by {abs(val - recheck):.2g} (tol {RECHECK_TOL})"
    return SDPResult(
        val,
        status,
        recheck,
        ok,
        f"status {status}; re-check min eigenvalue {recheck:.10g}; |diff| {abs(val - recheck):.2g} (tol {RECHECK_TOL})",
        why,
    )


def c_sdp(Qs: list[np.ndarray], Ws: list[np.ndarray]) -> SDPResult:
    """minimise c s.t. c Q_s - W_s >= 0 for the 2x2 blocks at s = 0 and s = m."""
    import cvxpy as cp

    c = cp.Variable()
    cons = [c * cp.Constant(q) - cp.Constant(w) >> 0 for q, w in zip(Qs, Ws)]
    prob = cp.Problem(cp.Minimize(c), cons)
    status = _solve(prob)
    if status != cp.OPTIMAL or c.value is None:
        return SDPResult(
            None,
            status,
            None,
            False,
            f"solver status {status_text(status)}: not a certificate",
            "status is not optimal" if status != cp.OPTIMAL else "no value returned",
        )
    val = float(c.value)
    worst = min(float(np.linalg.eigvalsh(val * q - w)[0]) for q, w in zip(Qs, Ws))
    ok = worst >= -RECHECK_TOL * max(1.0, val)
    return SDPResult(
        val,
        status,
        worst,
        ok,
        f"status {status}; min eigenvalue of c Q - A^T A at the optimum {worst:.3g}",
        None if ok else f"c Q - A^T A not PSD at the optimum (min eigenvalue {worst:.3g})",
    )
