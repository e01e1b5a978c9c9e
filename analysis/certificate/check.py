"""``bearcert check``: structure, gains and classical bearing rigidity of a spec."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.formation import Formation
from ..model.gains import GainCheck, check_gains
from ..model.graph import Structure
from ..model.rigidity import Rigidity, desired_rigidity
from ..spec import Spec


@dataclass(frozen=True)
class CheckResult:
    spec: Spec
    structure: Structure
    gains: tuple[GainCheck, ...]
    rigidity: Rigidity | None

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
    gains = tuple(check_gains(a.id, a.m, a.kp, a.kd) for a in spec.followers)  # type: ignore[arg-type]
    rigidity = None
    if structure.leader_follower:
        traj = model.traj
        p0 = traj.positions(np.zeros(1))[0]
        rigidity = desired_rigidity(spec, {aid: p0[k] for k, aid in enumerate(traj.ids)})
    return CheckResult(spec, structure, gains, rigidity)
