"""The cross-check simulation stage of ``bearcert certify``: Assumption 3 along the simulated run
(simulation evidence), the check of the certified envelopes (a check of the tool, never a
hypothesis), and the default length of the run."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..model.formation import Formation
from ..status import Evidence, Status
from .results import Hypothesis, HypothesisKind

if TYPE_CHECKING:
    from .simcert import SimulationReport


def simulation_group(
    model: Formation, rows, tf: float, window, collision_proven: set[int], envelope_tf=None
):
    """The cross-check simulation: Assumption 3 along the run (evidence) and the envelope check
    (the unforced run lasts ``envelope_tf`` s, the closed loop ``tf`` s; simcert.crosscheck_horizons)."""
    from ..errors import CollisionError, CrossCheckError, SimulationBudgetError
    from .simcert import run_simulation

    hyps: list[Hypothesis] = []
    sim = None
    try:
        sim = run_simulation(
            model.spec, tf, window, rows=rows, samples=1501, estimator=False, model=model,
            envelope_tf=envelope_tf,
        )  # fmt: skip
        closed = sim.closed
        if getattr(closed, "diverged", False) or float(closed.t[-1]) < tf * (1 - 1e-9):
            t_end = float(closed.t[-1])
            grew = bool(getattr(closed, "diverged", False))
            hyps.append(
                Hypothesis(
                    "convergence of the closed loop along the simulated run",
                    None,
                    Status.FAILS if grew else Status.UNDECIDED,
                    Evidence.SIMULATION,
                    "simulation",
                    (
                        f"the closed-loop error diverges: the run stopped at t = {t_end:.4g} s"
                        if grew
                        else f"the run stopped at t = {t_end:.4g} s before its horizon {tf:g} s"
                    )
                    + "; a truncated run supports no 'no collision' claim",
                    kind=HypothesisKind.SIMULATED_CONVERGENCE,
                )
            )
            return hyps, sim
        hyps.append(_assumption3_simulated(model, tf, collision_proven, closed))
        for c in sim.checks:
            hyps.append(
                Hypothesis(
                    "simulated unforced error under the certified envelope",
                    c.agent,
                    Status.HOLDS if c.envelope_ok else Status.UNDECIDED,
                    Evidence.SIMULATION,
                    f"simulation cross-check (unforced run, {float(sim.unforced.t[-1]):.4g} s)",
                    f"max ||x~||/envelope = {c.worst_ratio:.4g}",
                    tool_check=True,
                    kind=HypothesisKind.CROSS_CHECK,
                )
            )
    except CollisionError as exc:
        hyps.append(
            Hypothesis(
                "Assumption 3, collisions (simulated; occlusions not checked)",
                None,
                Status.FAILS,
                Evidence.SIMULATION,
                "simulation",
                str(exc),
                kind=HypothesisKind.COLLISION,
            )
        )
    except SimulationBudgetError as exc:
        hyps.append(
            Hypothesis(
                "simulation cross-check",
                None,
                Status.UNDECIDED,
                Evidence.SIMULATION,
                "simulation",
                str(exc),
                tool_check=True,
                kind=HypothesisKind.CROSS_CHECK,
            )
        )
    except CrossCheckError as exc:
        hyps.append(
            Hypothesis(
                "simulated error under the certified envelope",
                None,
                Status.UNDECIDED,
                Evidence.SIMULATION,
                "simulation cross-check",
                f"CROSS-CHECK FAILED, a bug or an erratum: {exc}",
                tool_check=True,
                kind=HypothesisKind.CROSS_CHECK,
            )
        )
    return hyps, sim


def _assumption3_simulated(model: Formation, tf: float, proven: set[int], closed) -> Hypothesis:
    """Assumption 3 along the simulated run (issue #29 item 11): it is a hypothesis, and so in
    ``rests_on``, for every follower whose Assumption 3 is not proven for all t (by the validated
    route, agent 0 = the whole formation, or by the Lyapunov bound); a check of the tool only when
    every follower's is proven."""
    followers = [a.id for a in model.spec.followers]
    unproven = [] if 0 in proven else [i for i in followers if i not in proven]
    whom = (
        "every follower's is proven for all t"
        if not unproven
        else "the only evidence for agent(s) " + ", ".join(map(str, unproven))
    )
    closest = getattr(closed, "closest", None)
    return Hypothesis(
        "Assumption 3, collisions along the simulated run (occlusions not checked)",
        None,
        Status.HOLDS,
        Evidence.SIMULATION,
        f"simulation only ({tf:g} s, edges checked between samples)",
        "no edge shorter than 1% of its desired length"
        + (f"; {closest.describe()}" if closest is not None else "")
        + f"; {whom}",
        tool_check=not unproven,
        kind=HypothesisKind.COLLISION,
    )


NOTE_MAX_AGENTS = 10  # followers named in a not-converged note (the rest are counted)


def not_converged(sim: SimulationReport | None, tf: float, rows=()) -> list[str]:
    """Followers whose closed-loop error is still above 1% of E_i (times.py: the largest initial
    edge error of the agent and its ancestors) at the end of the cross-check run (issue #15), with
    advice that matches the evidence (issue #29 item 3): a longer --tf only where the run is too
    short to tell (:mod:`.convergence`)."""
    from .convergence import Convergence, classify_row, suggested_tf
    from .times import reference_levels

    closed = getattr(sim, "closed", None)
    if closed is None:
        return []
    nbrs: dict[int, list[int]] = {}
    for i, j in closed.edges:
        nbrs.setdefault(i, []).append(j)
    level = reference_levels(
        {(i, j): float(closed.edge_error(i, j)[0]) for i, j in closed.edges}, nbrs
    )
    worst: dict[int, float] = {}
    for i, j in closed.edges:  # relative to E_i, as every time to converge (times.py, #29.2)
        err = closed.edge_error(i, j)
        if level[i] > 0 and err[-1] > 0.01 * level[i]:
            worst[i] = max(float(err[-1] / level[i]), worst.get(i, 0.0))
    if not worst:
        return []
    fitted = {c.agent: c.measured_closed for c in sim.checks} if sim is not None else {}
    calls = {r.agent: classify_row(r, worst[r.agent], tf, fitted.get(r.agent))
             for r in rows if r.agent in worst}  # fmt: skip
    stuck = {a: c for a, c in calls.items() if c.call is Convergence.NOT_CONVERGING}
    slow = {a: r for a, r in worst.items() if a not in stuck}
    out = [
        f"agent {a} does not converge (error at t = {tf:g} s {100 * worst[a]:.3g}% of E_i): "
        f"{'; '.join(c.evidence)}; a longer --tf will not change this"
        for a, c in sorted(stuck.items())[:NOTE_MAX_AGENTS]
    ]
    if len(stuck) > NOTE_MAX_AGENTS:
        out.append(f"... and {len(stuck) - NOTE_MAX_AGENTS} more followers that do not converge")
    if slow:
        # at most NOTE_MAX_AGENTS named, the furthest from converged first (issue #29 item 12: one
        # note listed all 19,999 followers of a 20,000-agent formation)
        named = sorted(slow.items(), key=lambda kv: (-kv[1], kv[0]))[:NOTE_MAX_AGENTS]
        who = ", ".join(f"agent {i} at {100 * r:.3g}%" for i, r in sorted(named))
        if len(slow) > len(named):
            who += f" ({len(named)} furthest of the {len(slow)} followers above 1%)"
        local = [r.local.rate for r in rows if r.agent in slow]
        tf_next = suggested_tf(min(local)) if local else None
        tf_next = tf_next if tf_next is not None and tf_next > tf else min(1e5, 4 * tf)
        out.append(
            f"not converged by t = {tf:g} s (end of the cross-check run): {who} of E_i (the "
            "largest initial edge error of the agent and its ancestors); run with a longer --tf "
            f"(e.g. --tf {tf_next:g}) to tell whether it decays"
        )
    return out
