"""The formation error system (docs/validated note, section 1) in the rotating frame.

State ``Z = (y_1, u_1, y_2, u_2, ..., y_F, u_F)`` in R^{6F}; the leader is
agent 0 with ``y_0 = u_0 = 0``.  With ``omega_vec = w a`` (``a = axis/|axis|``,
so ``w K y = omega_vec x y``), the ODE (docs/validated note, section 1) is

    y_i' = w K y_i + u_i
    u_i' = w K u_i + sum_{j in N_i} [ h_ij(q_ij) + kd_i (u_j - u_i) ]
    q_ij = s d_ij + y_j - y_i
    h_ij(q) = kp_i pi(q)(y_j - y_i) = -s kp_i (d_ij - q (q.d_ij)/(q.q))

(the last identity is the docs/validated note's ``pi(q)(y_j - y_i) = -s pi(q) d_ij``).  The
right-hand side is rational in Z, defined iff every q_ij != 0.

Jacobian (derived by hand, checked against finite differences in the tests):
with ``a = q.d``, ``b = q.q``, ``c = a/b``,

    dh/dq = s kp [ (q.d) I + q d^T ]/|q|^2 - 2 s kp (q.d) q q^T/|q|^4
          = s kp [ c I + q (d - 2 c q)^T / b ],

and ``dq/dy_j = I``, ``dq/dy_i = -I``.  At Z = 0 (q = s d) this is
``kp pi(d/|d|)``, which reproduces the docs/validated note's constant matrix B.

Time-varying scale (issue #25 item 1; docs/validated note, section 1b).  With a sinusoidal
scale ``s(t) = mean + amplitude sin(frequency t + phase)`` (spec.Scale, frequency in rad/s) the
equations above hold with s(t) in place of s (claim ``breathing.error_equations``).  The system
is kept autonomous by appending the phase as two polynomial states at the END of Z,

    Z = (y_1, u_1, ..., y_F, u_F, sigma, kappa),   sigma' = f kappa,  kappa' = -f sigma,

sigma(0) = sin(phase), kappa(0) = cos(phase) (arb balls), whose unique solution is
sigma = sin(f t + phase), kappa = cos(f t + phase); s = mean + amplitude sigma.  Then

    h_ij = kp_i (s g(q) - s d_ij),  g(q) = q (q.d)/(q.q),  q = s d_ij + y_j - y_i,

is rational in Z, the Taylor-mode recurrences gain one series product (s g), and the Jacobian
gains the column d h/d sigma = amplitude (Dh d - kp (d - g)) (Dh = dh/dq as above, with s(sigma)).
At Z = 0 (q = s d, g = d) that column vanishes: the linearisation is the constant-scale B plus
the phase's rotation block, whatever s is.  ``n = 6F + 2`` then, ``nz = 6F`` in every case.

Data are kept exactly (Fractions; floats are taken as their exact binary
value, strings/Decimals are parsed exactly) and as rigorous float interval
enclosures (the only irrational constant, ``omega_vec = w axis/|axis|``, is
computed in python-flint arb at 128 bits and rounded outward).
"""

from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction

import numpy as np

from .interval import Interval

__all__ = ["FormationSystem", "Edge", "SinusoidalScale", "to_fraction"]

_P1 = np.array([1, 2, 0])
_P2 = np.array([2, 0, 1])


def to_fraction(x) -> Fraction:
    """Exact rational value: Fraction/int exact, float exact binary value, str/Decimal exact decimal."""
    if isinstance(x, Fraction):
        return x
    if isinstance(x, (int, np.integer)):
        return Fraction(int(x))
    if isinstance(x, (float, np.floating)):
        return Fraction(float(x))
    if isinstance(x, (str, Decimal)):
        return Fraction(x)
    try:  # fmpq and friends
        return Fraction(int(x.p), int(x.q))
    except AttributeError:
        return Fraction(x)


def _sum(x, axis):
    if isinstance(x, Interval):
        return x.sum(axis)
    return np.sum(x, axis=axis)


def _cross(om, v):
    """om x v along the last axis (om constant (3,), float or Interval)."""
    return om[_P1] * v[..., _P2] - om[_P2] * v[..., _P1]


def _empty_like_kind(interval: bool, shape):
    return Interval.empty(shape) if interval else np.empty(shape)


def _concat(items, axis, interval):
    if interval:
        return Interval.concatenate(items, axis=axis)
    return np.concatenate(items, axis=axis)


def _stack(items, axis, interval):
    if interval:
        return Interval.stack(items, axis=axis)
    return np.stack(items, axis=axis)


@dataclass(frozen=True)
class Edge:
    """Edge (i, j): follower i senses neighbour j (j = 0: the leader).

    x~_ij = (Z[yj] - Z[yi], Z[uj] - Z[ui]) and q_ij = s d_ij + Z[yj] - Z[yi],
    where a slice of ``None`` stands for the leader's zero block.
    """

    index: int
    i: int
    j: int
    yi: slice
    ui: slice
    yj: slice | None
    uj: slice | None
    d: tuple  # exact Fractions
    sd: np.ndarray  # float s*d (nearest), informative only


def _g_coefficient_fast(d, Q, Bq, Cc, k: int, qk):
    """Float, unbatched FormationSystem._g_coefficient (taylor_fast): coefficient k of
    g(q) = q (q.d)/(q.q), storing q_k, b_k, c_k in Q, Bq, Cc (shapes (N+1, E, 3), (N+1, E))."""
    Q[k] = qk
    ak = (qk * d).sum(-1)
    bk = np.einsum("kec,kec->e", Q[: k + 1], Q[k::-1])
    Bq[k] = bk
    if k == 0:
        ck = ak / bk
    else:
        ck = (ak - np.einsum("ke,ke->e", Bq[1 : k + 1], Cc[k - 1 :: -1])) / Bq[0]
    Cc[k] = ck
    return np.einsum("kec,ke->ec", Q[: k + 1], Cc[k::-1])


class _Consts:
    pass


@dataclass(frozen=True)
class SinusoidalScale:
    """s(t) = mean + amplitude sin(frequency t + phase), exactly as spec.Scale defines it
    (frequency in rad/s), with exact rational data; ``s_min = mean - |amplitude|`` is a lower
    bound of s(t) for all t, ``s_max = mean + |amplitude|`` an upper bound."""

    mean: Fraction
    amplitude: Fraction
    frequency: Fraction
    phase: Fraction

    @staticmethod
    def of(mean, amplitude, frequency, phase=0) -> SinusoidalScale:
        return SinusoidalScale(*(to_fraction(x) for x in (mean, amplitude, frequency, phase)))

    @property
    def s_min(self) -> Fraction:
        return self.mean - abs(self.amplitude)

    @property
    def s_max(self) -> Fraction:
        return self.mean + abs(self.amplitude)

    def initial_arb(self):
        """(s(0), s'(0), sin(phase), cos(phase)) as arb balls (current precision)."""
        from flint import arb

        def a(x: Fraction):
            return arb(x.numerator) / arb(x.denominator)

        ph = a(self.phase)
        si, co = ph.sin(), ph.cos()
        s0 = a(self.mean) + a(self.amplitude) * si
        return s0, a(self.amplitude) * a(self.frequency) * co, si, co


class FormationSystem:
    """Formation error system Z' = F(Z) (docs/validated note, section 1), any number of followers/neighbours.

    Parameters
    ----------
    parents : list of lists; ``parents[k]`` are the neighbours of follower
        ``k+1`` (indices: 0 = leader, else a follower number < k+1).  A
        1-indexed list whose entry 0 is ``None`` or ``[]`` is also accepted (then
        kp, kd, d are 1-indexed in the same way).
    kp, kd : per-follower gains.
    d : ``d[k][m]`` = desired relative position d_ij = p*_j(0) - p*_i(0) of follower
        k+1 towards its m-th neighbour (3-vector).
    s : constant scale > 0;  omega : rotation rate w;  axis : rotation axis (nonzero).
    scale : optional :class:`SinusoidalScale`: q_ij = s(t) d_ij with s(t) the sinusoid, the phase
        appended to Z as (sigma, kappa) (module docstring); ``s`` must then be 1.
    """

    def __init__(self, parents, kp, kd, d, s, omega, axis, scale: SinusoidalScale | None = None):
        parents = [list(p) if p is not None else None for p in parents]
        kp, kd, d = list(kp), list(kd), list(d)
        if len(parents) > 0 and (parents[0] is None or len(parents[0]) == 0):
            parents = parents[1:]
            if len(kp) == len(parents) + 1:
                kp = kp[1:]
            if len(kd) == len(parents) + 1:
                kd = kd[1:]
            if len(d) == len(parents) + 1:
                d = d[1:]
        F = len(parents)
        if F == 0:
            raise ValueError("need at least one follower")
        if not (len(kp) == len(kd) == len(d) == F):
            raise ValueError("kp, kd, d must have one entry per follower")
        self.F = F
        self.nz = 6 * F  # error components (y_i, u_i); the phase (if any) follows
        self.scale = scale
        self.n = self.nz + (2 if scale is not None else 0)
        self.parents = [[int(j) for j in p] for p in parents]
        self.kp_exact = [to_fraction(x) for x in kp]
        self.kd_exact = [to_fraction(x) for x in kd]
        self.s_exact = to_fraction(s)
        self.omega_exact = to_fraction(omega)
        self.axis_exact = tuple(to_fraction(x) for x in axis)
        if self.s_exact <= 0:
            raise ValueError("s must be > 0")
        if scale is not None:
            if self.s_exact != 1:
                raise ValueError("with a sinusoidal scale the constant s must be 1")
            if not scale.s_min > 0:
                raise ValueError("the sinusoidal scale needs mean - |amplitude| > 0")
            if scale.frequency < 0:
                raise ValueError("the scale's frequency must be >= 0")
        if all(a == 0 for a in self.axis_exact):
            raise ValueError("axis must be nonzero")
        edges: list[Edge] = []
        d_exact = []
        for k, (plist, dlist) in enumerate(zip(self.parents, d)):
            i = k + 1
            if len(plist) == 0:
                raise ValueError(f"follower {i} has no neighbours")
            if len(dlist) != len(plist):
                raise ValueError(f"follower {i}: d and parents lengths differ")
            if len(set(plist)) != len(plist):
                raise ValueError(f"follower {i}: repeated neighbour")
            drow = []
            for j, dv in zip(plist, dlist):
                if not (0 <= j < i):
                    raise ValueError(
                        f"follower {i}: neighbour {j} not earlier in topological order"
                    )
                dv = tuple(to_fraction(x) for x in dv)
                if len(dv) != 3 or all(x == 0 for x in dv):
                    raise ValueError(f"edge ({i},{j}): d must be a nonzero 3-vector")
                drow.append(dv)
                yi = slice(6 * (i - 1), 6 * (i - 1) + 3)
                ui = slice(6 * (i - 1) + 3, 6 * i)
                yj = None if j == 0 else slice(6 * (j - 1), 6 * (j - 1) + 3)
                uj = None if j == 0 else slice(6 * (j - 1) + 3, 6 * j)
                sd = np.array([float(self._s_low() * x) for x in dv])
                edges.append(Edge(len(edges), i, j, yi, ui, yj, uj, dv, sd))
            d_exact.append(drow)
        self.d_exact = d_exact
        self._edges = edges
        self.E = len(edges)
        self._ei = np.array([e.i for e in edges])
        self._ej = np.array([e.j for e in edges])
        self.m = [len(p) for p in self.parents]
        self._build_constants()

    # ----------------------------------------------------------------- setup
    def _s_low(self) -> Fraction:
        """A lower bound of s(t) for all t (the constant s, or mean - |amplitude|)."""
        return self.s_exact if self.scale is None else self.scale.s_min

    def _omega_arb(self):
        from flint import arb, ctx

        old = ctx.prec
        ctx.prec = 128
        try:
            ax = [arb(a.numerator) / arb(a.denominator) for a in self.axis_exact]
            nrm = (ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]).sqrt()
            w = arb(self.omega_exact.numerator) / arb(self.omega_exact.denominator)
            return [w * a / nrm for a in ax]
        finally:
            ctx.prec = old

    def _build_constants(self):
        E, F = self.E, self.F  # noqa: F841
        s = self.s_exact
        om_arb = self._omega_arb()
        ci, cf = _Consts(), _Consts()
        ci.om = Interval.from_arb(om_arb)
        cf.om = ci.om.mid()
        # exact constants per edge
        d_fr = [[x for x in e.d] for e in self._edges]
        kp_e = [self.kp_exact[e.i - 1] for e in self._edges]
        kd_e = [self.kd_exact[e.i - 1] for e in self._edges]
        ci.d = Interval.from_fraction(d_fr)
        ci.sd = Interval.from_fraction([[s * x for x in row] for row in d_fr])
        ci.skp = Interval.from_fraction([s * k for k in kp_e])
        ci.skpd = Interval.from_fraction([[s * k * x for x in row] for row, k in zip(d_fr, kp_e)])
        ci.kd = Interval.from_fraction(kd_e)
        ci.kdm = Interval.from_fraction([self.kd_exact[f] * self.m[f] for f in range(F)])
        inc = np.zeros((F, E, 1))
        for e in self._edges:
            inc[e.i - 1, e.index, 0] = 1.0
        ci.inc = inc
        cf.inc = inc
        cf.d = np.array([[float(x) for x in row] for row in d_fr])
        cf.sd = np.array([[float(s * x) for x in row] for row in d_fr])
        cf.skp = np.array([float(s * k) for k in kp_e])
        cf.skpd = np.array([[float(s * k * x) for x in row] for row, k in zip(d_fr, kp_e)])
        cf.kd = np.array([float(k) for k in kd_e])
        cf.kdm = np.array([float(self.kd_exact[f] * self.m[f]) for f in range(F)])
        if self.scale is not None:  # the sinusoidal scale (module docstring): s enters as a series
            sc = self.scale
            smin = sc.s_min
            ci.sd = Interval.from_fraction([[smin * x for x in row] for row in d_fr])  # informative
            cf.sd = np.array([[float(smin * x) for x in row] for row in d_fr])
            ci.kp = Interval.from_fraction(kp_e)
            cf.kp = np.array([float(k) for k in kp_e])
            for name, val in (("mean", sc.mean), ("amp", sc.amplitude), ("freq", sc.frequency)):
                setattr(ci, name, Interval.from_fraction(val))
                setattr(cf, name, float(val))
        self._ci, self._cf = ci, cf
        self.omega_vec = cf.om.copy()
        self.omega_vec_interval = ci.om

    # ------------------------------------------------------------- edge data
    def edge_list(self):
        """List of :class:`Edge` (follower i, neighbour j, slices into Z, exact d_ij)."""
        return list(self._edges)

    def _pad(self, Zb, interval):
        """(B, n) -> (B, F+1, 2, 3) with the leader's zero block first (the phase dropped)."""
        B = Zb.shape[0]
        Y = (Zb if self.scale is None else Zb[:, : self.nz]).reshape(B, self.F, 2, 3)
        zero = Interval.zeros((B, 1, 2, 3)) if interval else np.zeros((B, 1, 2, 3))
        return _concat([zero, Y], axis=1, interval=interval)

    def _edge_parts(self, Z):
        interval = isinstance(Z, Interval)
        shp = Z.shape
        Zb = Z.reshape(-1, self.n)
        Yp = self._pad(Zb, interval)
        dy = Yp[:, self._ej, 0, :] - Yp[:, self._ei, 0, :]
        du = Yp[:, self._ej, 1, :] - Yp[:, self._ei, 1, :]
        return shp[:-1], dy, du, interval

    def edge_errors(self, Z):
        """x~_ij = (y_j - y_i, u_j - u_i), shape (..., E, 6); float or Interval."""
        lead, dy, du, interval = self._edge_parts(Z)
        out = _concat([dy, du], axis=-1, interval=interval)
        return out.reshape(*lead, self.E, 6)

    def q_edges(self, Z):
        """q_ij = s d_ij + y_j - y_i (s = s(sigma) with a sinusoidal scale), shape (..., E, 3);
        float or Interval (rigorous)."""
        lead, dy, du, interval = self._edge_parts(Z)
        C = self._ci if interval else self._cf
        if self.scale is None:
            q = dy + C.sd
        else:
            q = dy + self._s_of(Z.reshape(-1, self.n))[:, None, None] * C.d
        return q.reshape(*lead, self.E, 3)

    def _s_of(self, Zb):
        """s = mean + amplitude sigma per row of Zb (B, n) (float or Interval)."""
        C = self._ci if isinstance(Zb, Interval) else self._cf
        return Zb[:, self.nz] * C.amp + C.mean

    def scale_bounds(self, Zbox) -> Interval:
        """Rigorous enclosure of s(t) over boxes of Z (..., n): mean + amplitude sigma with sigma
        in the box intersected with [-1, 1] (sigma = sin(...) exactly); the constant s when there
        is no sinusoidal scale."""
        if not isinstance(Zbox, Interval):
            Zbox = Interval.point(Zbox)
        lead = Zbox.shape[:-1]
        if self.scale is None:
            c = Interval.from_fraction(self.s_exact)
            return Interval(np.broadcast_to(c.lo, lead).copy(), np.broadcast_to(c.hi, lead).copy())
        sig = Zbox[..., self.nz]
        sig = Interval(np.maximum(sig.lo, -1.0), np.minimum(sig.hi, 1.0))
        if np.any(sig.lo > sig.hi):  # pragma: no cover - the enclosure contains sin(...)
            raise ValueError("phase box outside [-1, 1]: not an enclosure of sin")
        return sig * self._ci.amp + self._ci.mean

    # -------------------------------------------------------------- the field
    def rhs_series(self, X, generate: bool = False):
        """Taylor coefficients of F(X(t)) given Taylor coefficients of X(t).

        X: float ndarray or Interval of shape (B, N+1, n) (coefficient k of t^k).
        Returns the same kind, shape (B, N+1, n): coefficient k of F(X(t)),
        which depends on X_0..X_k only.  With ``generate=True`` (float only) the
        coefficients X_1..X_N are filled in from X_0 by X_{k+1} = F_k/(k+1),
        giving the Taylor polynomial of the solution.

        The recurrences (exact algebra for analytic series, b_0 != 0):
            q = s d [k=0] + y_j - y_i,   a_k = q_k.d,   b_k = sum_l q_l.q_{k-l},
            c_k = (a_k - sum_{l>=1} b_l c_{k-l}) / b_0,   g_k = sum_l q_l c_{k-l},
            h_k = s kp (g_k - d [k=0]).
        In interval arithmetic every operation is rounded outward and a b_0
        containing 0 yields [-inf, inf].
        """
        interval = isinstance(X, Interval)
        if generate and interval:
            raise ValueError("generate only for float arrays")
        if self.scale is not None:
            return self._rhs_series_scale(X, generate)
        C = self._ci if interval else self._cf
        B, N1, n = X.shape
        E, F = self.E, self.F  # noqa: F841
        Fo = _empty_like_kind(interval, (B, N1, n))
        Q = _empty_like_kind(interval, (B, N1, E, 3))
        Bq = _empty_like_kind(interval, (B, N1, E))
        Cc = _empty_like_kind(interval, (B, N1, E))
        ei, ej = self._ei, self._ej
        for k in range(N1):
            Yp = self._pad(X[:, k], interval)
            y = Yp[:, :, 0, :]
            dy = y[:, ej] - y[:, ei]
            qk = dy + C.sd if k == 0 else dy
            gk = self._g_coefficient(C, Q, Bq, Cc, k, qk)
            hk = C.skp[:, None] * gk
            if k == 0:
                hk = hk - C.skpd
            Fk = self._z_coefficient(C, Yp, hk, interval)
            Fo[:, k] = Fk
            if generate and k + 1 < N1:
                X[:, k + 1] = Fk / (k + 1)
        return Fo

    @staticmethod
    def _g_coefficient(C, Q, Bq, Cc, k: int, qk):
        """Coefficient k of g(q) = q (q.d)/(q.q) from q_0..q_k (:meth:`rhs_series`' recurrences
        a_k, b_k, c_k, g_k); stores q_k, b_k, c_k in Q, Bq, Cc."""
        Q[:, k] = qk
        ak = _sum(qk * C.d, -1)
        bk = _sum(_sum(Q[:, : k + 1] * Q[:, k::-1], -1), 1)
        Bq[:, k] = bk
        if k == 0:
            ck = ak / bk
        else:
            ck = (ak - _sum(Bq[:, 1 : k + 1] * Cc[:, k - 1 :: -1], 1)) / Bq[:, 0]
        Cc[:, k] = ck
        return _sum(Q[:, : k + 1] * Cc[:, k::-1, :, None], 1)

    def _z_coefficient(self, C, Yp, hk, interval: bool):
        """Coefficient k of the error components of F, (B, 6F): y_i' = w K y_i + u_i,
        u_i' = w K u_i + sum_j [h_ij + kd_i (u_j - u_i)], from the padded Yp = X_k and h_k."""
        u = Yp[:, :, 1, :]
        du = u[:, self._ej] - u[:, self._ei]
        tk = hk + C.kd[:, None] * du
        acc = _sum(tk[:, None] * C.inc, 2)  # (B, F, 3)
        yf = Yp[:, 1:, 0]
        uf = Yp[:, 1:, 1]
        dyf = _cross(C.om, yf) + uf
        duf = _cross(C.om, uf) + acc
        return _stack([dyf, duf], axis=2, interval=interval).reshape(Yp.shape[0], self.nz)

    def _rhs_series_scale(self, X, generate: bool):
        """:meth:`rhs_series` with the sinusoidal scale (module docstring): s_k = mean [k=0] +
        amplitude sigma_k, q_k = s_k d + y_j,k - y_i,k, c and g = q c as in the constant case,
        h_k = kp (sum_l s_l g_{k-l} - s_k d); sigma' = f kappa, kappa' = -f sigma."""
        interval = isinstance(X, Interval)
        C = self._ci if interval else self._cf
        B, N1, n = X.shape
        E, nz = self.E, self.nz
        Fo = _empty_like_kind(interval, (B, N1, n))
        Q = _empty_like_kind(interval, (B, N1, E, 3))
        G = _empty_like_kind(interval, (B, N1, E, 3))
        Bq = _empty_like_kind(interval, (B, N1, E))
        Cc = _empty_like_kind(interval, (B, N1, E))
        Ss = _empty_like_kind(interval, (B, N1))
        ei, ej = self._ei, self._ej
        for k in range(N1):
            Xk = X[:, k]
            Yp = self._pad(Xk, interval)
            y = Yp[:, :, 0, :]
            sig, kap = Xk[:, nz], Xk[:, nz + 1]
            sk = sig * C.amp
            if k == 0:
                sk = sk + C.mean
            Ss[:, k] = sk
            qk = (y[:, ej] - y[:, ei]) + sk[:, None, None] * C.d
            G[:, k] = self._g_coefficient(C, Q, Bq, Cc, k, qk)
            sg = _sum(Ss[:, : k + 1, None, None] * G[:, k::-1], 1)
            hk = (sg - sk[:, None, None] * C.d) * C.kp[:, None]
            Fz = self._z_coefficient(C, Yp, hk, interval)
            ph = _stack([kap * C.freq, -(sig * C.freq)], axis=1, interval=interval)
            Fk = _concat([Fz, ph], axis=1, interval=interval)
            Fo[:, k] = Fk
            if generate and k + 1 < N1:
                X[:, k + 1] = Fk / (k + 1)
        return Fo

    def f(self, Z):
        """F(Z) in floats (approximate), vectorised over leading axes."""
        Z = np.asarray(Z, dtype=np.float64)
        shp = Z.shape
        out = self.rhs_series(Z.reshape(-1, 1, self.n))[:, 0]
        return out.reshape(shp)

    def f_interval(self, Zbox):
        """Rigorous enclosure of {F(Z) : Z in Zbox} (Interval, leading axes allowed)."""
        if not isinstance(Zbox, Interval):
            Zbox = Interval.point(Zbox)
        shp = Zbox.shape
        out = self.rhs_series(Zbox.reshape(-1, 1, self.n))[:, 0]
        return out.reshape(*shp)

    def taylor(self, z0, order: int):
        """Float Taylor coefficients (order+1, n) of the solution through z0 (generic code)."""
        X = np.zeros((1, order + 1, self.n))
        X[0, 0] = z0
        self.rhs_series(X, generate=True)
        return X[0]

    def _fast_mats(self):
        if getattr(self, "_fm", None) is None:
            n, E = self.n, self.E
            L = self.linear_part()
            Sq = np.zeros((3 * E, n))
            G = np.zeros((n, 3 * E))
            for e in self._edges:
                for c in range(3):
                    Sq[3 * e.index + c, e.yi.start + c] -= 1.0
                    if e.yj is not None:
                        Sq[3 * e.index + c, e.yj.start + c] += 1.0
                    G[e.ui.start + c, 3 * e.index + c] = 1.0
            self._fm = (L, Sq, G)
        return self._fm

    def linear_part(self):
        """Float matrix L with F(Z) = L Z + (h terms scattered into the u rows); with a
        sinusoidal scale the phase's rotation block [[0, f], [-f, 0]] closes it."""
        n = self.n
        L = np.zeros((n, n))
        if self.scale is not None:
            L[self.nz, self.nz + 1] = self._cf.freq
            L[self.nz + 1, self.nz] = -self._cf.freq
        om = self._cf.om
        Kom = np.array([[0, -om[2], om[1]], [om[2], 0, -om[0]], [-om[1], om[0], 0]])
        for f in range(self.F):
            r = 6 * f
            L[r : r + 3, r : r + 3] = Kom
            L[r : r + 3, r + 3 : r + 6] = np.eye(3)
            L[r + 3 : r + 6, r + 3 : r + 6] = Kom - self._cf.kdm[f] * np.eye(3)
        for e in self._edges:
            if e.j != 0:
                L[e.ui, e.uj] += self._cf.kd[e.index] * np.eye(3)
        return L

    def taylor_fast(self, z0, order: int):
        """Same as :meth:`taylor` (approximate float coefficients), lower overhead."""
        if self.scale is not None:
            return self._taylor_fast_scale(z0, order)
        L, Sq, G = self._fast_mats()
        cf = self._cf
        N1, E = order + 1, self.E
        X = np.zeros((N1, self.n))
        X[0] = z0
        Q = np.empty((N1, E, 3))
        Bq = np.empty((N1, E))
        Cc = np.empty((N1, E))
        skp = cf.skp[:, None]
        with np.errstate(all="ignore"):
            for k in range(order):
                qk = (Sq @ X[k]).reshape(E, 3)
                if k == 0:
                    qk = qk + cf.sd
                hk = skp * _g_coefficient_fast(cf.d, Q, Bq, Cc, k, qk)
                if k == 0:
                    hk = hk - cf.skpd
                X[k + 1] = (L @ X[k] + G @ hk.ravel()) / (k + 1)
        return X

    def _taylor_fast_scale(self, z0, order: int):
        """:meth:`taylor_fast` with the sinusoidal scale (the recurrences of
        :meth:`_rhs_series_scale`, float only)."""
        L, Sq, G = self._fast_mats()
        cf = self._cf
        N1, E, nz = order + 1, self.E, self.nz
        X = np.zeros((N1, self.n))
        X[0] = z0
        Q = np.empty((N1, E, 3))
        Gs = np.empty((N1, E, 3))
        Bq = np.empty((N1, E))
        Cc = np.empty((N1, E))
        Ss = np.empty(N1)
        kp = cf.kp[:, None]
        with np.errstate(all="ignore"):
            for k in range(order):
                sk = cf.amp * X[k, nz] + (cf.mean if k == 0 else 0.0)
                Ss[k] = sk
                qk = (Sq @ X[k]).reshape(E, 3) + sk * cf.d
                Gs[k] = _g_coefficient_fast(cf.d, Q, Bq, Cc, k, qk)
                hk = kp * (np.einsum("k,kec->ec", Ss[: k + 1], Gs[k::-1]) - sk * cf.d)
                X[k + 1] = (L @ X[k] + G @ hk.ravel()) / (k + 1)
        return X

    # -------------------------------------------------------------- Jacobian
    def jac_interval(self, Zbox):
        """Rigorous enclosure of {dF/dZ (Z) : Z in Zbox}, shape (..., n, n)."""
        if not isinstance(Zbox, Interval):
            Zbox = Interval.point(Zbox)
        C = self._ci
        lead = Zbox.shape[:-1]
        Zb = Zbox.reshape(-1, self.n)
        B, n = Zb.shape[0], self.n
        J = Interval.zeros((B, n, n))
        om = C.om
        Kom = Interval.zeros((3, 3))
        Kom[0, 1] = -om[2]
        Kom[0, 2] = om[1]
        Kom[1, 0] = om[2]
        Kom[1, 2] = -om[0]
        Kom[2, 0] = -om[1]
        Kom[2, 1] = om[0]
        eye = np.eye(3)
        for f in range(self.F):
            r = 6 * f
            J[:, r : r + 3, r : r + 3] = Kom
            J[:, r : r + 3, r + 3 : r + 6] = eye
            J[:, r + 3 : r + 6, r + 3 : r + 6] = Kom - C.kdm[f] * eye
        q = self.q_edges(Zb)  # (B, E, 3)
        a = _sum(q * C.d, -1)  # (B, E)
        b = _sum(q.sqr(), -1)
        c = a / b
        dm2cq = C.d - (c[..., None] * q) * 2.0  # (B, E, 3)
        outer = q[..., :, None] * dm2cq[..., None, :]  # (B, E, 3, 3)
        if self.scale is None:
            Dh = (outer / b[..., None, None] + c[..., None, None] * eye) * C.skp[:, None, None]
        else:
            # dh/dq = s kp Dg(q) with s = s(sigma) per box; dh/dsigma = amplitude dh/ds,
            # dh/ds = -kp (d - g) + Dh d  (g = c q; module docstring)
            skp = self._s_of(Zb)[:, None] * C.kp  # (B, E)
            Dh = (outer / b[..., None, None] + c[..., None, None] * eye) * skp[..., None, None]
            dhs = _sum(Dh * C.d[:, None, :], -1) - (C.d - c[..., None] * q) * C.kp[:, None]
            dhsig = dhs * C.amp  # (B, E, 3)
            nz = self.nz
            for e in self._edges:
                ri = 6 * (e.i - 1) + 3
                J[:, ri : ri + 3, nz] = J[:, ri : ri + 3, nz] + dhsig[:, e.index]
            J[:, nz, nz + 1] = C.freq
            J[:, nz + 1, nz] = -C.freq
        for e in self._edges:
            ri = 6 * (e.i - 1) + 3
            ci_ = 6 * (e.i - 1)
            De = Dh[:, e.index]
            J[:, ri : ri + 3, ci_ : ci_ + 3] = J[:, ri : ri + 3, ci_ : ci_ + 3] - De
            if e.j != 0:
                cj = 6 * (e.j - 1)
                J[:, ri : ri + 3, cj : cj + 3] = J[:, ri : ri + 3, cj : cj + 3] + De
                J[:, ri : ri + 3, cj + 3 : cj + 6] = (
                    J[:, ri : ri + 3, cj + 3 : cj + 6] + C.kd[e.index] * eye
                )
        return J.reshape(*lead, n, n)

    def jac(self, Z):
        """Float Jacobian (midpoint of the point enclosure), for checks."""
        return self.jac_interval(Interval.point(np.asarray(Z, dtype=np.float64))).mid()

    def linearisation(self):
        """Constant matrix B = dF/dZ(0) from the docs/validated note's block formula (float);
        with a sinusoidal scale the phase's rotation block closes it (dh/dsigma = 0 at Z = 0)."""
        n = self.n
        Bm = np.zeros((n, n))
        if self.scale is not None:
            Bm[self.nz, self.nz + 1] = self._cf.freq
            Bm[self.nz + 1, self.nz] = -self._cf.freq
        om = self._cf.om
        Kom = np.array([[0, -om[2], om[1]], [om[2], 0, -om[0]], [-om[1], om[0], 0]])
        for f in range(self.F):
            r = 6 * f
            kp = float(self.kp_exact[f])
            kd = float(self.kd_exact[f])
            S = np.zeros((3, 3))
            for j, dv in zip(self.parents[f], self.d_exact[f]):
                g = np.array([float(x) for x in dv])
                g = g / np.linalg.norm(g)
                P = np.eye(3) - np.outer(g, g)
                S += P
                if j != 0:
                    cj = 6 * (j - 1)
                    Bm[r + 3 : r + 6, cj : cj + 3] += kp * P
                    Bm[r + 3 : r + 6, cj + 3 : cj + 6] += kd * np.eye(3)
            Bm[r : r + 3, r : r + 3] = Kom
            Bm[r : r + 3, r + 3 : r + 6] = np.eye(3)
            Bm[r + 3 : r + 6, r : r + 3] = -kp * S
            Bm[r + 3 : r + 6, r + 3 : r + 6] = Kom - kd * len(self.parents[f]) * np.eye(3)
        return Bm

    # ----------------------------------------------------------- initial data
    def base_shape(self):
        """Exact desired shape b_i - b_0 (Fractions), derived from d along first parents.

        Raises ValueError if the d_ij of a follower with several neighbours are
        inconsistent (not realisable as one formation).
        """
        b = [(Fraction(0), Fraction(0), Fraction(0))]
        for f in range(self.F):
            j0, d0 = self.parents[f][0], self.d_exact[f][0]
            bi = tuple(b[j0][c] - d0[c] for c in range(3))
            for j, dv in zip(self.parents[f], self.d_exact[f]):
                if tuple(b[j][c] - bi[c] for c in range(3)) != tuple(dv):
                    raise ValueError(f"inconsistent d for follower {f + 1}")
            b.append(bi)
        return b

    def initial_state(self, positions, velocities, base=None, as_interval=False):
        """Z(0) from absolute positions/velocities of agents 0..F (0 = leader).

        docs/validated note: e_i(0) = (p_i - p_0) - s (b_i - b_0), y_i(0) = e_i(0) (R(0) = I),
        u_i(0) = e_i'(0) = (v_i - v_0) + w s K (b_i - b_0), where b are the desired
        shape points p*(0) (default: derived from d, see :meth:`base_shape`).  With a sinusoidal
        scale s = s(0), the term - s'(0) (b_i - b_0) joins u_i(0), and Z(0) ends with
        (sin(phase), cos(phase)).
        Computed in exact rationals and arb (128 bits); returns the float
        midpoint, or with ``as_interval=True`` a rigorous Interval enclosure of
        the exact Z(0) defined by the (exactly converted) data.
        """
        from flint import arb, ctx

        P = [[to_fraction(x) for x in p] for p in positions]
        V = [[to_fraction(x) for x in v] for v in velocities]
        if len(P) != self.F + 1 or len(V) != self.F + 1:
            raise ValueError("need positions/velocities for agents 0..F")
        if base is None:
            b = self.base_shape()
        else:
            bb = [[to_fraction(x) for x in p] for p in base]
            b = [tuple(bb[i][c] - bb[0][c] for c in range(3)) for i in range(self.F + 1)]
        s = self.s_exact
        old = ctx.prec
        ctx.prec = 128
        try:
            om = self._omega_arb()
            vals = []
            if self.scale is not None:
                s0, s1, si, co = self.scale.initial_arb()
            for i in range(1, self.F + 1):
                if self.scale is None:
                    e = [(P[i][c] - P[0][c]) - s * b[i][c] for c in range(3)]
                    bs = [
                        arb((s * b[i][c]).numerator) / arb((s * b[i][c]).denominator)
                        for c in range(3)
                    ]
                    drift = [arb(0)] * 3
                    e_arb = [arb(x.numerator) / arb(x.denominator) for x in e]
                else:
                    b0 = [arb(b[i][c].numerator) / arb(b[i][c].denominator) for c in range(3)]
                    bs = [s0 * x for x in b0]
                    drift = [s1 * x for x in b0]  # s'(0) (b_i - b_0)
                    dp = [P[i][c] - P[0][c] for c in range(3)]
                    e_arb = [
                        arb(dp[c].numerator) / arb(dp[c].denominator) - bs[c] for c in range(3)
                    ]
                cr = [
                    om[1] * bs[2] - om[2] * bs[1],
                    om[2] * bs[0] - om[0] * bs[2],
                    om[0] * bs[1] - om[1] * bs[0],
                ]
                ue = [
                    arb((V[i][c] - V[0][c]).numerator) / arb((V[i][c] - V[0][c]).denominator)
                    + cr[c]
                    - drift[c]
                    for c in range(3)
                ]
                vals.extend(e_arb)
                vals.extend(ue)
            if self.scale is not None:
                vals.extend([si, co])
            box = Interval.from_arb(vals)
        finally:
            ctx.prec = old
        return box if as_interval else box.mid()
