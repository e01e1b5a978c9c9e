"""Exact reference computations for the validated-kernel tests (issue #22 item 3).

Nothing here calls the code under test.  Matrices are lists of lists of ``Fraction``; floats are
converted exactly (``Fraction(float)`` is the exact binary value).  The rotating-frame field is
written again from docs/validated.md's ODE (module docstring of ``system.py``):

    y_i' = w K y_i + u_i,
    u_i' = w K u_i + sum_{j in N_i} [ h_ij(q_ij) + kd_i (u_j - u_i) ],
    q_ij = s d_ij + y_j - y_i,   h(q) = -s kp (d - c q),   c = (q.d)/(q.q),

and its Jacobian derived here by hand:  dh/dq = s kp (c I + q grad_c^T),
grad_c = d/(q.q) - 2 (q.d) q/(q.q)^2;  dq/dy_j = I, dq/dy_i = -I.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

import numpy as np

Mat = list[list[Fraction]]
K_Z = ((0, -1, 0), (1, 0, 0), (0, 0, 0))  # [e_z]x, exact


def fr(x) -> Fraction:
    """Exact rational value of an int / float / Fraction / decimal string."""
    if isinstance(x, np.ndarray):
        x = x.item()
    if isinstance(x, Fraction):
        return x
    if isinstance(x, (float, np.floating)):
        return Fraction(float(x))
    if isinstance(x, (int, np.integer)):
        return Fraction(int(x))
    return Fraction(x)


def fmat(A) -> Mat:
    return [[fr(x) for x in row] for row in np.asarray(A, dtype=object)]


def zeros(n: int, m: int | None = None) -> Mat:
    return [[Fraction(0)] * (n if m is None else m) for _ in range(n)]


def mm(A: Mat, B: Mat) -> Mat:
    Bt = list(zip(*B))
    return [[sum((a * b for a, b in zip(row, col)), Fraction(0)) for col in Bt] for row in A]


def tr(A: Mat) -> Mat:
    return [list(r) for r in zip(*A)]


def sym(A: Mat) -> Mat:
    n = len(A)
    return [[(A[i][j] + A[j][i]) / 2 for j in range(n)] for i in range(n)]


def inv(A: Mat) -> Mat:
    """Exact inverse by Gauss-Jordan elimination with a nonzero pivot."""
    n = len(A)
    M = [list(map(fr, row)) + [Fraction(int(i == j)) for j in range(n)] for i, row in enumerate(A)]
    for c in range(n):
        p = next(r for r in range(c, n) if M[r][c] != 0)
        M[c], M[p] = M[p], M[c]
        piv = M[c][c]
        M[c] = [x / piv for x in M[c]]
        for r in range(n):
            if r != c and M[r][c] != 0:
                f = M[r][c]
                M[r] = [x - f * y for x, y in zip(M[r], M[c])]
    return [row[n:] for row in M]


def to_float(A: Mat) -> np.ndarray:
    return np.array([[float(x) for x in row] for row in A])


def quad(S: Mat, v: Sequence[Fraction]) -> Fraction:
    return sum((v[a] * S[a][b] * v[b] for a in range(len(v)) for b in range(len(v))), Fraction(0))


def rayleigh(S: Mat, v) -> Fraction:
    """Exact Rayleigh quotient v^T S v / v^T v of a rational vector: a LOWER bound of
    lambda_max(S) for symmetric S."""
    v = [fr(x) for x in v]
    return quad(S, v) / sum((x * x for x in v), Fraction(0))


def lmax_lower(S: Mat, eigh=np.linalg.eigh) -> Fraction:
    """Exact lower bound of lambda_max(S) (S symmetric rational): the Rayleigh quotient of the
    float top eigenvector, exact (accurate to about the square of the eigenvector's error)."""
    _, V = eigh(to_float(S))
    return rayleigh(S, V[:, -1])


def sqrt_lo(x: Fraction, bits: int = 80) -> Fraction:
    """Rational r <= sqrt(x) (x >= 0), by integer square root."""
    n = x * (1 << (2 * bits))
    return Fraction(math.isqrt(n.numerator // n.denominator), 1 << bits)


def sqrt_hi(x: Fraction, bits: int = 80) -> Fraction:
    r = sqrt_lo(x, bits)
    while r * r < x:
        r += Fraction(1, 1 << bits)
    return r


class prec:
    """Context manager: python-flint working precision of at least ``bits`` bits."""

    def __init__(self, bits: int = 200) -> None:
        self.bits = bits

    def __enter__(self) -> prec:
        from flint import ctx

        self.old = ctx.prec
        ctx.prec = max(self.bits, self.old)
        return self

    def __exit__(self, *exc) -> None:
        from flint import ctx

        ctx.prec = self.old


def arb_of(x: Fraction):
    from flint import arb, fmpq

    x = fr(x)
    return arb(fmpq(x.numerator, x.denominator))


def arb_bounds(ball) -> tuple[Fraction, Fraction]:
    """Rationals (lo, hi) bracketing every point of an arb ball."""
    out = []
    for end in (ball.lower(), ball.upper()):
        m, e = end.man_exp()
        out.append(Fraction(int(m)) * Fraction(2) ** int(e))
    return out[0], out[1]


# ------------------------------------------------------------------ the rotating-frame field
class ExactField:
    """The field of docs/validated.md with exact data: parents[k] are the neighbours of follower k+1
    (0 = leader), d[k][m] the desired relative vector towards the m-th neighbour; axis e_z."""

    def __init__(self, parents, kp, kd, d, s, omega) -> None:
        self.parents = [list(p) for p in parents]
        self.kp = [fr(x) for x in kp]
        self.kd = [fr(x) for x in kd]
        self.d = [[tuple(fr(c) for c in v) for v in row] for row in d]
        self.s, self.w = fr(s), fr(omega)
        self.F = len(parents)
        self.n = 6 * self.F

    def _blocks(self, Z, k):
        if k == 0:
            return [Fraction(0)] * 3, [Fraction(0)] * 3
        return Z[6 * (k - 1) : 6 * k - 3], Z[6 * k - 3 : 6 * k]

    def f(self, Z) -> list[Fraction]:
        Z = [fr(x) for x in Z]
        out = [Fraction(0)] * self.n
        for k in range(self.F):
            i = k + 1
            y, u = self._blocks(Z, i)
            acc = [self.w * sum(K_Z[a][b] * u[b] for b in range(3)) for a in range(3)]
            for j, d in zip(self.parents[k], self.d[k]):
                yj, uj = self._blocks(Z, j)
                q = [self.s * d[a] + yj[a] - y[a] for a in range(3)]
                c = sum(q[a] * d[a] for a in range(3)) / sum(x * x for x in q)
                for a in range(3):
                    acc[a] += -self.s * self.kp[k] * (d[a] - c * q[a]) + self.kd[k] * (uj[a] - u[a])
            for a in range(3):
                out[6 * k + a] = self.w * sum(K_Z[a][b] * y[b] for b in range(3)) + u[a]
                out[6 * k + 3 + a] = acc[a]
        return out

    def jac(self, Z) -> Mat:
        Z = [fr(x) for x in Z]
        J = zeros(self.n)
        for k in range(self.F):
            r = 6 * k
            for a in range(3):
                J[r + a][r + 3 + a] = Fraction(1)
                for b in range(3):
                    J[r + a][r + b] = self.w * K_Z[a][b]
                    J[r + 3 + a][r + 3 + b] = self.w * K_Z[a][b]
                J[r + 3 + a][r + 3 + a] -= self.kd[k] * len(self.parents[k])
            y, _ = self._blocks(Z, k + 1)
            for j, d in zip(self.parents[k], self.d[k]):
                yj, _ = self._blocks(Z, j)
                q = [self.s * d[a] + yj[a] - y[a] for a in range(3)]
                bq = sum(x * x for x in q)
                aq = sum(q[a] * d[a] for a in range(3))
                c = aq / bq
                grad = [d[a] / bq - 2 * aq * q[a] / bq**2 for a in range(3)]
                skp = self.s * self.kp[k]
                for a in range(3):
                    for b in range(3):
                        dh = skp * ((c if a == b else 0) + q[a] * grad[b])
                        J[r + 3 + a][r + b] -= dh
                        if j != 0:
                            J[r + 3 + a][6 * (j - 1) + b] += dh
                    if j != 0:
                        J[r + 3 + a][6 * (j - 1) + 3 + a] += self.kd[k]
        return J
