"""What to do next after a certificate (issue #29 item 10): one line per thing the user can change.

The lines are advice in words, derived from which hypothesis failed or rests on weak evidence; they
never change a verdict.  A gain failure points to ``bearcert tune`` (the gain inequalities of
Section 4); a PE failure to the two conditions of Lemma 1 [lem:PE] (a second neighbour whose desired
bearing is not collinear, condition 2, or a rotation of the desired formation about an axis not
parallel to the bearing, condition 1); Assumption 3 on simulation only to the validated route.
"""

from __future__ import annotations

import shlex

from ..status import Status, Verdict
from .kinds import HypothesisKind


def spec_argument(command: str) -> str:
    """The spec argument of a recorded command line (``--example NAME`` or a path)."""
    try:
        words = shlex.split(command)
    except ValueError:
        words = command.split()
    if "--example" in words:
        k = words.index("--example")
        if k + 1 < len(words):
            return f"--example {words[k + 1]}"
    rest = [w for w in words[2:] if not w.startswith("-")]
    return shlex.quote(rest[0]) if rest else "SPEC.toml"


def next_steps(cert) -> tuple[str, ...]:
    """Advice for a :class:`~bearcert.certificate.certify.Certificate`, most useful first."""
    src = spec_argument(cert.command)
    out: list[str] = []
    gains = sorted(
        {h.agent for h in cert.hypotheses
         if h.status is Status.FAILS and h.kind is HypothesisKind.GAIN_CONDITION and h.agent is not None}
    )  # fmt: skip
    if gains:
        out.append(
            f"agent(s) {_ids(gains)}: gains outside kd > 1/m, kp < 4/m - 4/(kd^2 m^3) (Section 4); "
            f"`bearcert tune {src} -o tuned.toml` chooses admissible gains (maximising the exact "
            "local rate) and writes a spec to certify"
        )
    for h in cert.hypotheses:
        if h.status is Status.FAILS and h.kind is HypothesisKind.PE and h.agent is not None:
            out.append(_pe_advice(cert.spec, h.agent))
    if any(
        h.status is Status.FAILS and h.kind is HypothesisKind.COLLISION for h in cert.hypotheses
    ):
        out.append(
            "the simulated closed loop meets a collision or an occlusion (Assumption 3): start the "
            "followers closer to their desired positions, or spread the desired formation"
        )
    weak_a3 = [
        h for h in cert.hypotheses
        if h.status is Status.HOLDS and h.kind is HypothesisKind.COLLISION and not h.rigorous
        and not h.tool_check
    ]  # fmt: skip
    if weak_a3 and cert.verdict is Verdict.SUPPORTED:
        out.append(
            "Assumption 3 rests on the simulation for some followers: the validated route "
            "(`--routes validated`, on by default) proves it for all t for a rotating similarity "
            "motion (constant or sinusoidal scale, any translation); its note says why it did not "
            "apply here"
        )
    return tuple(out)


def _pe_advice(spec, agent: int) -> str:
    a = spec.agent(agent)
    nbrs = ", ".join(map(str, a.neighbors))
    if len(a.neighbors) == 1:
        j = a.neighbors[0]
        return (
            f"agent {agent}: its desired bearing g_{agent}{j}* is not persistently exciting "
            f"(Lemma 1): add a second neighbour whose desired bearing is not collinear with "
            f"g_{agent}{j}* (condition 2), or make the desired formation rotate about an axis not "
            f"parallel to g_{agent}{j}* (condition 1)"
        )
    return (
        f"agent {agent}: its desired bearings to {nbrs} are not persistently exciting (Lemma 1): "
        "choose neighbours whose desired bearings are not collinear with one another (condition "
        "2), or make the desired formation rotate about an axis not parallel to them (condition 1)"
    )


def _ids(ids: list[int]) -> str:
    return ", ".join(map(str, ids))
