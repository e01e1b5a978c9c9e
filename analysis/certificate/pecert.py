"""``bearcert pe``: per follower, mu and its window, Lemma 1's condition, gamma and c."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.bounds import CBound, Gamma, _pencil, c_bound, gamma_bound
from ..model.geometry import proj
from ..model.pe import Lemma1, PELevel, default_window, lemma1, pe_level
from ..model.sdp import SDPResult, c_sdp, pe_sdp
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
    p_star = traj.positions(np.zeros(1))[0]
    v_star = traj.velocities(np.zeros(1))[0]
    p, v = initial_states(spec, traj)
    out = {}
    for e in traj.edges:
        i, j = traj.index[e.i], traj.index[e.j]
        out[(e.i, e.j)] = np.concatenate(
            [(p[j] - p[i]) - (p_star[j] - p_star[i]), (v[j] - v[i]) - (v_star[j] - v_star[i])]
        )
    return out


def window_averages_by_quadrature(
    traj: DesiredTrajectory, agent: int, window: float, starts: np.ndarray, n: int = 2001
) -> np.ndarray:
    """Independent window averages by composite Simpson quadrature (for the SDP / cross-checks)."""
    edges = [e for e in traj.edges if e.i == agent]
    taus = starts[:, None] + np.linspace(0.0, window, n)[None, :]
    F = proj(traj.bearings(taus.ravel(), edges)).sum(axis=1).reshape(len(starts), n, 3, 3)
    w = np.ones(n)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return np.einsum("k,sknm->snm", w * (window / (n - 1) / 3.0), F) / window


def analyse_pe(
    spec: Spec,
    window: float | None = None,
    *,
    with_sdp: bool = True,
    traj: DesiredTrajectory | None = None,
) -> tuple[float, list[FollowerPE]]:
    traj = traj or DesiredTrajectory(spec)
    T = window if window is not None else default_window(traj)
    x0 = initial_errors(spec, traj)
    out = []
    for a in spec.followers:
        edges = [e for e in traj.edges if e.i == a.id]
        level = pe_level(traj, a.id, T)
        if traj.kind == "similarity":
            s0 = proj(traj.bearings(np.zeros(1), edges)[0]).sum(axis=0)
            lam_sigma = max(
                1.0, float(np.linalg.eigvalsh(s0)[-1])
            )  # spectrum constant under rotation
        else:
            lam_sigma = float(max(1, a.m))  # ||sum pi|| <= m: a rigorous bound
        x0n = max(float(np.linalg.norm(x0[(a.id, j)])) for j in a.neighbors)
        gam = gamma_bound(
            a.id, float(a.kp), float(a.kd), a.m, x0n, [traj.distance_range(e) for e in edges]
        )
        cb = c_bound(a.id, a.kp, a.kd, a.m)  # type: ignore[arg-type]
        sdp = None
        if with_sdp:
            span = traj.sample_span() if traj.horizon is None else max(traj.horizon - T, 0.0)
            starts = np.linspace(0.0, span, 12, endpoint=traj.horizon is not None)
            sdp = pe_sdp(window_averages_by_quadrature(traj, a.id, T, starts))
            Q0, W0 = _pencil(a.kp, a.kd, a.m, 0 * a.kp)
            Qm, Wm = _pencil(a.kp, a.kd, a.m, a.kp * 0 + a.m)
            cs = c_sdp(
                [np.array(Q0, float), np.array(Qm, float)],
                [np.array(W0, float), np.array(Wm, float)],
            )
            cb = CBound(
                cb.agent,
                cb.lemma,
                cb.tight,
                cb.exact_check,
                cs.value if cs.certified else None,
                cs.status,
            )
        out.append(
            FollowerPE(
                a.id, a.neighbors, a.m, level, lemma1(traj, a.id, T), lam_sigma, x0n, gam, cb, sdp
            )
        )
    return T, out
