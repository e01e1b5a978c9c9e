"""Batched SDP certificates: many independent small LMI problems solved as one block-diagonal
Clarabel problem (no cvxpy compilation per follower), each answer re-checked on its own.

The per-follower problems of :mod:`bearcert.model.sdp` (``pe_sdp``: maximise mu s.t.
A_k - mu I >= 0; ``c_sdp``: minimise c s.t. c Q_s - W_s >= 0) share no variable, so stacking
them block-diagonally and optimising the sum of their objectives has every per-follower optimum
as its optimum.  The cones are self-dual, so the total duality gap is a sum of non-negative
per-block gaps: each follower's suboptimality is at most the total gap.  Problems are solved in
chunks of ``CHUNK`` followers with gap tolerances ``GAP_TOL`` so that the total gap of a chunk
is of the order of ``SDP_RECHECK_TOL`` at worst (in practice ~1e-10); a chunk that does not end
``Solved``, and any follower whose chunk answer fails its own re-check, is re-solved alone, so one
hard follower cannot spoil the others and the chunking never changes a result.

As in :mod:`bearcert.model.sdp`, only Clarabel's ``Solved`` status counts ("optimal"; its
AlmostSolved is reported as ``optimal_inaccurate`` and MaxIterations as ``user_limit``, both
rejected), and every value is re-checked by numpy eigenvalues before it is a certificate.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from ..tolerances import SDP_RECHECK_TOL as RECHECK_TOL
from .sdp import SDPResult, status_text

CHUNK = 32  # followers per block-diagonal problem
GAP_TOL = 1e-8  # Clarabel tol_gap_abs and tol_gap_rel for a chunk (its default)

_STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal_inaccurate",
    "MaxIterations": "user_limit",
    "MaxTime": "user_limit",
    "PrimalInfeasible": "infeasible",
    "DualInfeasible": "unbounded",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "AlmostDualInfeasible": "unbounded_inaccurate",
    "NumericalError": "solver_error",
    "InsufficientProgress": "solver_error",
}


@cache
def _svec_index(k: int) -> tuple[tuple[int, ...], tuple[int, ...], np.ndarray]:
    """Clarabel's PSDTriangleConeT order: upper triangle column by column, off-diagonal entries
    scaled by sqrt(2)."""
    rows, cols, scale = [], [], []
    for c in range(k):
        for r in range(c + 1):
            rows.append(r)
            cols.append(c)
            scale.append(1.0 if r == c else math.sqrt(2.0))
    return tuple(rows), tuple(cols), np.array(scale)


def svec(mats: np.ndarray) -> np.ndarray:
    """(..., k, k) symmetric -> (..., k(k+1)/2) in Clarabel's scaled triangle order."""
    k = mats.shape[-1]
    r, c, s = _svec_index(k)
    return mats[..., list(r), list(c)] * s


def _solve_chunk(
    q: np.ndarray, blocks: list[list[tuple[np.ndarray, np.ndarray]]], k: int
) -> list[tuple[str, float | None]]:
    """(status, x_f) per variable: the whole chunk at once; a chunk that does not end Solved is
    split in halves (recursively), and a single follower is finally solved with Clarabel's
    default tolerances, so one hard follower costs O(log CHUNK) extra solves, not CHUNK."""
    gap = GAP_TOL if len(blocks) > 1 else None
    try:
        status, x = _solve_blocks(q, blocks, k, gap)
    except Exception as exc:  # noqa: BLE001 - a solver failure is a status, not a crash
        status, x = f"solver_error: {exc}", None
    if x is not None:
        return [(status, float(v)) for v in x]
    if len(blocks) == 1:
        return [(status, None)]
    h = len(blocks) // 2
    return _solve_chunk(q[:h], blocks[:h], k) + _solve_chunk(q[h:], blocks[h:], k)


def _solve_blocks(
    q: np.ndarray, blocks: list[list[tuple[np.ndarray, np.ndarray]]], k: int, gap: float | None
) -> tuple[str, np.ndarray | None]:
    """min q^T x s.t. b_fj - a_fj x_f in S^k_+ for every block j of variable f.

    ``blocks[f]`` lists (a, b) pairs of svec'd k x k matrices: the constraint is
    svec^-1(b - a x_f) >= 0."""
    import clarabel
    from scipy.sparse import csc_matrix

    nv = len(blocks)
    d = k * (k + 1) // 2
    rows, cols, vals, b = [], [], [], []
    r0 = 0
    cones = []
    for f, cons in enumerate(blocks):
        for a, bb in cons:
            nz = np.nonzero(a)[0]
            rows.extend((r0 + nz).tolist())
            cols.extend([f] * nz.size)
            vals.extend(a[nz].tolist())
            b.append(bb)
            cones.append(clarabel.PSDTriangleConeT(k))
            r0 += d
    A = csc_matrix((vals, (rows, cols)), shape=(r0, nv))
    P = csc_matrix((nv, nv))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    if gap is not None:
        settings.tol_gap_abs = gap
        settings.tol_gap_rel = gap
    solver = clarabel.DefaultSolver(P, q, A, np.concatenate(b), cones, settings)
    sol = solver.solve()
    status = _STATUS.get(str(sol.status).split(".")[-1], f"solver status {sol.status}")
    return status, (np.asarray(sol.x, dtype=float) if status == "optimal" else None)


def _not_optimal(status: str, recheck: float | None) -> SDPResult:
    return SDPResult(
        None,
        status,
        recheck,
        False,
        f"solver status {status_text(status)}: not a certificate",
        "status is not optimal" if status != "optimal" else "no value returned",
    )


def _pe_result(a: np.ndarray, status: str, x: float | None) -> SDPResult:
    """The re-check of :func:`bearcert.model.sdp.pe_sdp`, for one follower's answer."""
    recheck = float(np.linalg.eigvalsh(a).min())
    if x is None:
        return _not_optimal(status, recheck)
    slack = float(np.linalg.eigvalsh(a - x * np.eye(3)).min())
    feasible = slack >= -RECHECK_TOL
    agree = abs(x - recheck) <= RECHECK_TOL * max(1.0, abs(recheck))
    why = None
    if not feasible:
        why = f"optimum infeasible by {-slack:.2g} (tol {RECHECK_TOL})"
    elif not agree:
        why = (
            f"optimum {x:.10g} differs from the re-check {recheck:.10g} by {abs(x - recheck):.2g} "
            f"(tol {RECHECK_TOL})"
        )
    return SDPResult(
        x,
        status,
        recheck,
        feasible and agree,
        f"status {status}; re-check min eigenvalue {recheck:.10g}; |diff| {abs(x - recheck):.2g} (tol {RECHECK_TOL})",
        why,
    )


def _c_result(Qs, Ws, status: str, x: float | None) -> SDPResult:
    """The re-check of :func:`bearcert.model.sdp.c_sdp`, for one answer."""
    if x is None:
        return _not_optimal(status, None)
    worst = min(float(np.linalg.eigvalsh(x * q - w)[0]) for q, w in zip(Qs, Ws))
    ok = worst >= -RECHECK_TOL * max(1.0, x)
    return SDPResult(
        x,
        status,
        worst,
        ok,
        f"status {status}; min eigenvalue of c Q - A^T A at the optimum {worst:.3g}",
        None if ok else f"c Q - A^T A not PSD at the optimum (min eigenvalue {worst:.3g})",
    )


def pe_sdp_batch(averages: list[np.ndarray]) -> list[SDPResult]:
    """``pe_sdp`` for many followers at once: averages[f] is follower f's stack (K_f, 3, 3)."""
    out: list[SDPResult] = []
    eye = svec(np.eye(3))
    for s0 in range(0, len(averages), CHUNK):
        chunk = averages[s0 : s0 + CHUNK]
        blocks = [[(eye, b) for b in svec(0.5 * (a + np.swapaxes(a, -1, -2)))] for a in chunk]
        sols = _solve_chunk(-np.ones(len(chunk)), blocks, 3)
        for f, (a, (status, x)) in enumerate(zip(chunk, sols)):
            res = _pe_result(a, status, x)
            if not res.certified and len(chunk) > 1 and x is not None:  # re-solve it alone
                ((status, x),) = _solve_chunk(-np.ones(1), blocks[f : f + 1], 3)
                res = _pe_result(a, status, x)
            out.append(res)
    return out


def c_sdp_batch(problems: list[tuple[list[np.ndarray], list[np.ndarray]]]) -> list[SDPResult]:
    """``c_sdp`` for many (Qs, Ws) at once: minimise c s.t. c Q_s - W_s >= 0 (2x2 blocks)."""
    out: list[SDPResult] = []
    for s0 in range(0, len(problems), CHUNK):
        chunk = problems[s0 : s0 + CHUNK]
        blocks = [[(-svec(q), -svec(w)) for q, w in zip(Qs, Ws)] for Qs, Ws in chunk]
        sols = _solve_chunk(np.ones(len(chunk)), blocks, 2)
        for f, ((Qs, Ws), (status, x)) in enumerate(zip(chunk, sols)):
            res = _c_result(Qs, Ws, status, x)
            if not res.certified and len(chunk) > 1 and x is not None:  # re-solve it alone
                ((status, x),) = _solve_chunk(np.ones(1), blocks[f : f + 1], 2)
                res = _c_result(Qs, Ws, status, x)
            out.append(res)
    return out
