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


def _frac(x) -> dict:
    return {"exact": str(x), "value": float(x)}


def check_json(res: CheckResult) -> dict:
    s = res.structure
    return {
        "spec": res.spec.name,
        "ok": res.ok,
        "failures": res.failures(),
        "structure": {
            "leader_follower": s.leader_follower,
            "minimal": s.minimal,
            "leader_first_follower": s.lff,
            "leader": s.leader,
            "order": list(s.order),
            "problems": list(s.problems),
        },
        "agents": [
            {
                "id": g.agent,
                "neighbors": list(res.spec.agent(g.agent).neighbors),
                "m": g.m,
                "kp": _frac(g.kp),
                "kd": _frac(g.kd),
                "conditions": [
                    {
                        "name": c.name,
                        "holds": c.holds,
                        "lhs": _frac(c.lhs),
                        "rhs": _frac(c.rhs),
                        "margin": _frac(c.margin),
                    }
                    for c in (g.kd_condition, g.kp_condition)
                ],
            }
            for g in res.gains
        ],
        "bearing_rigidity": None
        if res.rigidity is None
        else {
            "infinitesimally_rigid": res.rigidity.rigid,
            "rank": res.rigidity.rank,
            "required_rank": res.rigidity.required,
            "rank_tolerance": res.rigidity.tolerance,
            "note": "classical rigidity is not required: bearing PE replaces it (the paper's point)",
        },
    }


def check_text(res: CheckResult) -> str:
    s = res.structure
    lines = [f"bearcert check: {res.spec.name}", ""]
    kind = "leader-follower" if s.leader_follower else "NOT leader-follower"
    extra = [w for w, f in (("minimal", s.minimal), ("leader-first-follower", s.lff)) if f]
    lines.append(f"structure   {kind}" + (f" ({', '.join(extra)})" if extra else ""))
    if s.order:
        lines.append(
            f"order       {' '.join(map(str, s.order))}  (leader first; N_i among earlier agents)"
        )
    for p in s.problems:
        lines.append(f"  problem   {p}")
    lines.append("")
    lines.append(
        f"{'agent':>5}  {'N_i':<12} {'m':>2}  {'kd > 1/m':<22} {'kp < 4/m - 4/(kd^2 m^3)':<30}"
    )
    for g in res.gains:
        nb = ",".join(map(str, res.spec.agent(g.agent).neighbors))
        kd_c, kp_c = g.kd_condition, g.kp_condition
        kd_s = f"{'ok ' if kd_c.holds else 'NO '}margin {float(kd_c.margin):.4g}"
        kp_s = f"{'ok ' if kp_c.holds else 'NO '}{float(kp_c.lhs):.4g} < {float(kp_c.rhs):.6g}"
        lines.append(f"{g.agent:>5}  {nb:<12} {g.m:>2}  {kd_s:<22} {kp_s:<30}")
    lines.append("")
    if res.rigidity is not None:
        r = res.rigidity
        word = "infinitesimally bearing rigid" if r.rigid else "not bearing rigid"
        lines.append(
            f"rigidity    {word} at t = 0 (rank {r.rank}, rigid needs 3n-4 = {r.required})"
        )
        if not r.rigid:
            lines.append(
                "            (not needed: bearing PE of the desired motion replaces rigidity)"
            )
    lines.append("")
    lines.append(
        "result      " + ("all structure and gain conditions hold" if res.ok else "FAILED")
    )
    for f in res.failures():
        lines.append(f"  - {f}")
    return "\n".join(lines)
