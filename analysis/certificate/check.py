"""``bearcert check``: structure, gains and classical bearing rigidity of a spec."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..model.formation import Formation
from ..model.gains import GainCheck, check_gains
from ..model.graph import Structure
from ..model.rigidity import Rigidity, desired_rigidity, rigidity_note
from ..spec import Spec


@dataclass(frozen=True)
class CheckResult:
    spec: Spec
    structure: Structure
    gains: tuple[GainCheck, ...]
    rigidity: Rigidity | None
    rigidity_note: str | None = None  # why ``rigidity`` is None for a valid structure (size cap)

    @property
    def ok(self) -> bool:
        return self.structure.leader_follower and all(g.ok for g in self.gains)

    def failures(self) -> list[str]:
        out = [f"structure: {p}" for p in self.structure.problems]
        for g in self.gains:
            for cond in (g.kd_condition, g.kp_condition):
                if not cond.holds:
                    out.append(
                        f"agent {g.agent}: gain condition {cond.name} fails: {cond.text} is false "
                        f"(margin {float(cond.margin):.6g})"
                    )
        return out


def run_check(spec: Spec, model: Formation | None = None) -> CheckResult:
    """Structure (Definition 2), exact gain inequalities (Section 4) and bearing rigidity at t = 0."""
    model = model or Formation(spec)
    structure = model.structure
    # the exact decision depends only on (m, kp, kd): once per distinct triple
    memo: dict = {}
    checks: list[GainCheck] = []
    for a in model.followers:
        key = (a.m, a.kp, a.kd)
        if key not in memo:
            memo[key] = check_gains(a.id, a.m, a.kp, a.kd)  # type: ignore[arg-type]
        g = memo[key]
        checks.append(g if g.agent == a.id else dataclasses.replace(g, agent=a.id))
    gains = tuple(checks)
    rigidity = note = None
    if structure.leader_follower:
        note = rigidity_note(len(spec.agents))
        if note is None:
            traj = model.traj
            p0 = traj.positions(np.zeros(1))[0]
            rigidity = desired_rigidity(spec, {aid: p0[k] for k, aid in enumerate(traj.ids)})
    return CheckResult(spec, structure, gains, rigidity, note)
