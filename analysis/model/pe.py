"""PE levels of the desired bearings (Definition 1 [def:pe of matrix], Definition [def:pe_formation]).

mu_i(T) = inf_t lambda_min( (1/T) int_t^{t+T} sum_{j in N_i} pi_{g_ij*(tau)} dtau ).

* Constant-rate rotation (any scale / translation): sum pi_{g*}(t) = R(t)^T M0 R(t) (Remark after
  Theorem 1), a trigonometric polynomial of degree 2 in w t, so the window average has a closed
  form; and since R(t + s) = R(t) R(s), the average over [t, t+T] is R(t)^T A(0) R(t): the same
  spectrum for every t, so mu = lambda_min(A(0)) holds for all t (minus a stated guard band).
* Any other motion: cumulative trapezoid quadrature (O(samples), no per-window loop), with the
  trapezoid error bound h^2 sup||F''||/12 and the window-start Lipschitz constant m/T; sup||F''||
  is bounded from sampled derivatives of the relative positions, so that result is labelled
  ``quadrature`` (numeric evidence, not a proof).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..status import Evidence
from ..tolerances import PE_EIGEN_GUARD as GUARD
from ..tolerances import PE_QUADRATURE_MAX_SAMPLES
from .geometry import proj, rotation
from .trajectory import DesiredTrajectory, Edge, RigidRotation


@dataclass(frozen=True)
class PELevel:
    """PE level of sum_j pi_{g_ij*} for one follower over windows of length ``window``.

    ``lower`` is the reported level (a proven lower bound for ``closed-form``; numeric evidence for
    ``quadrature``), ``upper`` a value attained by some window (so inf <= upper), ``argmin_t`` the
    start of that window, ``span`` the range of window starts covered and ``coverage`` how "for
    all t" is covered."""

    agent: int
    window: float
    lower: float
    upper: float
    argmin_t: float
    method: str
    coverage: str
    guard: float
    validated: bool = False  # True when ``lower`` is proven by ball arithmetic (not a float)
    # quadrature only: how the bound on the integrand's derivative behind the trapezoid error was
    # obtained (VALIDATED: proven by ball arithmetic; NUMERIC: from samples); None otherwise
    derivative_bound: Evidence | None = None

    @property
    def pe(self) -> bool:
        return self.lower > 0.0

    @property
    def refuted(self) -> bool:
        """mu = 0 is SHOWN (a refutation of PE), not merely not excluded: only the closed form can
        show it (its value <= 0, a single constant bearing exactly 0).  A quadrature value <= 0
        is floating-point noise around a window average of projectors, which is positive
        semidefinite for every window, so it refutes nothing and PE stays undecided (the red
        team's 1e-12 s horizon: a trapezoid minimum of -2.3e-15 had been reported NOT PE)."""
        return self.method == "closed-form" and self.upper <= 0.0

    @property
    def sigma_level(self) -> float:
        """PE level of Sigma_i = blkdiag(sum pi, I): min(mu, 1) (block-diagonal average)."""
        return min(self.lower, 1.0)


def _rotation(traj: DesiredTrajectory) -> RigidRotation:
    rot = traj.rotation
    if rot is None:
        raise ValueError("the closed forms need rigidly rotating bearings (a similarity motion)")
    return rot


def _lmin(stack: np.ndarray) -> np.ndarray:
    return np.linalg.eigvalsh(stack)[..., 0]


# ----------------------------------------------------------------------------- closed form
@lru_cache(maxsize=64)
def _axis_matrices(axis: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, Pp, K) = (a a^T, I - a a^T, [a]x) of a unit axis, once per axis (every follower of a
    formation shares it; issue #17)."""
    from .geometry import skew

    a = np.asarray(axis)
    P = np.outer(a, a)
    out = (P, np.eye(3) - P, skew(a))
    for m in out:
        m.setflags(write=False)
    return out


def rotation_coefficients(m0: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, ...]:
    """(C0, C1, S1, C2, S2) with R(th)^T M0 R(th) = C0 + C1 cos th + S1 sin th + C2 cos 2th + S2 sin 2th,
    R(th) = exp(th [a]x) = P + cos th Pp + sin th K (P = a a^T, Pp = I - P, K = [a]x)."""
    P, Pp, K = _axis_matrices(tuple(float(x) for x in np.asarray(axis, dtype=float)))
    C0 = P @ m0 @ P + 0.5 * (Pp @ m0 @ Pp - K @ m0 @ K)
    C1 = P @ m0 @ Pp + Pp @ m0 @ P
    S1 = P @ m0 @ K - K @ m0 @ P
    C2 = 0.5 * (Pp @ m0 @ Pp + K @ m0 @ K)
    S2 = 0.5 * (Pp @ m0 @ K - K @ m0 @ Pp)
    return C0, C1, S1, C2, S2


def window_average_at_zero(
    m0: np.ndarray, axis: np.ndarray, rate: float, window: float
) -> np.ndarray:
    """A(0) = (1/T) int_0^T R(tau)^T M0 R(tau) dtau in closed form (R(tau) = exp(w tau [a]x))."""
    C0, C1, S1, C2, S2 = rotation_coefficients(m0, axis)
    wT = rate * window
    return (
        C0
        + (C1 * math.sin(wT) + S1 * (1.0 - math.cos(wT))) / wT
        + (C2 * math.sin(2 * wT) + S2 * (1.0 - math.cos(2 * wT))) / (2 * wT)
    )


def pe_closed_form(
    traj: DesiredTrajectory, agent: int, window: float, edges: list[Edge] | None = None
) -> PELevel:
    """PE level for a constant-rate rotation about a fixed axis (any scale and translation).

    Because R(t + s) = R(t) R(s) (check ``pe.rotation_window`` in proofs_check), the window average
    starting at t is A(t) = R(t)^T A(0) R(t): every window has the same spectrum, so
    mu = lambda_min(A(0)) exactly, for all t.  The eigenvalue of the 3x3 closed form is computed
    in floating point and reported minus a guard band."""
    edges = edges if edges is not None else traj.edges_of(agent)
    g0 = traj.bearings(np.zeros(1), edges)[0]
    m0 = proj(g0).sum(axis=0)
    guard = GUARD * max(1.0, len(edges))
    rot = _rotation(traj)
    if rot.rate == 0.0:
        a0, coverage = m0, "constant bearings: every window is the same"
    else:
        a0 = window_average_at_zero(m0, rot.axis, rot.rate, window)
        period = rot.period
        coverage = (
            "all t: the window average at t is R(t)^T A(0) R(t) (same spectrum for every t; "
            f"bearings periodic, period {period:.6g} s)"
        )
    lam = float(_lmin(a0[None])[0])
    if rot.rate == 0.0 and len(edges) == 1:
        lam = 0.0  # exact: a single constant bearing g is in the kernel of pi_g
        coverage += "; one constant bearing: mu = 0 exactly"
    return PELevel(agent, window, lam - guard, lam, 0.0, "closed-form", coverage, guard)


# ----------------------------------------------------------------------------- quadrature
def pe_quadrature(
    traj: DesiredTrajectory,
    agent: int,
    window: float,
    *,
    per_window: int = 2000,
    edges: list[Edge] | None = None,
) -> PELevel:
    """Quadrature lower bound (cumulative trapezoid), for any motion.  Numeric evidence: the
    bound on sup ||F''|| comes from sampled derivatives."""
    edges = edges if edges is not None else traj.edges_of(agent)
    m = len(edges)
    if traj.period is not None:
        span, coverage = traj.period, f"one period ({traj.period:.6g} s) of window starts"
    elif traj.horizon is not None:
        span = traj.horizon - window
        if span < 0:
            raise ValueError("window longer than the horizon")
        coverage = (
            f"finite horizon only: window starts in [0, {span:.6g}] (horizon {traj.horizon:.6g} s)"
        )
    else:
        span, coverage = window, "constant bearings"
    h = window / per_window
    n_starts = max(1, int(math.ceil(span / h)))
    if n_starts + per_window > PE_QUADRATURE_MAX_SAMPLES:  # a tiny window over a long span
        from ..errors import NumericResolutionError

        raise NumericResolutionError(
            "PE level mu_i (Definition 1, quadrature)",
            f"window T = {window:.3g} s is too short for a span of {span:.4g} s: the quadrature "
            f"would need {n_starts + per_window:.3g} samples (limit {PE_QUADRATURE_MAX_SAMPLES:.3g}); "
            "use a longer window",
            agent,
        )
    ts = np.arange(n_starts + per_window + 1) * h
    F = proj(traj.bearings(ts, edges)).sum(axis=1)  # (N, 3, 3)
    cum = np.concatenate([np.zeros((1, 3, 3)), np.cumsum(0.5 * h * (F[1:] + F[:-1]), axis=0)])
    avg = (cum[per_window : per_window + n_starts + 1] - cum[: n_starts + 1]) / window
    vals = _lmin(avg)
    k = int(np.argmin(vals))
    lip = _proven_derivative_bound(traj, agent, edges)
    if lip is not None:
        # trapezoid error of a function with ||F'|| <= L: <= L h^2 / 4 per step, L h / 4 for the
        # window average (operator norm, so for its eigenvalues too); L proven by ball arithmetic
        quad_err, how = lip * h / 4.0, f"derivative bound {lip:.3g} proven"
        dev = Evidence.VALIDATED
    else:
        # bound on ||F''|| <= sum_j (2||g''|| + 2||g'||^2), ||g'|| <= ||p'||/r, ||g''|| <= ||p''||/r + 3||p'||^2/r^2
        pr, vr, ar = traj.relative_states(ts, edges, 3)  # this follower's edges only
        dp = np.linalg.norm(vr, axis=-1)
        ddp = np.linalg.norm(ar, axis=-1)
        r = np.linalg.norm(pr, axis=-1)
        g1 = dp / r
        g2 = ddp / r + 3 * g1**2
        f2 = 1.1 * float(np.max(np.sum(2 * g2 + 2 * g1**2, axis=1)))
        quad_err, how = h * h * f2 / 12.0, "derivative bound sampled"
        dev = Evidence.NUMERIC
    lip_err = (m / window) * (h / 2)  # ||A(t) - A(s)|| <= m |t - s| / T since 0 <= F <= m I
    guard = GUARD * max(1, m)
    lower = float(vals[k]) - quad_err - lip_err - guard
    # an upper bound of the inf: the attained value plus the quadrature error, but never above m
    # (0 <= sum of m projectors <= m I) unless the value itself is impossible (kept for sanity)
    upper = float(vals[k]) + quad_err
    if float(vals[k]) <= m < upper:
        upper = float(m)
    return PELevel(
        agent,
        window,
        lower,
        upper,
        float(ts[k]),
        "quadrature",
        coverage + f"; trapezoid h = {h:.3g}, error {quad_err:.2g} + {lip_err:.2g} ({how})",
        guard,
        derivative_bound=dev,
    )


def _proven_derivative_bound(traj: DesiredTrajectory, agent: int, edges: list[Edge]):
    """sup ||d/dt sum_j pi_{g_ij*}|| proven over the motion's exact span (expression motions
    with a proven period or a horizon: exprproof's cover), else None."""
    proof = getattr(traj.motion, "bounds_proof", None)
    res = proof() if proof is not None else None
    if res is None:
        return None
    lip = res.derivative_bound([(e.i, e.j) for e in edges])
    return lip if math.isfinite(lip) else None


def pe_validated(
    traj: DesiredTrajectory, agent: int, window: float, edges: list[Edge] | None = None
):
    """The rigorous PE level of an expression motion with a proven period (exprproof.PEProof:
    interval Riemann sums over a cover of one period, Definition 1), or None for other motions.
    Recorded by the motion (``motion.proofs``); :func:`proven_level` returns it as the level."""
    proof = getattr(traj.motion, "pe_proof", None)
    if proof is None:
        return None
    edges = edges if edges is not None else traj.edges_of(agent)
    return proof(agent, tuple(e.j for e in edges), window)


def _validated_level(traj: DesiredTrajectory, agent: int, window: float, edges, quad) -> PELevel:
    """``quad`` with its lower bound replaced by the proven one when pe_validated holds."""
    from ..status import Status

    res = pe_validated(traj, agent, window, edges)
    if res is None or res.status is not Status.HOLDS:
        return quad
    return PELevel(
        agent, window, res.value, max(quad.upper, res.value), res.argmin_t or 0.0,
        "validated cover", "all t (proven period): " + res.detail, 0.0, validated=True,
    )  # fmt: skip


def proven_level(
    traj: DesiredTrajectory, agent: int, window: float, edges: list[Edge] | None = None
) -> PELevel:
    """:func:`pe_level` after trying to prove the level of an expression motion at ``window``
    (within the motion's budget): validated when the proof holds, else the quadrature (one
    evaluation either way); the closed form for rotations."""
    edges = edges if edges is not None else traj.edges_of(agent)
    if traj.rotation is not None:
        return pe_closed_form(traj, agent, window, edges)
    quad = pe_quadrature(traj, agent, window, edges=edges)
    return _validated_level(traj, agent, window, edges, quad)


def pe_level(
    traj: DesiredTrajectory, agent: int, window: float, edges: list[Edge] | None = None
) -> PELevel:
    """Closed form for similarity motions, else the quadrature (numeric evidence; see
    :func:`proven_level` for the proven level of an expression motion).
    ``edges`` restricts the sum to some of the agent's edges (default: all of N_i)."""
    if traj.rotation is not None:
        return pe_closed_form(traj, agent, window, edges)
    # the quadrature only (issue #23): a proven level is what :func:`proven_level` returns,
    # explicitly; this function never reads proofs run before it (no order dependence)
    return pe_quadrature(traj, agent, window, edges=edges)


def closed_form_levels(
    traj: DesiredTrajectory, agent: int, windows, edges: list[Edge] | None = None
) -> np.ndarray:
    """The reported PE levels ``pe_closed_form(traj, agent, T).lower`` for many windows T at
    once (one A(0) stack, one batched eigvalsh): the same formula, window by window."""
    edges = edges if edges is not None else traj.edges_of(agent)
    windows = np.asarray(windows, dtype=float)
    g0 = traj.bearings(np.zeros(1), edges)[0]
    m0 = proj(g0).sum(axis=0)
    guard = GUARD * max(1.0, len(edges))
    rot = _rotation(traj)
    if rot.rate == 0.0:
        if len(edges) == 1:
            return np.full(windows.shape, -guard)
        lam = float(_lmin(m0[None])[0])
        return np.full(windows.shape, lam - guard)
    C0, C1, S1, C2, S2 = rotation_coefficients(m0, rot.axis)
    wT = (rot.rate * windows)[:, None, None]
    a0 = (
        C0
        + (C1 * np.sin(wT) + S1 * (1.0 - np.cos(wT))) / wT
        + (C2 * np.sin(2 * wT) + S2 * (1.0 - np.cos(2 * wT))) / (2 * wT)
    )
    return _lmin(a0) - guard


def similarity_window_map(
    traj: DesiredTrajectory, window: float, starts: np.ndarray, n: int = 2001
) -> np.ndarray:
    """For a similarity motion, the composite-Simpson window averages of sum_j pi_{g_ij*(t)} are a
    fixed linear map of M0 = sum_j pi_{g_ij*(0)}: pi_{R^T g} = R^T pi_g R, so
    avg_s = sum_k w_k R(tau_k)^T M0 R(tau_k) = L_s vec(M0).  Returns L, shape (len(starts), 9, 9)
    (row-major vec), computed once for every follower; quadrature, not the closed form."""
    taus = starts[:, None] + np.linspace(0.0, window, n)[None, :]
    rot = _rotation(traj)
    r = rotation(rot.axis, rot.rate * taus)  # (S, n, 3, 3)
    w = np.ones(n)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    w = w * (window / (n - 1) / 3.0) / window
    # (R^T M R)_ab = sum_cd R_ca M_cd R_db  ->  L[(a,b),(c,d)] = sum_k w_k R_ca R_db
    L = np.einsum("k,skca,skdb->sabcd", w, r, r)
    return L.reshape(len(starts), 9, 9)


def default_window(traj: DesiredTrajectory) -> float:
    """pi/|w| (half the rotation period) for rotations; half the declared period; a tenth of a
    horizon; 1 s for constant bearings."""
    return traj.motion.default_window()


# ----------------------------------------------------------------------------- Lemma 1
@dataclass(frozen=True)
class Lemma1:
    """Lemma 1 [lem:Q_norm]: which sufficient condition holds for follower ``agent``."""

    agent: int
    pe_directions: tuple[int, ...]  # neighbors j whose single direction g_ij* is PE
    best_pair: tuple[int, int] | None
    epsilon: float  # 1 - sup_t |g_ij* . g_il*| for the best pair (0 if none)
    exact: bool

    def describe(self) -> str:
        parts = []
        if self.pe_directions:
            parts.append(
                "PE direction g_i" + ",".join(map(str, self.pe_directions)) + "* (condition 1)"
            )
        if self.best_pair and self.epsilon > 0:
            j, l = self.best_pair
            parts.append(
                f"g_i{j}*, g_i{l}* uniformly non-collinear, eps = {self.epsilon:.4g} (condition 2)"
            )
        return "; ".join(parts) if parts else "neither condition of Lemma 1 holds"


def lemma1(traj: DesiredTrajectory, agent: int, window: float) -> Lemma1:
    edges = traj.edges_of(agent)
    pe_dirs = []
    for e in edges:
        lvl = pe_level(traj, agent, window, [e])
        if lvl.lower > 0:
            pe_dirs.append(e.j)
    ts, exact = traj.motion.check_times()  # pairwise angles are rotation invariant
    g = traj.bearings(ts, edges)
    best, eps = None, 0.0
    for a in range(len(edges)):
        for b in range(a + 1, len(edges)):
            e_ab = 1.0 - float(np.max(np.abs(np.sum(g[:, a] * g[:, b], axis=-1))))
            if e_ab > eps:
                best, eps = (edges[a].j, edges[b].j), e_ab
    return Lemma1(agent, tuple(pe_dirs), best, eps, exact)
