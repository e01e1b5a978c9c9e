"""Symbols, matrices and helpers shared by the claim modules.

Conventions: per neighbor the Lyapunov constants are c3 = kp/(kd m), c2 = kp/2,
c1 = kd - 1/(kd m^2) (eq. [eq:Qi_Sigmai]); A = [[0, -I], [kp S, kd m I]] with S = sum pi.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from ..core import Domain, Outcome, Step, blocks, combine, matrix_identity

kp, kd, m = sp.symbols("kp kd m", positive=True)
I3, Z3 = sp.eye(3), sp.zeros(3)


def vec3(name: str) -> sp.Matrix:
    """A column of three real symbols name1, name2, name3."""
    return sp.Matrix(sp.symbols(f"{name}1:4", real=True))


def sym3(name: str) -> sp.Matrix:
    """A symmetric 3x3 matrix of real symbols (e.g. a gain K, or a finite sum of projectors)."""
    return sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"{name}{min(r, c)}{max(r, c)}", real=True))


def finish(
    steps: Sequence[Step],
    detail: str,
    *,
    correction: str | None = None,
    data: dict | None = None,
) -> Outcome:
    """The claim's outcome from its steps: status (and counterexample) from the ``claim`` steps,
    the correction's status from the ``correction`` steps."""
    own = [s for s in steps if s.role == "claim"]
    corr = [s for s in steps if s.role == "correction"]
    status, cex = combine(own)
    corr_status = combine(corr)[0] if correction is not None else None
    return Outcome(status, detail, cex, correction, corr_status, data or {}, tuple(steps))


def generic_psd_sum(term_name: str, term, gram, sum_name: str, applied: str) -> tuple[Step, Step]:
    """A finite sum of PSD terms, one per generic unit vector y (symbols standing for any member of
    the index set): the identity x^T term(y) x = gram(y, x) (a sum of squares) and the kernel rule
    finite-sum for the sum, for any number of terms."""
    from ..core import unit_vector
    from ..steps import identity, rule

    y = unit_vector("y")
    x = sp.Matrix(sp.symbols("x1:4", real=True))
    st = identity(
        term_name, (x.T * term(y) * x)[0] - gram(y, x), Domain(unit_vectors=[y], real=list(x))
    )
    return st, rule(sum_name, "finite-sum", [st], applied)


def coplanar_steps() -> list[Step]:
    """s = m is an eigenvalue of S = sum_j pi_j for every m: bearings in the plane n^T y = 0 have
    pi_j n = n (a generic such bearing), so S n = m n (finite sum of m equal terms)."""
    from ..core import proj
    from ..steps import matrix_eq, rule

    t = sp.Symbol("t", real=True)
    n = sp.Matrix([0, 0, 1])
    coplanar = matrix_eq(
        "generic bearing in the plane n^T y = 0 (y = (cos t, sin t, 0)): pi_j n = n",
        proj(sp.Matrix([sp.cos(t), sp.sin(t), 0])) * n,
        n,
    )
    return [
        coplanar,
        rule(
            "attained: coplanar bearings, S n = m n for every m",
            "finite-sum",
            [coplanar],
            "S n = sum_j pi_j n = m n (m equal terms)",
        ),
    ]


def lambda_M(c1, c2, c3):
    """lambda_M = (c1 c3 - c2^2)/(c1 + c3) (Lemma A1)."""
    return (c1 * c3 - c2**2) / (c1 + c3)


def lyapunov_matrices(mm: int | sp.Symbol, s_mat: sp.Matrix):
    """A_i, P_i, Q_i of eqs. [eq:Ai_Pi], [eq:Qi_Sigmai] for a given S = sum pi (symbolic)."""
    a = kd * mm
    A = blocks(Z3, -I3, kp * s_mat, a * I3)
    P = sp.Rational(1, 2) * blocks(I3, I3 / a, I3 / a, I3)
    c1, c2, c3 = kd - 1 / (kd * mm**2), kp / 2, kp / (kd * mm)
    Q = blocks(c3 * s_mat, c2 * s_mat, c2 * s_mat, mm * c1 * I3)
    return A, P, Q


def lyapunov_identity(Q_claimed: sp.Matrix, A: sp.Matrix, P: sp.Matrix, domain: Domain):
    """Decide A^T P + P A == Q_claimed (then d/dt x^T P x = -x^T Q x along x' = -A x)."""
    return matrix_identity(A.T * P + P * A, Q_claimed, domain)


def a2_matrices(S: sp.Matrix, mm, c1, c2, c3, c4, c5):
    """A, Q, H, D of Lemma A2 [lem:c] for S = sum pi."""
    A = blocks(Z3, -I3, c4 * S, c5 * I3)
    Q = blocks(c3 * S, c2 * S, c2 * S, mm * c1 * I3)
    H = blocks(S, Z3, Z3, mm * I3)
    D = blocks(c4**2 * I3, c5 * c4 * I3, c5 * c4 * I3, (c5**2 + 1) * I3)
    return A, Q, H, D


def spectral_rule(premises: Sequence[Step], *, role: str = "claim") -> Step:
    """The spectral reduction as the kernel rule ``spectral-blocks`` on the claim's 2x2-symbol steps."""
    from ..steps import rule

    return rule(
        SPECTRAL[0],
        "spectral-blocks",
        [p for p in premises if p.role == role],
        SPECTRAL[1] + " (0 <= S <= m I: proj.identities)",
        role=role,
    )


SPECTRAL = (
    "spectral reduction",
    "every block is a polynomial in the symmetric S = sum pi (0 <= S <= m I, see proj.identities), "
    "so in an orthonormal eigenbasis of S the 6x6 matrix splits into 2x2 blocks, one per eigenvalue "
    "s in [0, m]; the 6x6 matrix is PSD iff every 2x2 block is",
)
