"""Local Lyapunov certificate and bearing cap per follower (docs/validated note, section 2).

Paper: Tang, Cunha, Hamel, Silvestre, "Formation control of a leader-follower structure in 3-D
using bearing measurements".  The paper proves local exponential stability of each follower's
error system (Lemma 1 / Lemma 2 / Theorem 2 "thm:fullstate", via Theorem 3 "thm:ES" of the
appendix) under Assumption 3 (no collision: bearings well defined), with rates combined along the
cascade in the appendix Proposition ("prop:rate").  This module produces, for ONE follower i,
machine-checked constants replacing the paper's existential ones:

Step 1 (local certificate).  B_i = [[wK, I], [-kp S_i, wK - kd m I]], S_i = sum_j pi(d_ij/|d_ij|).
    We find rational lambda > 0, rational P = P^T and rational q0 > 0 such that
        P > 0   and   Q_cert := -(B^T P + P B + 2 lambda P) - q0 I > 0,
    and VERIFY these by a symmetric Gaussian (LDL^T) elimination that checks every pivot:
      * in exact rational arithmetic (fractions.Fraction) when K is rational (|axis| rational);
        evidence "exact rational";
      * in python-flint arb ball arithmetic when K is irrational; every pivot ball must be
        certainly > 0; evidence "validated numerics (arb)".
    (A symmetric matrix is positive definite iff all leading pivots of the elimination without
    pivoting are > 0 -- Sylvester's criterion.)  The float Lyapunov/SDP solves only PROPOSE P;
    nothing computed in floats is trusted.

Step 2 (cap).  Replace pi(d_hat_j) by pi(g_j), |g_j| = 1, angle(g_j, d_hat_j) <= theta_j.  Then
    B(G) = B + Delta, Delta = [[0, 0], [X, 0]],  X = -kp sum_j (pi(g_j) - pi(d_hat_j)),
    ||pi(g) - pi(d_hat)||_2 = sin(angle)  =>  ||X||_2 <= rho := kp sum_j sin(theta_j).
    With P_u = P[:, 3:6], E = [I 0]:  Delta^T P + P Delta = P_u X E + E^T X^T P_u^T, and for every
    eps > 0 (Young / Petersen's lemma)
        2 z^T P_u X E z <= 2 |P_u^T z| rho |E z| <= eps |P_u^T z|^2 + (rho^2/eps) |E z|^2.
    Hence if   N - eps P_u P_u^T - (rho^2/eps) E^T E > 0,   N := -(B^T P + P B + 2 lambda P),
    then B(G)^T P + P B(G) + 2 lambda P < 0 for EVERY such G (strictly).  This PD test is verified
    exactly (or in arb) like step 1.  The baseline norm bound (||Delta^T P + P Delta|| <=
    2 kp ||P_u|| sum sin theta <= q0) is also implemented (method "norm").  To enlarge the cap we
    choose P by an SDP (cvxpy + Clarabel) maximising rho^2 subject to the Schur-complement form
        [[N(P) - rho^2 E^T E, P_u], [P_u^T, I]] >= 0   (eps normalised to 1),
    then rationalise P, re-optimise eps in floats and re-verify the final inequality EXACTLY.
    The admissible rho is split over the m edges (equal split by default):
        sum_j sin(theta_j) <= rho / kp.
    Caps are stored as rational upper-safe sines sin_caps[j] (the region test uses
    s |d_ij| sin_caps[j]); cap_angles are arb-rounded-down arcsin values, for reporting.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ...errors import CannotProveError

try:  # python-flint for ball arithmetic (irrational K) and rigorous elementary functions
    import flint
    from flint import arb, fmpq
except Exception:  # pragma: no cover
    flint = None  # type: ignore[assignment]
    arb = None  # type: ignore[assignment,misc]
    fmpq = None  # type: ignore[assignment,misc]

EVIDENCE_EXACT = "exact rational"
EVIDENCE_ARB = "validated numerics (arb)"

# ----------------------------------------------------------------------------------------------
# small exact helpers
# ----------------------------------------------------------------------------------------------


def F(x) -> Fraction:
    """Exact conversion to Fraction (floats are converted exactly, strings parsed)."""
    if isinstance(x, Fraction):
        return x
    if isinstance(x, (int, np.integer)):
        return Fraction(int(x))
    if isinstance(x, (float, np.floating)):
        return Fraction(float(x))
    return Fraction(x)


class _prec:
    """Context manager temporarily setting the flint working precision (bits)."""

    def __init__(self, bits: int = 128):
        self.bits = bits

    def __enter__(self):
        self.old = flint.ctx.prec
        flint.ctx.prec = max(self.bits, self.old)
        return self

    def __exit__(self, *a):
        flint.ctx.prec = self.old


def to_arb(x):
    """Ball containing x (Fraction/int exact input)."""
    if arb is not None and isinstance(x, arb):
        return x
    x = F(x)
    return arb(fmpq(x.numerator, x.denominator))


def arb_upper(x) -> Fraction:
    """A Fraction >= every point of the arb ball x."""
    u = x.upper()
    m, e = u.man_exp()
    return Fraction(int(m)) * (Fraction(2) ** int(e))


def arb_lower(x) -> Fraction:
    """A Fraction <= every point of the arb ball x."""
    lo = x.lower()
    m, e = lo.man_exp()
    return Fraction(int(m)) * (Fraction(2) ** int(e))


def sqrt_up(x, bits: int = 64) -> Fraction:
    """Rational upper bound of sqrt(x), x >= 0 rational (exact integer arithmetic)."""
    x = F(x)
    if x < 0:
        raise ValueError("sqrt of negative")
    if x == 0:
        return Fraction(0)
    scale = 1 << bits
    n = x * scale * scale
    r = math.isqrt(n.numerator // n.denominator)
    while Fraction(r * r) < n:
        r += 1
    return Fraction(r, scale)


def sqrt_down(x, bits: int = 64) -> Fraction:
    """Rational lower bound of sqrt(x), x >= 0 rational."""
    x = F(x)
    if x <= 0:
        return Fraction(0)
    scale = 1 << bits
    n = x * scale * scale
    r = math.isqrt(n.numerator // n.denominator)  # r^2 <= floor(n) <= n
    return Fraction(r, scale)


def exact_sqrt(x: Fraction) -> Fraction | None:
    """sqrt(x) if it is rational, else None."""
    x = F(x)
    if x < 0:
        return None
    a, b = math.isqrt(x.numerator), math.isqrt(x.denominator)
    if a * a == x.numerator and b * b == x.denominator:
        return Fraction(a, b)
    return None


def rationalize(x: float, den: int = 10**9) -> Fraction:
    """Short Fraction close to float x (used only for PROPOSALS; verification is separate)."""
    return Fraction(int(round(float(x) * den)), den)


def round_down_short(x: Fraction, den: int = 10**6) -> Fraction:
    """A short Fraction <= x."""
    x = F(x)
    return Fraction(math.floor(x * den), den)


def round_down_significant(x: Fraction, digits: int = 6) -> Fraction:
    """A short Fraction <= x with ``digits`` significant decimal digits (x > 0): relative to x,
    so a small rate keeps its digits (rounding to a multiple of 1e-6 made every exact local rate
    below ~1.25e-6 uncertifiable, issue #22.4)."""
    x = F(x)
    if x <= 0:
        return Fraction(0)
    e = 0  # the decimal exponent of x: 10^e <= x < 10^(e+1)
    while Fraction(10) ** (e + 1) <= x:
        e += 1
    while Fraction(10) ** e > x:
        e -= 1
    den = Fraction(10) ** (digits - 1 - e)  # x * den in [10^(digits-1), 10^digits)
    return Fraction(math.floor(x * den)) / den


def round_up_short(x: Fraction, den: int = 10**6) -> Fraction:
    x = F(x)
    return Fraction(math.ceil(x * den), den)


# matrices as lists of lists (entries Fraction or arb)


def mzeros(n, m=None, zero=Fraction(0)):
    m = n if m is None else m
    return [[zero for _ in range(m)] for _ in range(n)]


def meye(n, one=Fraction(1), zero=Fraction(0)):
    return [[one if i == j else zero for j in range(n)] for i in range(n)]


def mmul(A, B):
    n, k, m = len(A), len(B), len(B[0])
    out = []
    for i in range(n):
        row = []
        Ai = A[i]
        for j in range(m):
            s = Ai[0] * B[0][j]
            for t in range(1, k):
                s = s + Ai[t] * B[t][j]
            row.append(s)
        out.append(row)
    return out


def mT(A):
    return [list(r) for r in zip(*A)]


def madd(A, B, a=1, b=1):
    return [[a * x + b * y for x, y in zip(ra, rb)] for ra, rb in zip(A, B)]


def mscale(A, c):
    return [[c * x for x in r] for r in A]


def mfloat(A) -> np.ndarray:
    return np.array(
        [
            [float(x.mid()) if (arb is not None and isinstance(x, arb)) else float(x) for x in r]
            for r in A
        ]
    )


def cross_matrix(a):
    """[a]x with a x = cross(a, x)."""
    a0, a1, a2 = a
    z = a0 * 0
    return [[z, -a2, a1], [a2, z, -a0], [-a1, a0, z]]


def projector(d):
    """pi(d) = I - d d^T/(d.d) (exact for rational d)."""
    d = [F(x) for x in d]
    n2 = sum(x * x for x in d)
    if n2 == 0:
        raise ValueError("zero desired relative position")
    return [
        [(Fraction(1) if i == j else Fraction(0)) - d[i] * d[j] / n2 for j in range(3)]
        for i in range(3)
    ]


# ----------------------------------------------------------------------------------------------
# B_i
# ----------------------------------------------------------------------------------------------


def unit_axis(axis, *, use_arb=False):
    """a = axis/|axis|: exact Fractions if |axis| is rational, else arb balls (use_arb) / None."""
    ax = [F(x) for x in axis]
    n2 = sum(x * x for x in ax)
    if n2 == 0:
        raise ValueError("zero rotation axis")
    r = exact_sqrt(n2)
    if r is not None and not use_arb:
        return [x / r for x in ax], True
    if r is not None:
        return [to_arb(x / r) for x in ax], True
    nr = to_arb(n2).sqrt()
    return [to_arb(x) / nr for x in ax], False


def omega_K(omega, axis, *, use_arb=False):
    """w K as an exact Fraction matrix (rational |axis|) or an arb matrix. Returns (wK, exact)."""
    a, exact = unit_axis(axis, use_arb=use_arb)
    K = cross_matrix(a)
    w = F(omega) if (exact and not use_arb) else to_arb(omega)
    return mscale(K, w), exact


def build_B(kp, kd, ds: Sequence, omega, axis, *, use_arb: bool | None = None):
    """B_i (6x6) of the docs/validated note, section 2. Returns (B, exact) where B is a Fraction matrix when exact, else an
    arb-ball matrix (also when use_arb=True is forced)."""
    kp, kd = F(kp), F(kd)
    m = len(ds)
    S = mzeros(3)
    for d in ds:
        S = madd(S, projector(d))
    a_exact = exact_sqrt(sum((F(x) ** 2 for x in axis), Fraction(0))) is not None
    arbmode = (not a_exact) if use_arb is None else use_arb
    wK, exact = omega_K(omega, axis, use_arb=arbmode)
    conv = to_arb if arbmode else F
    B = mzeros(6, 6, conv(0))
    for r in range(3):
        for c in range(3):
            B[r][c] = wK[r][c]
            B[r][c + 3] = conv(1 if r == c else 0)
            B[r + 3][c] = conv(-kp * S[r][c])
            B[r + 3][c + 3] = wK[r][c] - (conv(kd * m) if r == c else conv(0))
    return B, (exact and not arbmode)


def build_B_float(kp, kd, ds, omega, axis) -> np.ndarray:
    a = np.array([float(x) for x in axis])
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    S = np.zeros((3, 3))
    for d in ds:
        d = np.array([float(x) for x in d])
        S += np.eye(3) - np.outer(d, d) / d.dot(d)
    B = np.zeros((6, 6))
    w = float(omega)
    B[:3, :3] = w * K
    B[:3, 3:] = np.eye(3)
    B[3:, :3] = -float(kp) * S
    B[3:, 3:] = w * K - float(kd) * len(ds) * np.eye(3)
    return B


def exact_rate_float(Bf: np.ndarray) -> float:
    """-max Re eig(B) in floats (used for choosing lambda; not part of any proof)."""
    return float(-np.max(np.linalg.eigvals(Bf).real))


# ----------------------------------------------------------------------------------------------
# positive-definiteness by LDL^T with checked pivots
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PDResult:
    ok: bool
    evidence: str
    pivots: tuple  # floats (for diagnostics)
    reason: str = ""

    def __bool__(self):
        return self.ok


def is_positive_definite(M) -> PDResult:
    """Symmetric elimination without pivoting, using only the lower triangle of M (the true
    matrix is taken to be symmetric).  Fraction entries: exact; arb entries: each pivot ball must
    be certainly > 0.  PD iff all leading pivots > 0 (Sylvester)."""
    n = len(M)
    use_arb = any(arb is not None and isinstance(x, arb) for r in M for x in r)
    ev = EVIDENCE_ARB if use_arb else EVIDENCE_EXACT
    conv = to_arb if use_arb else F
    A = [[conv(M[max(i, j)][min(i, j)]) for j in range(n)] for i in range(n)]
    piv = []
    for k in range(n):
        p = A[k][k]
        pf = float(p.mid()) if use_arb else float(p)  # type: ignore[union-attr]
        piv.append(pf)
        if not (p > 0):
            return PDResult(False, ev, tuple(piv), f"pivot {k} not certainly positive ({pf:.3e})")
        for i in range(k + 1, n):
            if use_arb or A[i][k] != 0:
                f = A[i][k] / p
                for j in range(k + 1, i + 1):
                    A[i][j] = A[i][j] - f * A[j][k]
    return PDResult(True, ev, tuple(piv), "all pivots positive")


def _is_symmetric_exact(P) -> bool:
    return all(F(P[i][j]) == F(P[j][i]) for i in range(len(P)) for j in range(len(P)))


def lmi_matrix(B, P, lam):
    """N = -(B^T P + P B + 2 lambda P) (exact if B exact, arb if B is arb)."""
    use_arb = any(arb is not None and isinstance(x, arb) for r in B for x in r)
    conv = to_arb if use_arb else F
    Pc = [[conv(x) for x in r] for r in P]
    Bc = [[conv(x) for x in r] for r in B]
    BtP = mmul(mT(Bc), Pc)
    PB = mmul(Pc, Bc)
    lamc = conv(lam)
    return [[-(BtP[i][j] + PB[i][j] + 2 * lamc * Pc[i][j]) for j in range(6)] for i in range(6)]


@dataclass(frozen=True)
class LocalVerification:
    ok: bool
    evidence: str
    reason: str
    pivots_P: tuple = ()
    pivots_Q: tuple = ()

    def __bool__(self):
        return self.ok


def verify_local(B, P, lam, q0) -> LocalVerification:
    """Re-derive from scratch: P symmetric rational, P > 0, lambda > 0, q0 > 0 and
    -(B^T P + P B + 2 lambda P) - q0 I > 0 (hence >= 0).  B: Fraction matrix (exact) or arb."""
    try:
        P = [[F(x) for x in r] for r in P]
        lam, q0 = F(lam), F(q0)
    except Exception as e:  # floats are converted exactly; other junk rejected
        return LocalVerification(False, EVIDENCE_EXACT, f"non-rational input: {e}")
    use_arb = any(arb is not None and isinstance(x, arb) for r in B for x in r)
    ev = EVIDENCE_ARB if use_arb else EVIDENCE_EXACT
    if len(P) != 6 or any(len(r) != 6 for r in P):
        return LocalVerification(False, ev, "P must be 6x6")
    if not _is_symmetric_exact(P):
        return LocalVerification(False, ev, "P not symmetric")
    if lam <= 0 or q0 <= 0:
        return LocalVerification(False, ev, "lambda and q0 must be > 0")
    with _prec(192):
        rp = is_positive_definite(P)
        if not rp:
            return LocalVerification(False, ev, "P not positive definite: " + rp.reason, rp.pivots)
        N = lmi_matrix(B, P, lam)
        cv = to_arb if use_arb else F
        Qc = [[N[i][j] - cv(q0 if i == j else 0) for j in range(6)] for i in range(6)]
        rq = is_positive_definite(Qc)
    if not rq:
        return LocalVerification(
            False, ev, "Q_cert not positive definite: " + rq.reason, rp.pivots, rq.pivots
        )
    return LocalVerification(
        True, ev, "P > 0 and -(B^T P + P B + 2 lambda P) - q0 I > 0", rp.pivots, rq.pivots
    )


def verify_cap(B, P, lam, eps, rho2) -> LocalVerification:
    """Re-derive: N - eps P_u P_u^T - (rho2/eps) E^T E > 0 (P_u = P[:,3:6], E = [I 0]).  Implies
    B(G)^T P + P B(G) + 2 lambda P < 0 for every perturbation with ||X|| <= sqrt(rho2) (module
    docstring).  Also re-checks P > 0."""
    P = [[F(x) for x in r] for r in P]
    lam, eps, rho2 = F(lam), F(eps), F(rho2)
    use_arb = any(arb is not None and isinstance(x, arb) for r in B for x in r)
    ev = EVIDENCE_ARB if use_arb else EVIDENCE_EXACT
    if eps <= 0 or rho2 < 0 or lam <= 0:
        return LocalVerification(False, ev, "need eps > 0, rho2 >= 0, lambda > 0")
    if not _is_symmetric_exact(P):
        return LocalVerification(False, ev, "P not symmetric")
    with _prec(192):
        rp = is_positive_definite(P)
        if not rp:
            return LocalVerification(False, ev, "P not positive definite")
        N = lmi_matrix(B, P, lam)
        Pu = [r[3:6] for r in P]
        G = mmul(Pu, mT(Pu))
        c = rho2 / eps
        cv = to_arb if use_arb else F
        M = [
            [N[i][j] - cv(eps * G[i][j] + (c if (i == j and i < 3) else 0)) for j in range(6)]
            for i in range(6)
        ]
        r = is_positive_definite(M)
    if not r:
        return LocalVerification(
            False, ev, "cap LMI not positive definite: " + r.reason, rp.pivots, r.pivots
        )
    return LocalVerification(
        True, ev, "N - eps P_u P_u^T - (rho^2/eps) E^T E > 0", rp.pivots, r.pivots
    )


# ----------------------------------------------------------------------------------------------
# rigorous eigenvalue-type bounds for rational symmetric matrices
# ----------------------------------------------------------------------------------------------


def gen_eig_upper(D, P) -> Fraction:
    """Rational nu with nu P - D > 0 (so z^T D z <= nu z^T P z), verified exactly.
    D, P symmetric rational, P > 0.  Float generalized eigenvalue proposes nu."""
    import scipy.linalg as sla

    Df, Pf = mfloat(D), mfloat(P)
    nu_f = float(np.max(sla.eigh(Df, Pf, eigvals_only=True)))
    nu = round_up_short(Fraction(max(nu_f, 0.0)) * Fraction(1 + 1e-9) + Fraction(1, 10**12), 10**12)
    for _ in range(60):
        M = [[nu * F(P[i][j]) - F(D[i][j]) for j in range(len(P))] for i in range(len(P))]
        if is_positive_definite(M):
            return nu
        nu = nu * Fraction(1001, 1000) + Fraction(1, 10**9)
    raise CannotProveError("generalized eigenvalue bound", "no verified upper bound nu with nu P - D > 0")


def lmax_upper(A) -> Fraction:
    """Rational mu > lambda_max(A), verified (mu I - A > 0) exactly."""
    n = len(A)
    return gen_eig_upper(A, meye(n))


def lmin_lower(A) -> Fraction:
    """Rational ell > 0 with A - ell I > 0 (exact); raises if A is not PD."""
    n = len(A)
    Af = mfloat(A)
    lf = float(np.min(np.linalg.eigvalsh(Af)))
    if lf <= 0:
        raise CannotProveError("lambda_min lower bound", "matrix not positive definite in floats")
    ell = round_down_short(Fraction(lf) * Fraction(1 - 1e-6), 10**12)
    for _ in range(60):
        if ell > 0 and is_positive_definite(
            [[F(A[i][j]) - (ell if i == j else 0) for j in range(n)] for i in range(n)]
        ):
            return ell
        ell = ell / 2
    raise CannotProveError("lambda_min lower bound", "no verified ell > 0 with A - ell I > 0")


# ----------------------------------------------------------------------------------------------
# proposals (floats) for P
# ----------------------------------------------------------------------------------------------


def propose_P_lyapunov(Bf: np.ndarray, lam: float, Q: np.ndarray | None = None) -> np.ndarray:
    """(B + lam I)^T P + P (B + lam I) = -Q (scipy)."""
    import scipy.linalg as sla

    Q = np.eye(6) if Q is None else Q
    A = Bf + lam * np.eye(6)
    P = sla.solve_continuous_lyapunov(A.T, -Q)
    return 0.5 * (P + P.T)


def propose_P_sdp(
    Bf: np.ndarray, lam: float, *, max_cond: float | None = None, margin: float = 1e-7
) -> np.ndarray:
    """SDP (cvxpy + Clarabel): maximise t s.t. [[N(P) - t E^T E, P_u], [P_u^T, I]] >= margin I,
    P >= margin I (and alpha I <= P <= max_cond alpha I if max_cond).  Result only a proposal."""
    import cvxpy as cp

    P = cp.Variable((6, 6), symmetric=True)
    t = cp.Variable()
    N = -(Bf.T @ P + P @ Bf + 2 * lam * P)
    EtE = np.diag([1.0, 1, 1, 0, 0, 0])
    Pu = P[:, 3:6]
    M = cp.bmat([[N - t * EtE, Pu], [Pu.T, np.eye(3)]])
    cons = [0.5 * (M + M.T) >> margin * np.eye(9), P >> margin * np.eye(6), t >= 0]
    if max_cond is not None:
        alpha = cp.Variable()
        cons += [P >> alpha * np.eye(6), P << max_cond * alpha * np.eye(6), alpha >= margin]
    prob = cp.Problem(cp.Maximize(t), cons)
    try:
        prob.solve(solver="CLARABEL")
    except cp.error.SolverError:
        try:
            prob.solve(solver="SCS", eps=1e-9, max_iters=200000)
        except cp.error.SolverError as exc:
            raise CannotProveError("local certificate", f"SDP solvers failed ({exc})") from exc
    if P.value is None:
        raise CannotProveError("local certificate", f"SDP failed: {prob.status}")
    Pv = 0.5 * (P.value + P.value.T)
    return Pv


def rationalize_P(Pf: np.ndarray, den: int = 10**9):
    """Normalise (max |entry| = 1) and round to Fractions with denominator den, exactly symmetric."""
    s = float(np.max(np.abs(Pf)))
    Pn = Pf / s
    P: list[list[Fraction]] = [[Fraction(0)] * 6 for _ in range(6)]
    for i in range(6):
        for j in range(i, 6):
            v = rationalize(0.5 * (Pn[i, j] + Pn[j, i]), den)
            P[i][j] = P[j][i] = v
    return P


def _sigma_max(Nf: np.ndarray, Pf: np.ndarray, eps: float) -> float:
    """Largest sigma with N - eps Pu Pu^T - sigma E^T E >= 0 (floats; a proposal)."""
    Pu = Pf[:, 3:6]
    M = Nf - eps * Pu @ Pu.T
    Muu = M[3:, 3:]
    if np.min(np.linalg.eigvalsh(Muu)) <= 0:
        return -np.inf
    Sc = M[:3, :3] - M[:3, 3:] @ np.linalg.solve(Muu, M[3:, :3])
    return float(np.min(np.linalg.eigvalsh(0.5 * (Sc + Sc.T))))


def propose_eps(Nf: np.ndarray, Pf: np.ndarray):
    """Maximise eps * sigma_max(eps) over eps > 0 (golden section on log eps). Returns
    (eps, sigma, rho2) floats."""
    Pu = Pf[:, 3:6]
    G = Pu @ Pu.T
    # eps upper limit: N - eps G must stay PD on the u-block at least
    ev = np.linalg.eigvalsh(Nf)
    gmax = np.max(np.linalg.eigvalsh(G))
    hi = np.log(max(ev) / gmax * 10 + 1e-300)
    lo = hi - 60.0

    def f(le):
        s = _sigma_max(Nf, Pf, math.exp(le))
        return -np.inf if s <= 0 else math.exp(le) * s

    xs = np.linspace(lo, hi, 241)
    vals = [f(x) for x in xs]
    k = int(np.argmax(vals))
    a, b = xs[max(k - 1, 0)], xs[min(k + 1, len(xs) - 1)]
    g = (math.sqrt(5) - 1) / 2
    for _ in range(80):
        c, d = b - g * (b - a), a + g * (b - a)
        if f(c) > f(d):
            b = d
        else:
            a = c
    le = 0.5 * (a + b)
    eps = math.exp(le)
    sig = _sigma_max(Nf, Pf, eps)
    return eps, sig, eps * sig


# ----------------------------------------------------------------------------------------------
# the certificate
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LocalCertificate:
    """Verified local certificate of one follower (docs/validated note, section 2).

    lambda_, P, q0: verified  P > 0,  -(B^T P + P B + 2 lambda_ P) - q0 I > 0.
    cap_eps, cap_rho2: verified  N - cap_eps P_u P_u^T - (cap_rho2/cap_eps) E^T E > 0, hence the
        LMI  B(G)^T P + P B(G) + 2 lambda_ P < 0  for all bearings with
        kp * sum_j sin(angle(g_j, d_j)) <= sqrt(cap_rho2).
    sin_caps[j] (rational): per-edge caps, kp * sum_j sin_caps[j] <= sqrt(cap_rho2) (verified).
    cap_angles[j] (float): arcsin(sin_caps[j]) rounded down (arb), for reporting.
    evidence: "exact rational" or "validated numerics (arb)".
    """

    lambda_: Fraction
    P: tuple
    q0: Fraction
    evidence: str
    exact_rate_float: float
    kp: Fraction
    kd: Fraction
    ds: tuple
    s: Fraction
    omega: Fraction
    axis: tuple
    sin_caps: tuple
    cap_angles: tuple
    cap_eps: Fraction
    cap_rho2: Fraction
    cap_method: str
    sqrt_cond_P: float
    cap_evidence: str = ""
    notes: tuple = ()

    @property
    def m(self) -> int:
        return len(self.ds)

    def B(self):
        return build_B(self.kp, self.kd, self.ds, self.omega, self.axis)[0]

    def B_float(self):
        return build_B_float(self.kp, self.kd, self.ds, self.omega, self.axis)

    def P_float(self):
        return mfloat(self.P)

    def reverify(self) -> bool:
        """Re-run both exact/arb verifications from the stored data."""
        B = self.B()
        ok1 = verify_local(B, self.P, self.lambda_, self.q0)
        ok2 = verify_cap(B, self.P, self.lambda_, self.cap_eps, self.cap_rho2)
        s = sum(self.sin_caps, Fraction(0)) * self.kp
        ok3 = s >= 0 and s * s <= self.cap_rho2
        return bool(ok1) and bool(ok2) and ok3

    def with_lambda(self, lam: Fraction) -> LocalCertificate:
        """The same P with a SMALLER rate: both LMIs stay valid since N grows by 2(lam0-lam)P>=0.
        (Re-verified anyway.)"""
        lam = F(lam)
        if lam > self.lambda_ or lam <= 0:
            raise ValueError("can only decrease lambda")
        c = LocalCertificate(**{**self.__dict__, "lambda_": lam})
        if not c.reverify():  # pragma: no cover - cannot happen mathematically
            raise CannotProveError("local certificate", "re-verification failed after lowering lambda")
        return c


def _asin_down(x: Fraction) -> float:
    with _prec(128):
        v = to_arb(x).asin()
        lo = float(arb_lower(v))
    return float(np.nextafter(lo, -np.inf))


def _split_caps(rho: Fraction, kp: Fraction, m: int, weights=None):
    """sin_caps_j = w_j * rho/kp / sum(w) rounded down to short fractions (sum stays <= rho/kp)."""
    w = [Fraction(1)] * m if weights is None else [F(x) for x in weights]
    tot = sum(w)
    caps = [round_down_short(rho / kp * wj / tot, 10**9) for wj in w]
    caps = [min(c, Fraction(1)) for c in caps]
    return tuple(caps)


def certify_local(
    kp,
    kd,
    ds,
    s,
    omega,
    axis,
    *,
    lam=None,
    lam_frac=0.5,
    method="sdp",
    Q=None,
    max_cond=None,
    cap_weights=None,
    den=10**9,
) -> LocalCertificate:
    """Build and VERIFY a LocalCertificate for one follower.

    lam: rational rate (default: lam_frac * exact rate, rounded down to a short Fraction).
    method: "sdp" (P maximising the cap; default), "lyapunov" (Lyapunov-equation P with Q, cap by
    the eps-optimised Young bound) or "norm" (Lyapunov P, cap by the baseline norm bound
    2 kp ||P_u|| sum sin theta <= q0).  Falls back to "lyapunov" if the SDP fails verification.
    """
    kp, kd, s, omega = F(kp), F(kd), F(s), F(omega)
    ds = tuple(tuple(F(x) for x in d) for d in ds)
    axis = tuple(F(x) for x in axis)
    if kp <= 0 or kd <= 0 or s <= 0 or len(ds) == 0:
        raise ValueError("need kp, kd, s > 0 and at least one neighbour")
    Bf = build_B_float(kp, kd, ds, omega, axis)
    rate = exact_rate_float(Bf)
    if rate <= 0:
        raise CannotProveError("local certificate", f"B_i not Hurwitz (exact local rate {rate:.3g})")
    if lam is None:
        lam = round_down_significant(Fraction(rate) * F(lam_frac))
        if not (0 < lam < rate):
            raise CannotProveError(
                "local certificate",
                f"lambda = {lam_frac} x exact local rate {rate:.6g} rounds to {float(lam):.6g}, "
                "not inside (0, rate)",
            )
    lam = F(lam)
    if not (0 < lam < rate):
        raise ValueError("need 0 < lambda < exact rate")
    B, exact = build_B(kp, kd, ds, omega, axis)
    notes: list[str] = []
    tried = [method] if method != "sdp" else ["sdp", "lyapunov"]
    last_err = None
    for meth in tried:
        try:
            if meth == "sdp":
                Pf = propose_P_sdp(Bf, float(lam), max_cond=max_cond)
            else:
                Pf = propose_P_lyapunov(Bf, float(lam), Q)
            P = rationalize_P(Pf, den)
            cert = _finish(
                B, Bf, P, lam, kp, kd, ds, s, omega, axis, rate, meth, cap_weights, notes
            )
            return cert
        except CannotProveError as e:  # try the next method
            last_err = e
            notes.append(f"{meth} failed: {e}")
    raise CannotProveError("local certificate", f"no certificate ({last_err})")


def _finish(B, Bf, P, lam, kp, kd, ds, s, omega, axis, rate, meth, cap_weights, notes):
    Pexact = P
    # q0: certified margin of -(B^T P + P B + 2 lambda P)
    N = lmi_matrix(B, Pexact, lam)
    Nf = mfloat(N)
    nmin = float(np.min(np.linalg.eigvalsh(0.5 * (Nf + Nf.T))))
    if nmin <= 0:
        raise CannotProveError("local certificate", "proposed P fails the LMI even in floats")
    q0 = round_down_short(Fraction(nmin) * Fraction(9, 10), 10**12)
    v = None
    for _ in range(20):
        v = verify_local(B, Pexact, lam, q0)
        if v:
            break
        q0 /= 2
    if not v:
        raise CannotProveError("local certificate", "verification failed: " + v.reason)
    Pf = mfloat(Pexact)
    m = len(ds)
    if meth == "norm":
        Pu = [r[3:6] for r in Pexact]
        mu = lmax_upper(mmul(mT(Pu), Pu))  # ||P_u||_2^2 <= mu
        # need 2 * rho * sqrt(mu) <= q0  (rho = kp sum sin); choose rho2 accordingly and express
        # it through the Young form with eps = q0/(2 sqrt mu') -> verify_cap also holds since
        # eps G + (rho^2/eps) E^T E <= (eps mu + rho^2/eps) I = 2 rho sqrt(mu) I <= q0 I.
        smu = sqrt_up(mu)
        rho = round_down_short(q0 / (2 * smu), 10**12)
        eps = round_down_short(rho / smu, 10**15) if rho > 0 else Fraction(1)
        rho2 = rho * rho
        vc = verify_cap(B, Pexact, lam, eps, rho2)
        if not vc:
            raise CannotProveError("cap", "norm cap verification failed")
    else:
        eps_f, sig_f, rho2_f = propose_eps(Nf, Pf)
        if not (sig_f > 0):
            raise CannotProveError("cap", "no positive cap")
        eps = Fraction(eps_f).limit_denominator(10**12)
        if eps <= 0:
            eps = Fraction(eps_f)
        sig = round_down_short(Fraction(sig_f) * Fraction(999, 1000), 10**12)
        vc = None
        for _ in range(30):
            vc = verify_cap(B, Pexact, lam, eps, sig * eps)
            if vc:
                break
            sig = sig * Fraction(9, 10)
        if not vc:
            raise CannotProveError("cap", "cap verification failed")
        rho2 = sig * eps
    rho = sqrt_down(rho2)
    sin_caps = _split_caps(rho, kp, m, cap_weights)
    assert (kp * sum(sin_caps)) ** 2 <= rho2
    angles = tuple(_asin_down(c) for c in sin_caps)
    ev = np.linalg.eigvalsh(Pf)
    return LocalCertificate(
        lambda_=lam,
        P=tuple(tuple(r) for r in Pexact),
        q0=q0,
        evidence=v.evidence,
        exact_rate_float=rate,
        kp=kp,
        kd=kd,
        ds=ds,
        s=s,
        omega=omega,
        axis=axis,
        sin_caps=sin_caps,
        cap_angles=angles,
        cap_eps=eps,
        cap_rho2=rho2,
        cap_method=meth,
        sqrt_cond_P=float(math.sqrt(ev[-1] / ev[0])),
        cap_evidence=vc.evidence,
        notes=tuple(notes),
    )


def lambda_candidates(exact_rate: float, fracs=(0.5, 0.6, 0.7, 0.8, 0.9, 0.95)):
    """Short rational candidate rates lambda = frac * exact rate (rounded down)."""
    return [round_down_significant(Fraction(exact_rate) * Fraction(fr)) for fr in fracs]


def perturbed_B_float(cert_or_data, gs) -> np.ndarray:
    """Float B_i(G) with pi(g_j) in place of pi(d_j) (for tests / evidence only)."""
    c = cert_or_data
    Bf = build_B_float(c.kp, c.kd, c.ds, c.omega, c.axis)
    S = np.zeros((3, 3))
    for g in gs:
        g = np.asarray(g, float)
        S += np.eye(3) - np.outer(g, g) / g.dot(g)
    Bf[3:, :3] = -float(c.kp) * S
    return Bf
