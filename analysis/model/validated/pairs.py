"""Assumption 3 between EVERY pair of agents, not only along sensing edges (issue #22.1).

The paper's Assumption 3 is "no inter-agent collisions and occlusions occur".  The validated
route bounds every follower's error y_a(t) in the frame rotating with R(t) (region.py, docs/validated.md):
p_a(t) - p_b(t) = R(t)^T (s (b_a - b_b) + y_a(t) - y_b(t)) with b the desired shape p^0 and the
leader's y_0 = 0 (the errors are relative to the leader, so its own motion cancels).  R(t) is a
rotation, hence for every pair (a, b) and every t

    ||p_a(t) - p_b(t)|| = ||s (b_a - b_b) + y_a(t) - y_b(t)||
                        >= s ||b_a - b_b|| - |y_a(t)| - |y_b(t)|.

This module turns the route's rigorous per-agent bounds into a rigorous lower bound of
min_{t >= 0} ||p_a(t) - p_b(t)|| for every pair:

* on [0, t_end] (the validated enclosure, interval boxes of Z per piece): the distance of the
  pair's box, ||s (b_b - b_a) + [y_b] - [y_a]|| bounded below by the magnitude of its
  componentwise mignitude (exact on each piece up to the enclosure's width);
* for t >= t_end: s ||b_a - b_b|| - S_a - S_b with S_a >= sup_{t >= t_end} |y_a(t)| (the cascade
  comparison bounds of region.py, evaluated by ``ExpPoly.sup_upper``).

Time-varying scale (issue #25 item 1, docs/validated note section 1b): with s(t) >= s_min the
caller passes ``desired`` = s_min p^0 and, per enclosure piece k, an interval ``factor[k]``
containing s(t)/s_min for t in the piece.  Then p_a - p_b = R^T (f D + y_a - y_b) with
f = s/s_min >= 1 and D = s_min (p^0_a - p^0_b), and ||f D + dy|| = f ||D + dy/f||: the piece bound
is f_lo * (the bound of the pair's box with the y boxes divided by f), and after the enclosure
s(t) ||D/s_min|| >= ||D|| gives the same formula as for a constant scale (line of sight: the
point-segment distance is homogeneous of degree 1 in the three points, so the same holds).

No O(n^2) work at scale: a k-d tree of the desired shape (scipy.spatial.cKDTree) gives the only
pairs that need the time-resolved check, those whose desired distance is at most
d_nn + 2 max_a E_a (d_nn: the smallest desired distance, E_a >= sup_t |y_a(t)|).  Every other
pair is farther than d_nn + 2 max E - E_a - E_b >= d_nn >= the closest checked pair's bound, so
the minimum over the checked pairs is the minimum over all pairs (the floor of the unchecked
pairs is also returned and taken into the minimum, so no convergence argument is needed).

Line of sight (:func:`line_of_sight`): for every sensing edge (i, j) and third agent k, a
rigorous lower bound of dist(p_k(t), segment p_i(t) p_j(t)) for all t, from the same per-agent
bounds (time-global, conservative).  A positive radius certifies that no agent comes within it
of any sensing line of sight; agents are points, so "occlusion" means "within that radius".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .interval import Interval
from .lyapunov import sqrt_down

__all__ = [
    "PairsBound",
    "SightBound",
    "coincident_desired",
    "line_of_sight",
    "min_pair_distance",
    "position_error_bounds",
]

Point = tuple[Fraction, Fraction, Fraction]
# relative guard of the float k-d tree screen: it only selects pairs, and a selected pair's bound
# is rigorous; the guard makes sure no pair within the radius is missed by float rounding
_SCREEN_GUARD = 1e-9


@dataclass(frozen=True)
class PairsBound:
    """Rigorous lower bound ``distance`` of min over t >= 0 and over every pair of agents of
    ||p_a(t) - p_b(t)||, attained (as a bound) by ``pair`` (internal numbers, 0 = leader)."""

    distance: Fraction
    pair: tuple[int, int]
    checked: int  # pairs given the time-resolved check (the rest are farther, see module doc)
    agents: int


def coincident_desired(points: Sequence[Point]) -> tuple[int, int] | None:
    """Two agents with the same desired point (exact comparison), or None.  For a similarity
    motion p_a*(t) - p_b*(t) = s(t) R(t)^T (p^0_a - p^0_b): they coincide at every t."""
    seen: dict[Point, int] = {}
    for a, p in enumerate(points):
        key = tuple(Fraction(x) for x in p)
        if key in seen:
            return seen[key], a
        seen[key] = a  # type: ignore[index]
    return None


def position_error_bounds(piece_lo: np.ndarray, piece_hi: np.ndarray) -> np.ndarray:
    """(K, F + 1) rigorous upper bounds of |y_a(t)| on each enclosure piece (column 0: the
    leader, 0); ``piece_lo/hi`` are the (K, 6F) piece boxes of Z = (y_1, u_1, ...)."""
    Y = _positions(piece_lo, piece_hi)
    return Interval.point(Y.mag()).sqr().sum(-1).sqrt().hi


def _positions(
    piece_lo: np.ndarray, piece_hi: np.ndarray, factor: Interval | None = None
) -> Interval:
    """(K, F + 1, 3) boxes of y_a (leader first, exactly 0); with ``factor`` (K,) the boxes of
    y_a / f (module docstring, time-varying scale)."""
    K = piece_lo.shape[0]
    lo = np.asarray(piece_lo, float).reshape(K, -1, 2, 3)[:, :, 0, :]
    hi = np.asarray(piece_hi, float).reshape(K, -1, 2, 3)[:, :, 0, :]
    zero = np.zeros((K, 1, 3))
    Y = Interval(np.concatenate([zero, lo], axis=1), np.concatenate([zero, hi], axis=1))
    if factor is None:
        return Y
    _check_factor(factor, K)
    return Y * (1.0 / factor)[:, None, None]


def _check_factor(factor: Interval, K: int) -> None:
    if factor.shape != (K,) or not np.all(factor.lo > 0) or not np.all(factor.isfinite()):
        raise ValueError("factor must be a positive finite interval per enclosure piece")


def _scaled_down(low: np.ndarray, factor: Interval | None) -> np.ndarray:
    """Rigorous lower bound of f * x over f in ``factor`` for every x >= ``low`` (per piece,
    float arrays (K, ...)): f_lo low where low >= 0, f_hi low where it is negative."""
    if factor is None:
        return low
    shp = (-1,) + (1,) * (low.ndim - 1)
    f = np.where(low >= 0, factor.lo.reshape(shp), factor.hi.reshape(shp))
    return (Interval.point(low) * f).lo


def _float_up(x: Fraction) -> float:
    f = float(x)
    return f if Fraction(f) >= x else float(np.nextafter(f, np.inf))


def min_pair_distance(
    desired: Sequence[Point],
    piece_lo: np.ndarray,
    piece_hi: np.ndarray,
    after: Sequence[Fraction],
    known: Mapping[tuple[int, int], Fraction] | None = None,
    factor: Interval | None = None,
) -> PairsBound:
    """Rigorous lower bound of min_{t >= 0} ||p_a(t) - p_b(t)|| over every pair of agents.

    Parameters
    ----------
    desired : the desired shape s p^0_a (exact, agent 0 = the leader, then followers 1..F in
        the route's numbering); only differences matter.
    piece_lo, piece_hi : (K, 6F) validated enclosure boxes of Z on the pieces covering
        [0, t_end].
    after : per agent (0 = leader: 0) an upper bound of sup_{t >= t_end} |y_a(t)|.
    known : optional further rigorous lower bounds per pair (a < b), e.g. the region's edge
        bounds; a pair's bound is the largest of its valid bounds.
    factor : time-varying scale only (module docstring): per piece an interval containing
        s(t)/s_min on it, ``desired`` being s_min p^0.

    Raises ValueError when two agents share a desired point (the caller names the pair first).
    """
    A = len(desired)
    if A < 2:
        raise ValueError("need at least two agents")
    same = coincident_desired(desired)
    if same is not None:
        raise ValueError(f"agents {same} share a desired point")
    after_f = [Fraction(x) for x in after]
    K = int(piece_lo.shape[0])
    if factor is not None:
        _check_factor(factor, K)
    err = position_error_bounds(piece_lo, piece_hi) if K else np.zeros((0, A))
    E = np.array(
        [max(float(err[:, a].max()) if K else 0.0, _float_up(after_f[a])) for a in range(A)]
    )
    pts = np.array([[float(x) for x in p] for p in desired])
    from scipy.spatial import cKDTree

    tree = cKDTree(pts)
    dd, _ = tree.query(pts, k=2)
    d_nn = float(dd[:, 1].min())
    radius = d_nn + 2.0 * float(E.max())
    scale = float(np.abs(pts).max()) + radius
    cand = tree.query_pairs(
        radius * (1 + _SCREEN_GUARD) + _SCREEN_GUARD * scale, output_type="ndarray"
    )
    cand = np.sort(np.asarray(cand, dtype=int).reshape(-1, 2), axis=1)
    bounds = _pair_bounds(desired, piece_lo, piece_hi, after_f, cand, known or {}, factor)
    k = int(np.argmin([float(b) for b in bounds])) if len(bounds) else -1
    best = bounds[k] if k >= 0 else None
    # pairs not screened in: desired distance > radius, so distance >= radius - 2 max E
    floor = Fraction(radius) - 2 * Fraction(float(E.max()))
    if best is None or floor < best:
        # no checked pair below the floor of the others: report the floor (attained by no
        # particular pair; name the closest desired pair)
        a = int(np.argmin(dd[:, 1]))
        b = int(tree.query(pts[a], k=2)[1][1])
        pair = (min(a, b), max(a, b))
        return PairsBound(floor if best is None else min(floor, best), pair, len(cand), A)
    return PairsBound(best, (int(cand[k, 0]), int(cand[k, 1])), len(cand), A)


def _pair_bounds(
    desired, piece_lo, piece_hi, after, cand: np.ndarray, known, factor=None
) -> list[Fraction]:
    """Per candidate pair (a, b) the best rigorous lower bound of min_t ||p_a - p_b||."""
    if len(cand) == 0:
        return []
    K = int(piece_lo.shape[0])
    a, b = cand[:, 0], cand[:, 1]
    diff = [[Fraction(desired[j][c]) - Fraction(desired[i][c]) for c in range(3)] for i, j in cand]
    out = []
    for n, (i, j) in enumerate(cand):
        d_exact = sqrt_down(sum(x * x for x in diff[n]))  # s ||b_j - b_i||, rounded down
        out.append(d_exact - after[i] - after[j])  # t >= t_end
    if K:
        Y = _positions(piece_lo, piece_hi, factor)
        step = max(1, 200000 // max(K, 1))  # pairs per batch (memory ~ K * step * 3 floats)
        for s0 in range(0, len(cand), step):
            sl = slice(s0, s0 + step)
            q = Y[:, b[sl]] - Y[:, a[sl]] + Interval.from_fraction(diff[sl])
            low = Interval.point(q.mig()).sqr().sum(-1).sqrt().lo  # (K, P)
            low = _scaled_down(low, factor).min(axis=0)  # (P,) on [0, t_end]
            for m, v in enumerate(low):
                out[s0 + m] = min(out[s0 + m], Fraction(float(v)))
    for n, (i, j) in enumerate(cand):
        extra = known.get((int(i), int(j)))
        if extra is not None:
            out[n] = max(out[n], Fraction(extra))
    return out


# ----------------------------------------------------------------------------- line of sight
@dataclass(frozen=True)
class SightBound:
    """Rigorous lower bound ``radius`` of the distance, for all t >= 0, from every agent k to
    the segment p_i p_j of every sensing edge (i, j) with k != i, j, attained (as a bound) by
    ``edge`` and ``agent`` (internal numbers); None when there is no third agent."""

    radius: Fraction | None
    edge: tuple[int, int] | None
    agent: int | None


def _segment_distance_down(k: Point, i: Point, j: Point) -> Fraction:
    """Exact-rational lower bound of the distance from point k to the segment [i, j]."""
    d = [Fraction(j[c]) - Fraction(i[c]) for c in range(3)]
    w = [Fraction(k[c]) - Fraction(i[c]) for c in range(3)]
    dd = sum(x * x for x in d)
    lam = min(max(sum(a * b for a, b in zip(w, d)) / dd, Fraction(0)), Fraction(1))
    r = [w[c] - lam * d[c] for c in range(3)]
    return sqrt_down(sum(x * x for x in r))


def _segment_distance_float(k: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Float distance from points k to segments [i, j] (arrays (..., 3)); a screen only."""
    d = j - i
    w = k - i
    dd = np.maximum(np.sum(d * d, axis=-1), 1e-300)
    lam = np.clip(np.sum(w * d, axis=-1) / dd, 0.0, 1.0)
    return np.linalg.norm(w - lam[..., None] * d, axis=-1)


def line_of_sight(
    desired: Sequence[Point],
    edges: Sequence[tuple[int, int]],
    piece_lo: np.ndarray,
    piece_hi: np.ndarray,
    after: Sequence[Fraction],
    factor: Interval | None = None,
) -> SightBound:
    """Line of sight of every sensing edge (Assumption 3, occlusions), for all t >= 0.

    With p_a = R^T (s b_a + y_a) (module docstring), on a piece where y_a lies in a box of centre
    c_a and half-width norm r_a, the segment p_i p_j is within max(r_i, r_j) (Hausdorff) of the
    segment between the centres, so for every third agent k
        dist(p_k, [p_i, p_j]) >= dist(s b_k + c_k, [s b_i + c_i, s b_j + c_j]) - r_k - max(r_i, r_j)
    (exact rationals on the pieces a float screen puts within 1e-9 of the smallest value: the
    float evaluation of a point-segment distance errs by far less than 1e-9 of the coordinates),
    and for t >= t_end the same with the desired points and ``after`` (sup |y_a|, t >= t_end).
    Every third agent is checked against every sensing edge: O(E n K), fine at the route's size
    limit (VALIDATED_MAX_FOLLOWERS).  ``factor``: as in :func:`min_pair_distance` (the boxes of
    y / f on a piece, the piece bound multiplied by f, module docstring)."""
    A = len(desired)
    trip = [(i, j, k) for i, j in edges for k in range(A) if k not in (i, j)]
    if not trip:
        return SightBound(None, None, None)
    K = int(piece_lo.shape[0])
    best: tuple[Fraction, tuple[int, int], int] | None = None
    if K:
        Yb = _positions(piece_lo, piece_hi, factor)
        lo, hi = Yb.lo, Yb.hi
        base = np.array([[float(x) for x in p] for p in desired])
        cen = base[None] + 0.5 * (lo + hi)
        rad = 0.5 * np.linalg.norm(hi - lo, axis=-1)
        scale = float(np.abs(cen).max()) + float(rad.max()) + 1.0
    for i, j, k in trip:
        post = _segment_distance_down(desired[k], desired[i], desired[j])
        cand = [post - max(Fraction(after[i]), Fraction(after[j])) - Fraction(after[k])]
        if K:
            f = _segment_distance_float(cen[:, k], cen[:, i], cen[:, j])
            f = f - rad[:, k] - np.maximum(rad[:, i], rad[:, j])
            if factor is not None:  # the screen ranks the same scaled bounds as below
                f = f * np.where(f >= 0, factor.lo, factor.hi)
            for q in np.nonzero(f <= f.min() + 1e-9 * scale)[0]:
                piece = _piece_sight(desired, lo[q], hi[q], i, j, k)
                if factor is not None:
                    fq = Fraction(float(factor.lo[q] if piece >= 0 else factor.hi[q]))
                    piece = piece * fq
                cand.append(piece)
        lb = min(cand)
        if best is None or lb < best[0]:
            best = (lb, (i, j), k)
    assert best is not None
    return SightBound(best[0], best[1], best[2])


def _piece_sight(desired, lo: np.ndarray, hi: np.ndarray, i: int, j: int, k: int) -> Fraction:
    """Exact lower bound of dist(p_k, [p_i, p_j]) over one piece (boxes lo/hi of y per agent)."""
    from .lyapunov import sqrt_up

    def centre(a: int) -> tuple:
        return tuple(
            Fraction(desired[a][c]) + (Fraction(float(lo[a, c])) + Fraction(float(hi[a, c]))) / 2
            for c in range(3)
        )

    def radius(a: int) -> Fraction:
        h = [(Fraction(float(hi[a, c])) - Fraction(float(lo[a, c]))) / 2 for c in range(3)]
        return sqrt_up(sum(x * x for x in h))

    d = _segment_distance_down(centre(k), centre(i), centre(j))
    return d - radius(k) - max(radius(i), radius(j))
