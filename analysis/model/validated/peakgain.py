"""Peak-to-peak kernel gains of one follower and the peak-gain entry test (issue #24; docs/validated
note, section 6; claims ``compositional.q_coordinates`` and ``compositional.peak_gain_entry``).

Why.  The Lyapunov comparison of :mod:`.compose` bounds follower i's response to a parent through
D+ beta_i <= -lambda_i beta_i + L_ij beta_j: a kernel L_ij e^{-lambda_i tau}, whose integral L/lambda
was measured at 50-180 per parent on random DAGs (kd = 3, kp = 0.5/m: the instantaneous coupling
kd |u_j| against the slow rate ~ kp/kd).  The true peak gain from a parent's position error to the
follower's is ~1.  Here the follower is written in coordinates where a parent enters through its
POSITION error only, and the gain is the L1 norm of the nominal LTI kernel, computed rigorously.

Coordinates (claim ``compositional.q_coordinates``, machine-checked by sympy).  With z_i = (y_i, u_i)
the rotating-frame errors of region.py and q_i := u_i + kd_i sum_{j in N_i} (y_i - y_j),
x_i := (y_i, q_i) obeys EXACTLY, while every bearing of i is defined,
    x_i' = A_i x_i + sum_j X_ij y_j + E p_i,        A_i = T B_i T^{-1},  T = [[I, 0], [kd m I, I]],
    X_ij = [kd I; kp pi(dh_ij)],  E = [0; I],  p_i = -kp sum_j (pi(g_ij) - pi(dh_ij)) (y_i - y_j),
(B_i the nominal matrix of :mod:`.lyapunov`, dh_ij = d_ij/|d_ij|, g_ij the actual bearing; the leader's
y_0 = 0) and u_i = C_u x_i + kd sum_j y_j with C_u = [-kd m I, I], y_i = C_y x_i, C_y = [I, 0],
x_i = T z_i - [0; kd sum_j y_j].  The perturbation is small: for |y_i - y_j| < s|d_ij|,
||pi(g) - pi(dh)|| = sin angle(g, dh) <= |y_i - y_j| / (s|d_ij|), hence
    |p_i| <= kp sum_j |y_i - y_j|^2 / (s |d_ij|).

Gains (this module).  For an output C in {C_y, C_u} and an input X, with a weight r < lambda_i,
    G[C, X](r) >= int_0^inf ||C e^{A tau} X||_2 e^{r tau} dtau,   H[C, X](r) >= sup_tau ||C e^{A tau} X||_2 e^{r tau}.
Computed by stepping M_k ~ e^{A tau_k} in floats with a RIGOROUS bound eps_k of ||M_k - e^{A tau_k}||
in the P-norm (P_q = T^{-T} P_i T^{-1}, where ||e^{A s}||_{P_q} <= e^{-lambda s} by the verified
local certificate): e^{A Delta} is enclosed by arb (python-flint), every float product carries a
rounding bound, the variation inside a piece is bounded through
C e^{A(tau_k + s)} X - C e^{A tau_k} X = C e^{A tau_k} A (int_0^s e^{A v} dv) X, with the arb ball
of e^{A [0, Delta]}, and the tail beyond T0 by the certificate:
sup_{tau >= T0} ||C e^{A tau} X|| e^{lambda (tau - T0)} <= g_C sqrt(lambda_max P_q) ||e^{A T0} X||.

Entry test (claim ``compositional.peak_gain_entry``; variation of constants + first exit).  At t_i,
with |z_i(t_i)| <= zn (a box of the enclosure, or the exact initial state), every parent j with
sup_{sigma >= 0} e^{r sigma} |y_j(t_i + sigma)| <= c_j (its certified record, r <= r_j; leader
c = 0) and a_j = kp G[C_y, E](r) / (s|d_ij|)_low, if a rational Y satisfies
    f(Y) := alpha_y + sum_j G[C_y, X_ij](r) c_j + sum_j a_j (Y + c_j)^2 - Y < 0,  Y + c_j < (s|d_ij|)_low,
    alpha_y = H[C_y, T](r) zn + H[C_y, E](r) kd sum_j c_j,
then |y_i(t_i + sigma)| < Y e^{-r sigma} for all sigma >= 0, every bearing of i stays defined and
    |u_i(t_i + sigma)| <= U e^{-r sigma},  U = alpha_u + sum_j G[C_u, X_ij] c_j
                                              + G[C_u, E] kp sum_j (Y + c_j)^2/(s|d_ij|)_low + kd sum_j c_j.
Everything decisive is exact rational arithmetic on rigorous upper bounds (floats rounded up with
explicit margins); the choice of pieces, r and Y is heuristic and never affects rigour.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ...errors import CannotProveError
from .lyapunov import F, _prec, arb_upper, build_B, lmax_upper, lmin_lower, projector, to_arb

_U = 2.0**-53  # unit roundoff of IEEE doubles
_INFL = 1.0 + 1e-9  # relative inflation of every float sum/norm (covers its rounding, n << 1e6)
PIECES_PER_SIZE = 16  # pieces of each length before the length doubles
DT0 = 2.0**-7  # first piece length (s)
SLOW_STEP = 0.05  # largest piece: Delta * (slowest decay rate + |omega|) <= SLOW_STEP
TAIL_SHARE = 1e-3  # grid until the tail (float estimate) is below this share of the integral
MAX_PIECES = 40000  # per follower (counted in the route's work)


def _up(x) -> float:
    """A float >= x (Fraction or float), by one ulp at most above."""
    f = float(x)
    return f if Fraction(f) >= Fraction(x) else float(np.nextafter(f, math.inf))


def _down(x) -> float:
    f = float(x)
    return f if Fraction(f) <= Fraction(x) else float(np.nextafter(f, -math.inf))


def _arb_float(M):
    """(mid, rad) float arrays with |exact - mid| <= rad entrywise for an arb matrix or a
    Fraction/arb nested list."""
    rows, cols = (M.nrows(), M.ncols()) if hasattr(M, "nrows") else (len(M), len(M[0]))
    mid = np.zeros((rows, cols))
    rad = np.zeros((rows, cols))
    with _prec(128):
        for a in range(rows):
            for b in range(cols):
                v = M[a, b] if hasattr(M, "nrows") else M[a][b]
                v = to_arb(v)
                m = float(v.mid())
                mid[a, b] = m
                rad[a, b] = _up(arb_upper(abs(v - to_arb(Fraction(m)))))
    return mid, rad


def _scale(M) -> tuple[np.ndarray, np.ndarray]:
    """(M / m, m) with m = max |M| over the last two axes (1 where M = 0): the norms are computed
    on entries of magnitude <= 1, so that squares neither underflow nor overflow (a square below
    the smallest double is < 1e-300 of the largest one, far inside the relative margin _INFL)."""
    M = np.asarray(M, dtype=float)
    m = np.max(np.abs(M), axis=(-2, -1))
    safe = np.where(m > 0, m, 1.0)
    return M / safe[..., None, None], safe


def _fro(M) -> np.ndarray:
    """Frobenius norms over the last two axes, rounded up (>= the spectral norm)."""
    Ms, m = _scale(M)
    return np.sqrt(np.sum(np.square(Ms), axis=(-2, -1))) * m * _INFL + 1e-300


def _spec(M) -> np.ndarray:
    """Upper bounds of the spectral norms of the float matrices M[..., a, b] (3 rows): sqrt(mu)
    where mu I - M M^T is proven positive definite by Sylvester's criterion on the float matrix
    H = mu I - fl(M M^T) - eps I, eps >= ||the rounding of H||_F (so H + rounding > 0 follows from
    H > eps I ... by Weyl), each leading minor compared with a bound of its own rounding error
    (16 u times the sum of the absolute products; mu: the float lambda_max raised by 1e-7); where
    that check fails, the smaller of the Frobenius norm and sqrt(max row sum |M M^T|) (Gershgorin,
    rounding included).  Computed on M / max|M| (:func:`_scale`) and scaled back."""
    M, scale = _scale(M)
    return _spec_unit(M) * scale * _INFL


def _spec_unit(M) -> np.ndarray:
    A = np.abs(M)
    n = M.shape[-1]
    Gf = np.matmul(M, np.swapaxes(M, -1, -2))
    rnd = 4 * n * _U * np.matmul(A, np.swapaxes(A, -1, -2))
    gersh = np.sqrt(np.max(np.sum(np.abs(Gf) + rnd, axis=-1), axis=-1) * _INFL) * _INFL
    fallback = np.minimum(_fro(M), gersh)
    if M.shape[-2] != 3:
        return fallback + 1e-300
    mu = np.max(np.linalg.eigvalsh(Gf), axis=-1) * (1 + 1e-7) + 1e-280
    H = -Gf + mu[..., None, None] * np.eye(3)
    # entrywise |H - (mu I - M M^T)| <= rnd + u |H| (the subtraction), as a Frobenius bound
    eps = (_fro(rnd + 2 * _U * np.abs(H)) * 2 + 1e-300)[..., None, None]
    H = H - eps * np.eye(3)
    h = [[H[..., a, b] for b in range(3)] for a in range(3)]
    ah = np.abs(H)
    g = [[ah[..., a, b] for b in range(3)] for a in range(3)]
    m1 = h[0][0]
    m2 = h[0][0] * h[1][1] - h[0][1] * h[1][0]
    e2 = 16 * _U * (g[0][0] * g[1][1] + g[0][1] * g[1][0])
    m3 = (
        h[0][0] * (h[1][1] * h[2][2] - h[1][2] * h[2][1])
        - h[0][1] * (h[1][0] * h[2][2] - h[1][2] * h[2][0])
        + h[0][2] * (h[1][0] * h[2][1] - h[1][1] * h[2][0])
    )
    e3 = 16 * _U * (
        g[0][0] * (g[1][1] * g[2][2] + g[1][2] * g[2][1])
        + g[0][1] * (g[1][0] * g[2][2] + g[1][2] * g[2][0])
        + g[0][2] * (g[1][0] * g[2][1] + g[1][1] * g[2][0])
    )
    ok = (m1 > 0) & (m2 > e2) & (m3 > e3)
    tight = np.sqrt(mu) * _INFL
    return np.where(ok, np.minimum(tight, fallback), fallback) + 1e-300


@dataclass
class KernelGains:
    """Per-piece bounds of one follower (independent of r); see the module docstring."""

    follower: int
    lam: Fraction  # the local certificate's rate (tail decay in the P_q norm)
    taus: np.ndarray  # piece starts
    dts: np.ndarray  # piece lengths
    T0: float  # end of the last piece
    V: dict = field(default_factory=dict)  # (C, X) -> per-piece sup of ||C e^{A tau} X||
    W: dict = field(
        default_factory=dict
    )  # (C, X) -> sup_{tau>=T0} ||C e^{A tau} X|| e^{lam(tau-T0)}
    work: int = 0
    mu: Fraction | None = None  # mu^2 >= lambda_max(P_i) (set by the route)
    L0: dict = field(default_factory=dict)  # output -> (K+1, 3, 6) floats C M_k, and its error
    e0: dict = field(default_factory=dict)
    # output -> (K,) bound of ||C e^{A tau_k} A^2|| sup ||e^{A s}||
    var2: dict = field(default_factory=dict)
    # output -> g_C sqrt(lmax P_q) (||M_K|| + err) (the tail per |x|)
    WT: dict = field(default_factory=dict)
    memo: dict = field(default_factory=dict)  # (method, key, r) -> its value (the same r recurs)

    def _memo(self, kind: str, key, r: Fraction, fn) -> Fraction:
        m = (kind, key, r)
        if m not in self.memo:
            self.memo[m] = fn(key, r)
        return self.memo[m]

    def sup_vec(self, cn: str, x: np.ndarray, xr: float, r: Fraction) -> Fraction:
        """Rational upper bound of sup_{tau >= 0} |C e^{A tau} x'| e^{r tau} over every x' with
        |x' - x| <= xr (x a float 6-vector, xr >= 0), 0 <= r < lam."""
        r = F(r)
        if not 0 <= r < self.lam:
            raise ValueError("need 0 <= r < lambda")
        L, err = self.L0[cn], self.e0[cn]
        Lx = np.matmul(L, x)
        nx = float(np.linalg.norm(x)) * _INFL + xr
        rnd = 4 * 6 * _U * np.linalg.norm(np.matmul(np.abs(L), np.abs(x)), axis=-1)
        val = (np.linalg.norm(Lx, axis=-1) * _INFL + rnd + err * nx + _fro(L) * xr) * _INFL
        V = (np.maximum(val[:-1], val[1:]) + self.dts**2 / 8 * self.var2[cn] * nx) * _INFL
        w, wT = self._weights(_up(r))
        return Fraction(_up(max(float(np.max(w * V)), self.WT[cn] * nx * wT)) * _INFL)

    def _weights(self, r: float) -> tuple[np.ndarray, float]:
        w = np.exp(r * (self.taus + self.dts)) * _INFL
        return w, math.exp(r * self.T0) * _INFL

    def integral(self, key, r: Fraction) -> Fraction:
        """Rational upper bound of int_0^inf ||C e^{A tau} X|| e^{r tau} dtau (0 <= r < lam)."""
        return self._memo("integral", key, F(r), self._integral)

    def _integral(self, key, r: Fraction) -> Fraction:
        r = F(r)
        if not 0 <= r < self.lam:
            raise ValueError("need 0 <= r < lambda")
        w, wT = self._weights(_up(r))
        s = float(np.sum(self.dts * w * self.V[key])) * _INFL
        tail = self.W[key] * wT / _down(self.lam - r) * _INFL
        return Fraction(_up(s + tail) * _INFL)

    def decay_gain(self, key, r: Fraction) -> Fraction:
        """Rational upper bound of sup_{s >= 0} int_0^s f(u) e^{-r (s - u)} du with
        f(u) = ||C e^{A u} X|| e^{r u} (0 < r < lam): the gain of an input that itself decays
        like e^{-r s} in the e^{r s}-weighted norm.  g(s) = int_0^s f(u) e^{-r(s-u)} du obeys
        g' = f - r g, so g(s_{k+1}) <= g(s_k) e^{-r Delta} + F_k (1 - e^{-r Delta})/r with F_k >= sup f
        on piece k, sup_piece g <= g(s_k) + F_k Delta, and beyond T0, g <= g(T0) + W e^{r T0}/(lam - r)."""
        return self._memo("decay", key, F(r), self._decay_gain)

    def _decay_gain(self, key, r: Fraction) -> Fraction:
        r = F(r)
        if not 0 < r < self.lam:
            raise ValueError("need 0 < r < lambda")
        ru = _up(r)
        rl = _down(r)
        w, wT = self._weights(ru)
        Fk = w * self.V[key] * _INFL
        decay = np.exp(-rl * self.dts) * _INFL  # >= e^{-r Delta}
        gain = -np.expm1(-ru * self.dts) / rl * _INFL  # >= (1 - e^{-r Delta})/r
        g, best = 0.0, 0.0
        for k in range(len(Fk)):
            best = max(best, (g + Fk[k] * self.dts[k]) * _INFL)
            g = (g * decay[k] + Fk[k] * gain[k]) * _INFL
        tail = (g + self.W[key] * wT / _down(self.lam - r)) * _INFL
        return Fraction(_up(max(best, tail)) * _INFL)

    def sup(self, key, r: Fraction) -> Fraction:
        """Rational upper bound of sup_{tau >= 0} ||C e^{A tau} X|| e^{r tau} (0 <= r < lam)."""
        return self._memo("sup", key, F(r), self._sup)

    def _sup(self, key, r: Fraction) -> Fraction:
        r = F(r)
        if not 0 <= r < self.lam:
            raise ValueError("need 0 <= r < lambda")
        w, wT = self._weights(_up(r))
        return Fraction(_up(max(float(np.max(w * self.V[key])), self.W[key] * wT)) * _INFL)


def _q_data(cert):
    """Exact A = T B T^{-1} (arb matrix), T, C_u, the inputs X_j, E (Fractions / arb)."""
    from flint import arb_mat

    kd, m = F(cert.kd), cert.m
    B, exact = build_B(cert.kp, cert.kd, cert.ds, cert.omega, cert.axis)
    km = kd * m
    with _prec(128):
        Bm = arb_mat([[to_arb(B[a][b]) for b in range(6)] for a in range(6)])
        T = arb_mat([[to_arb(Fraction(1 if a == b else 0) + (km if a == b + 3 else 0))
                      for b in range(6)] for a in range(6)])  # fmt: skip
        Ti = arb_mat([[to_arb(Fraction(1 if a == b else 0) - (km if a == b + 3 else 0))
                       for b in range(6)] for a in range(6)])  # fmt: skip
        A = T * Bm * Ti
    Xs = []
    for d in cert.ds:
        pi = projector(d)
        Xs.append([[kd if a == b else Fraction(0) for b in range(3)] for a in range(3)]
                  + [[F(cert.kp) * pi[a][b] for b in range(3)] for a in range(3)])  # fmt: skip
    Cu = [[(-km if a == b else Fraction(0)) for b in range(3)]
          + [Fraction(1 if a == b else 0) for b in range(3)] for a in range(3)]  # fmt: skip
    Tq = [[Fraction(1 if a == b else 0) + (km if a == b + 3 else 0) for b in range(6)]
          for a in range(6)]  # fmt: skip
    return A, Tq, Cu, Xs


def _Pq(cert) -> list:
    """P_q = T^{-T} P T^{-1} (exact): ||x||_{P_q} = ||z||_P for x = T z."""
    km = F(cert.kd) * cert.m
    Ti = [[Fraction(1 if a == b else 0) - (km if a == b + 3 else 0) for b in range(6)]
          for a in range(6)]  # fmt: skip
    P = [[F(x) for x in row] for row in cert.P]
    PTi = [[sum(P[a][c] * Ti[c][b] for c in range(6)) for b in range(6)] for a in range(6)]
    return [[sum(Ti[c][a] * PTi[c][b] for c in range(6)) for b in range(6)] for a in range(6)]


def gains(follower: int, cert, gy: Fraction, gz: Fraction, slow: float) -> KernelGains:
    """The per-piece bounds of follower ``follower`` (its verified LocalCertificate ``cert``,
    output gains gy (|y| <= gy ||z||_P) and gz (|z| <= gz ||z||_P), ``slow`` a float estimate of
    the slowest decay rate of B_i, used only to choose the pieces)."""
    A, Tq, Cu, Xs = _q_data(cert)
    Am, Ar = _arb_float(A)
    lam = F(cert.lambda_)
    Pq = _Pq(cert)
    lmax, lmin = lmax_upper(Pq), lmin_lower(Pq)
    kappa = math.sqrt(_up(lmax / lmin)) * _INFL  # ||D||_P <= kappa ||D||_2 and back
    slp = math.sqrt(_up(lmax)) * _INFL
    lam_lo = _down(lam)
    # inputs X (float + radius): the parents' X_j, E = [0; I], T (homogeneous part from z)
    inputs: dict = {}
    for k, X in enumerate(Xs):
        inputs[k] = _arb_float(X)
    inputs["E"] = (np.vstack([np.zeros((3, 3)), np.eye(3)]), np.zeros((6, 3)))
    inputs["T"] = _arb_float(Tq)
    outputs = {"y": (np.hstack([np.eye(3), np.zeros((3, 3))]), np.zeros((3, 6)))}
    outputs["u"] = _arb_float(Cu)
    gC = {"y": _up(gy), "u": _up(gz)}
    # piece schedule (heuristic): pieces short against the slow modes' |rate + i omega|, until
    # the certificate's tail is negligible against the integral so far (checked in floats)
    slow = max(float(slow), 1e-6)
    fast = slow + abs(float(cert.omega))
    dmax = 2.0 ** math.floor(math.log2(max(SLOW_STEP / fast, DT0)))
    tailc = max(gC.values()) * slp * math.sqrt(6.0) / (0.5 * lam_lo)  # float estimate only
    # e^{A Delta} (float + rigorous error, arb) and, per input X, the ball of e^{A [0, Delta]} X,
    # once per piece length
    from flint import arb, arb_mat

    expo: dict = {}
    dball: dict = {}  # (Delta, input) -> (mid, rad) containing e^{A s} X for all s in [0, Delta]
    with _prec(128):
        Aarb = arb_mat(A)
        A2t, A2r = _arb_float(Aarb * Aarb)
        xarb: dict = {n: arb_mat([[to_arb(x) for x in row] for row in X]) for n, X in enumerate(Xs)}
        xarb["E"] = arb_mat(
            [[0] * 3] * 3 + [[1 if a == b else 0 for b in range(3)] for a in range(3)]
        )
        xarb["T"] = arb_mat([[to_arb(x) for x in row] for row in Tq])
        xarb["I"] = arb_mat([[1 if a == b else 0 for b in range(6)] for a in range(6)])

    def piece_length(d: float) -> None:
        with _prec(128):
            E1 = (Aarb * arb(d)).exp()
            Et, Er = _arb_float(E1)
            Es = (Aarb * arb(d / 2, d / 2)).exp()  # contains e^{A s} for every s in [0, d]
            eta = float(_fro(Er))  # ||Et - e^{A d}||_2
            nu = math.exp(-lam_lo * d) * (1 + 1e-15) * _INFL  # >= ||e^{A d}||_{P_q}
            expo[d] = (Et, eta, nu)
            for xn, xa in xarb.items():
                dball[(d, xn)] = _arb_float(Es * xa)

    # the float steps M_{k+1} = M_k Et(Delta_k) (M_k ~ e^{A tau_k}), until the certificate's tail
    # (a float estimate, heuristic) is below TAIL_SHARE of the integral so far
    sizes: list[float] = []
    taus: list[float] = []
    mats: list[np.ndarray] = []
    t, d, count = 0.0, DT0, 0
    M = np.eye(6)
    acc = 0.0
    while len(taus) < MAX_PIECES:
        nM = math.sqrt(float(np.vdot(M, M)))
        if len(taus) % 64 == 0 and t * slow >= 4.0:
            if tailc * nM * math.exp(0.5 * lam_lo * t) < TAIL_SHARE * acc:
                break
        if d not in expo:
            piece_length(d)
        sizes.append(d)
        taus.append(t)
        mats.append(M)
        acc += d * nM * math.exp(0.5 * lam_lo * t)
        M = M @ expo[d][0]
        t += d
        count += 1
        if count >= PIECES_PER_SIZE and d < dmax:
            d, count = d * 2, 0
    mats.append(M)
    K = len(taus)
    Ms = np.stack(mats)  # (K + 1, 6, 6)
    # the rigorous error recursion (module docstring): eps_{k+1} = eps_k nu_k
    # + kappa (||M_k|| eta_k + rounding of the product), in the P_q norm
    dts = np.array(sizes)
    Etk = np.stack([expo[x][0] for x in sizes])  # (K, 6, 6)
    rho = 4 * 6 * _U * _fro(np.matmul(np.abs(Ms[:K]), np.abs(Etk)))
    nMk = _fro(Ms[:K])
    etak = np.array([expo[x][1] for x in sizes])
    nuk = np.array([expo[x][2] for x in sizes])
    inc = kappa * (nMk * etak + rho)
    eps = np.zeros(K + 1)  # ||M_k - e^{A tau_k}||_{P_q}
    e = 0.0
    for k in range(K):
        e = (e * float(nuk[k]) + float(inc[k])) * _INFL
        eps[k + 1] = e
    err2 = kappa * eps  # ||M_k - e^{A tau_k}||_2 at the K + 1 nodes
    nMs = _fro(Ms)
    out = KernelGains(follower, lam, np.array(taus), dts, float(t), work=K)

    def left(Ct, rC, Rt, rR):
        """(L, err): per node k the float L_k = Ct M_k Rt and a bound of ||C e^{A tau_k} R - L_k||_2
        for every exact C, R within the radii rC, rR (M_k's error and float rounding included)."""
        L = np.matmul(np.matmul(Ct, Ms), Rt)
        rnd = 8 * 6 * _U * _fro(np.matmul(np.matmul(np.abs(Ct), np.abs(Ms)), np.abs(Rt)))
        nC = float(_fro(np.abs(Ct) + rC))
        nR = float(_fro(np.abs(Rt) + rR))
        nCM = _fro(np.matmul(np.abs(Ct), np.abs(Ms)))
        err = rnd + nCM * float(_fro(rR)) + float(_fro(rC)) * nMs * nR + nC * err2 * nR
        return L, err * _INFL

    def apply(L, err, Yt, rY, sel):
        """Per node in sel, a bound of ||(exact C e^{A tau} R) Y||_2 for every exact Y within rY."""
        L_, e_ = L[sel], err[sel]
        LY = np.matmul(L_, Yt)
        rnd = 4 * 6 * _U * _fro(np.matmul(np.abs(L_), np.abs(Yt)))
        nY = float(_fro(np.abs(Yt) + rY))
        return (_spec(LY) + rnd + _fro(L_) * float(_fro(rY)) + e_ * nY) * _INFL

    I6 = (np.eye(6), np.zeros((6, 6)))
    allk = slice(None)
    esn = np.zeros(K)  # per piece: ||e^{A s}||_F over s in [0, Delta] (ball bound)
    for d in set(sizes):
        Ym, Yr = dball[(d, "I")]
        esn[dts == d] = float(_fro(np.abs(Ym) + Yr))
    for cn, (Ct, rC) in outputs.items():
        L0, e0 = left(Ct, rC, *I6)
        L2, e2 = left(Ct, rC, A2t, A2r)  # C e^{A tau_k} A^2: small once the fast modes are gone
        out.L0[cn], out.e0[cn] = L0, e0
        out.var2[cn] = (_fro(L2[:K]) + e2[:K]) * esn * _INFL
        out.WT[cn] = gC[cn] * slp * (float(nMs[K]) + float(err2[K])) * _INFL
        for xn, (Xt, rX) in inputs.items():
            val = apply(L0, e0, Xt, rX, allk)  # K + 1 nodes
            # on a piece: ||f(s)|| <= max(||f(0)||, ||f(Delta)||) + Delta^2/8 sup ||f''||,
            # f(s) = C e^{A (tau_k + s)} X, f'' = C e^{A tau_k} A^2 e^{A s} X (interpolation error)
            F2 = np.zeros(K)
            for d in set(sizes):
                sel = np.flatnonzero(dts == d)
                Ym, Yr = dball[(d, xn)]
                F2[sel] = apply(L2, e2, Ym, Yr, sel)
            out.V[(cn, xn)] = (np.maximum(val[:K], val[1:]) + dts**2 / 8 * F2) * _INFL
            # tail: g_C sqrt(lmax P_q) ||e^{A T0} X||_2
            MX = Ms[K] @ Xt
            nMX = (
                float(_fro(MX))
                + 8 * 6 * _U * float(_fro(np.abs(Ms[K]) @ np.abs(Xt)))
                + float(nMs[K]) * float(_fro(rX))
                + err2[K] * float(_fro(np.abs(Xt) + rX))
            )  # fmt: skip
            out.W[(cn, xn)] = gC[cn] * slp * nMX * _INFL
    if not all(np.all(np.isfinite(v)) for v in out.V.values()):
        raise CannotProveError("kernel gains", "a piece bound is not finite", follower)
    return out


def homogeneous_x(cert, lo, hi, ylo=None, yhi=None) -> tuple[np.ndarray, float, float, float]:
    """(x, xr, zr): every x_i = T z_i - [0; kd sum_j y_j] with z_i in the box [lo, hi] (6-vector)
    and, when given, sum_j y_j in the box [ylo, yhi] (3-vector; else the sum is left out and the
    caller bounds its part) is x_i = x' + T w - E kd v with |x' - x| <= xr, |w| <= zr and
    |v| <= sr (x a float vector; T = [[I, 0], [kd m I, I]], E = [0; I] exact; float rounding
    included): the boxes' radii are kept apart so that they go through the gains
    sup ||C e^{A tau} T|| and sup ||C e^{A tau} E|| instead of ||T|| sup ||C e^{A tau}||."""
    kd, km = F(cert.kd), F(cert.kd) * cert.m
    kmf, kdf = float(km), float(kd)
    rk, rd = _up(abs(km - Fraction(kmf))), _up(abs(kd - Fraction(kdf)))
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    zm = (lo + hi) / 2
    zr = np.maximum(hi - zm, zm - lo)
    if ylo is None:
        sm = sr = np.zeros(3)
    else:
        ylo, yhi = np.asarray(ylo, dtype=float), np.asarray(yhi, dtype=float)
        sm = (ylo + yhi) / 2
        sr = np.maximum(yhi - sm, sm - ylo)
    x = np.concatenate([zm[:3], zm[3:] + kmf * zm[:3] - kdf * sm])
    mag = np.concatenate(
        [np.abs(zm[:3]), np.abs(zm[3:]) + abs(kmf) * np.abs(zm[:3]) + abs(kdf) * np.abs(sm)]
    )
    rnd = 4 * _U * float(np.linalg.norm(mag))
    zrn = float(np.linalg.norm(zr)) * _INFL
    srn = float(np.linalg.norm(sr)) * _INFL
    xr = (
        rd * srn + rk * float(np.linalg.norm(zm[:3])) + rd * float(np.linalg.norm(sm)) + rnd
    ) * _INFL
    return x, xr + 1e-300, zrn, srn
