"""Classical (infinitesimal) bearing rigidity of the desired configuration at t = 0.

Zhao & Zelazo (2016): with the bearing rigidity matrix R_B = diag(pi_{g_k}/||p_k||) (H (x) I_3)
over the (undirected) edges k, a framework in R^3 is infinitesimally bearing rigid iff
rank R_B = 3n - 4.  The paper's point is that bearing PE replaces this condition, so the tool
reports it for information: the paper's pyramid is *not* bearing rigid.

Being informational, the rank is computed by a dense SVD (cost O(E n^2), memory 72 E n bytes)
only up to ``DENSE_MAX_AGENTS`` agents; above that :func:`desired_rigidity` returns None and
:func:`rigidity_note` states the cap (issue #17: a 53.8 GiB dense matrix at n = 20,000).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..spec import Spec
from .geometry import bearing, proj

DENSE_MAX_AGENTS = 500  # dense SVD of the 3E x 3n matrix: ~1 s and ~50 MB at this size


@dataclass(frozen=True)
class Rigidity:
    rigid: bool
    rank: int
    required: int
    singular_values: tuple[float, ...]
    tolerance: float


def bearing_rigidity(positions: dict[int, np.ndarray], edges: list[tuple[int, int]]) -> Rigidity:
    """Rank test of the bearing rigidity matrix; rank counted with the SVD tolerance
    ``max(shape) * eps * sigma_max`` (numpy's default), reported alongside."""
    ids = sorted(positions)
    index = {a: k for k, a in enumerate(ids)}
    n = len(ids)
    undirected = sorted({tuple(sorted(e)) for e in edges})
    rb = np.zeros((3 * len(undirected), 3 * n))
    for k, (i, j) in enumerate(undirected):
        g, d = bearing(positions[j] - positions[i])
        block = proj(g) / d
        rb[3 * k : 3 * k + 3, 3 * index[i] : 3 * index[i] + 3] = -block
        rb[3 * k : 3 * k + 3, 3 * index[j] : 3 * index[j] + 3] = block
    sv = np.linalg.svd(rb, compute_uv=False) if rb.size else np.zeros(0)
    tol = float(max(rb.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0.0))
    rank = int(np.sum(sv > tol))
    required = 3 * n - 4
    return Rigidity(rank == required, rank, required, tuple(float(x) for x in sv), tol)


def desired_rigidity(spec: Spec, positions: dict[int, np.ndarray]) -> Rigidity | None:
    """The rank test at t = 0, or None above ``DENSE_MAX_AGENTS`` agents (see :func:`rigidity_note`)."""
    if len(spec.agents) > DENSE_MAX_AGENTS:
        return None
    edges = [(a.id, j) for a in spec.agents for j in a.neighbors]
    return bearing_rigidity(positions, edges)


def rigidity_note(n: int) -> str | None:
    """The line to print when the informational rigidity test was skipped for size."""
    if n <= DENSE_MAX_AGENTS:
        return None
    return (
        f"classical bearing rigidity not computed: {n} agents is above the cap of "
        f"{DENSE_MAX_AGENTS} for the dense rank test (informational only: bearing PE replaces "
        "rigidity in the paper's theorems)"
    )
