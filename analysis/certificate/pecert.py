"""``bearcert pe``: per follower, mu and its window, Lemma 1's condition, gamma and c."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ..model.bounds import CBound, Gamma, _pencil, c_bound, gamma_bound
from ..model.geometry import proj
from ..model.pe import (
    Lemma1,
    PELevel,
    default_window,
    lemma1,
    proven_level,
    similarity_window_map,
)
from ..model.progress import bar
from ..model.sdp import SDPResult
from ..model.sdp_batch import c_sdp_batch, pe_sdp_batch
from ..model.trajectory import DesiredTrajectory, initial_states
from ..spec import Spec


@dataclass(frozen=True)
class FollowerPE:
    agent: int
    neighbors: tuple[int, ...]
    m: int
    level: PELevel
    lemma1: Lemma1
    lambda_sigma: float  # sup ||Sigma_i(t)||
    x0_norm: float
    gamma: Gamma
    c: CBound
    sdp: SDPResult | None


def initial_errors(spec: Spec, traj: DesiredTrajectory) -> dict[tuple[int, int], np.ndarray]:
    """x~_ij(0) = (p~_ij(0), v~_ij(0)) for every edge; missing initial states default to the desired ones."""
    t0 = np.zeros(1)
    p_star, v_star = traj.positions(t0)[0], traj.velocities(t0)[0]
    p, v = initial_states(spec, traj)
    ii = np.array([traj.index[e.i] for e in traj.edges], dtype=int)
    jj = np.array([traj.index[e.j] for e in traj.edges], dtype=int)
    dp = (p[jj] - p[ii]) - (p_star[jj] - p_star[ii])
    dv = (v[jj] - v[ii]) - (v_star[jj] - v_star[ii])
    x = np.concatenate([dp, dv], axis=1)
    return {(e.i, e.j): x[k] for k, e in enumerate(traj.edges)}


def window_averages_by_quadrature(
    traj: DesiredTrajectory, agent: int, window: float, starts: np.ndarray, n: int = 2001
) -> np.ndarray:
    """Independent window averages by composite Simpson quadrature (for the SDP / cross-checks),
    over this follower's own edges only."""
    edges = traj.edges_of(agent)
    taus = starts[:, None] + np.linspace(0.0, window, n)[None, :]
    F = proj(traj.bearings(taus.ravel(), edges)).sum(axis=1).reshape(len(starts), n, 3, 3)
    w = np.ones(n)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return np.einsum("k,sknm->snm", w * (window / (n - 1) / 3.0), F) / window


def sdp_starts(traj: DesiredTrajectory, T: float) -> np.ndarray:
    """The 12 window starts of the SDP cross-check (one period, or the horizon minus T)."""
    span = traj.sample_span() if traj.horizon is None else max(traj.horizon - T, 0.0)
    return np.linspace(0.0, span, 12, endpoint=traj.horizon is not None)


@lru_cache(maxsize=4096)
def _c_bound_cached(kp: Fraction, kd: Fraction, m: int) -> CBound:
    return c_bound(0, kp, kd, m)


def _c_problem(kp: Fraction, kd: Fraction, m: int):
    Q0, W0 = _pencil(kp, kd, m, 0 * kp)
    Qm, Wm = _pencil(kp, kd, m, kp * 0 + m)
    return [np.array(Q0, float), np.array(Qm, float)], [np.array(W0, float), np.array(Wm, float)]


class PEAnalysis(NamedTuple):
    """The ``pe`` stage's result (issue #23, one stage contract): the window T (s) the levels are
    for, and one :class:`FollowerPE` per follower in spec order.  A named tuple, so ``T, rows =
    analyse_pe(...)`` reads the same fields."""

    window: float
    followers: list[FollowerPE]


def analyse_pe(
    spec: Spec,
    window: float | None = None,
    *,
    with_sdp: bool = True,
    traj: DesiredTrajectory | None = None,
) -> PEAnalysis:
    """Per follower: PE level, Lemma 1, lambda_Sigma, gamma, c and (``with_sdp``) the SDP
    cross-checks, batched over followers (:mod:`bearcert.model.sdp_batch`).  Every per-follower
    step touches only that follower's edges; c depends only on (kp, kd, m) and is computed once
    per distinct triple."""
    traj = traj or DesiredTrajectory(spec)
    T = window if window is not None else default_window(traj)
    x0 = initial_errors(spec, traj)
    followers = [a for a in spec.agents if not a.is_leader]
    similarity = traj.rotation is not None  # closed forms: the spectrum is rotation invariant
    starts = sdp_starts(traj, T) if with_sdp else None
    wmap = similarity_window_map(traj, T, starts) if (starts is not None and similarity) else None
    parts = []
    averages = []
    for a in bar(followers, "PE levels"):
        edges = traj.edges_of(a.id)
        # an expression motion's level is proven first (within its budget), so that every later
        # use (Theorem 3, the hypothesis, the tables) reads the same, proven number (issue #16)
        level = proven_level(traj, a.id, T, edges)
        if similarity:
            s0 = proj(traj.bearings(np.zeros(1), edges)[0]).sum(axis=0)
            lam_sigma = max(
                1.0, float(np.linalg.eigvalsh(s0)[-1])
            )  # spectrum constant under rotation
        else:
            s0 = None
            lam_sigma = float(max(1, a.m))  # ||sum pi|| <= m: a rigorous bound
        x0n = max(float(np.linalg.norm(x0[(a.id, j)])) for j in a.neighbors)
        gam = gamma_bound(
            a.id,
            float(a.gains[0]),
            float(a.gains[1]),
            a.m,
            x0n,
            [traj.distance_range(e) for e in edges],
        )
        cb = dataclasses.replace(_c_bound_cached(a.kp, a.kd, a.m), agent=a.id)  # type: ignore[arg-type]
        if starts is not None:  # with_sdp
            if wmap is not None:
                averages.append((wmap @ s0.reshape(9)).reshape(len(starts), 3, 3))
            else:
                averages.append(window_averages_by_quadrature(traj, a.id, T, starts))
        parts.append((a, level, lam_sigma, x0n, gam, cb))
    sdps: list[SDPResult | None] = [None] * len(parts)
    if with_sdp and parts:
        sdps = list(pe_sdp_batch(averages))
        keys = sorted({(*a.gains, a.m) for a, *_ in parts})
        cres = dict(zip(keys, c_sdp_batch([_c_problem(*k) for k in keys])))
        for k, (a, level, lam_sigma, x0n, gam, cb) in enumerate(parts):
            cs = cres[(*a.gains, a.m)]
            cb = CBound(
                cb.agent,
                cb.lemma,
                cb.tight,
                cb.exact_check,
                cs.value if cs.certified else None,
                cs.status,
            )
            parts[k] = (a, level, lam_sigma, x0n, gam, cb)
    out = [
        FollowerPE(
            a.id, a.neighbors, a.m, level, lemma1(traj, a.id, T), lam_sigma, x0n, gam, cb, sdp
        )
        for (a, level, lam_sigma, x0n, gam, cb), sdp in zip(parts, sdps)
    ]
    return PEAnalysis(T, out)
