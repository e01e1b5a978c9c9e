"""``bearcert rates``: per follower, Theorem 3 (as printed and tightened), cascade, exact local rate."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..model.formation import Formation
from ..model.gains import p_eigenvalues
from ..model.pe import closed_form_levels, default_window, pe_level, proven_level
from ..model.progress import bar
from ..model.rates import (
    CascadeEnvelope,
    LocalRate,
    Theorem3,
    best_tightened,
    cascade,
    cascade_envelopes,
    local_rate,
    theorem3_printed,
    theorem3_tightened,
)
from ..model.trajectory import DesiredTrajectory
from ..spec import Spec
from .pecert import FollowerPE, analyse_pe


@dataclass(frozen=True)
class FollowerRates:
    agent: int
    pe: FollowerPE
    printed: Theorem3 | None
    tightened: Theorem3 | None
    cascade_printed: float | None
    cascade_tightened: float | None
    local: LocalRate
    envelopes: tuple[CascadeEnvelope, ...] = ()


def window_candidates(traj: DesiredTrajectory, base: float) -> list[float]:
    scale = traj.period if traj.period is not None else base * 2
    grid = list(scale * np.geomspace(0.002, 2.0, traj.motion.window_grid_size()))
    if traj.horizon is not None:
        grid = [t for t in grid if t < traj.horizon]
    return sorted(set(grid + [base]))


def _candidate_level(traj: DesiredTrajectory, agent: int, window: float) -> float:
    """sigma-level of one candidate window of the tightened search (Theorem 3 with the best T).

    A candidate the quadrature cannot resolve (too short a window for the span: issue #23, a
    short horizon with the default grid) is left out of the search (level 0: never chosen), which
    is sound -- the tightened rate holds for any window with a positive level -- and is not a
    reason to leave the whole step undecided."""
    from ..errors import NumericResolutionError

    try:
        return pe_level(traj, agent, window).sigma_level
    except NumericResolutionError:
        return 0.0


class RatesAnalysis(NamedTuple):
    """The ``rates`` stage's result (issue #23, one stage contract): the window T (s) of the
    as-printed rates and one :class:`FollowerRates` per follower in spec order (a named tuple:
    ``T, rows = analyse_rates(...)`` reads the same fields)."""

    window: float
    followers: list[FollowerRates]


def analyse_rates(
    spec: Spec,
    window: float | None = None,
    *,
    with_sdp: bool = False,
    model: Formation | None = None,
) -> RatesAnalysis:
    """Theorem 3 (as printed, tightened), cascade (Proposition) and exact local rate per follower."""
    model = model or Formation(spec)
    traj = model.traj
    T, pes = analyse_pe(spec, window, with_sdp=with_sdp, traj=traj)
    base = T if window is not None else default_window(traj)
    rows = []
    own_p: dict[int, float] = {}
    own_t: dict[int, float] = {}
    candidates = window_candidates(traj, base)  # the same windows for every follower
    for r in bar(pes, "Theorem 3 rates"):
        a = model.by_id[r.agent]
        kp_i, kd_i = a.gains
        lam1, lam2 = p_eigenvalues(float(kd_i), a.m)
        mu = r.level.sigma_level
        printed = tightened = None
        if mu > 0 and r.gamma.paper > 0:
            printed = theorem3_printed(lam1, lam2, r.lambda_sigma, mu, T, r.gamma.paper, r.c.lemma)
            best = None
            if traj.rotation is not None:  # every candidate window in one batched eigvalsh
                mus = np.minimum(closed_form_levels(traj, r.agent, candidates), 1.0)
            else:
                mus = [_candidate_level(traj, r.agent, Tc) for Tc in candidates]
            best = best_tightened(
                lam1, lam2, r.lambda_sigma, mus, candidates, r.gamma.tight, r.c.tight
            )
            if best is not None and traj.rotation is None:
                # the window was chosen on quadrature levels: the rate is computed with the level
                # proven at that window when the proof holds (issue #16), else it stays numeric
                lvl = proven_level(traj, r.agent, best.window)
                if lvl.validated and lvl.sigma_level > 0:
                    best = theorem3_tightened(
                        lam1, lam2, r.lambda_sigma, lvl.sigma_level, best.window,
                        r.gamma.tight, r.c.tight,
                    )  # fmt: skip
            tightened = best
        own_p[r.agent] = printed.rate if printed else 0.0
        own_t[r.agent] = tightened.rate if tightened else 0.0
        rows.append((r, printed, tightened, local_rate(traj, r.agent, float(kp_i), float(kd_i))))
    st = model.structure
    nbrs = {a.id: a.neighbors for a in spec.agents}
    leader = st.leader if st.leader_follower else None
    cas_p = (
        cascade(list(st.order), nbrs, leader, own_p, tightened=False) if leader is not None else {}
    )
    cas_t = (
        cascade(list(st.order), nbrs, leader, own_t, tightened=True) if leader is not None else {}
    )
    envs: dict = {}
    if leader is not None and all(t is not None for _, _, t, _ in rows):
        from .pecert import initial_errors

        x0 = {e: float(np.linalg.norm(v)) for e, v in initial_errors(spec, traj).items()}
        own = {r.agent: (t.overshoot, t.rate) for r, _, t, _ in rows if t is not None}
        gains = {a.id: (float(a.gains[0]), float(a.gains[1])) for a in spec.followers}
        envs = cascade_envelopes(list(st.order), nbrs, leader, gains, own, x0)
    out = [
        FollowerRates(
            r.agent,
            r,
            p,
            t,
            cas_p.get(r.agent),
            cas_t.get(r.agent),
            loc,
            tuple(envs[(r.agent, j)] for j in r.neighbors) if envs else (),
        )
        for r, p, t, loc in rows
    ]
    return RatesAnalysis(T, out)
