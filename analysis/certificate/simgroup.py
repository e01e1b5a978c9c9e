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
        hyps.append(
            Hypothesis(
                "Assumption 3 (no collision or occlusion) along the simulated run",
                None,
                Status.HOLDS,
                Evidence.SIMULATION,
                f"simulation only ({tf:g} s, edges checked between samples)",
                "no edge shorter than 1% of its desired length"
                + (f"; {closed.closest.describe()}" if getattr(closed, "closest", None) else ""),
                tool_check=bool(collision_proven),
                kind=HypothesisKind.COLLISION,
            )
        )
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
                "Assumption 3 (no collision or occlusion)",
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


def not_converged(sim: SimulationReport | None, tf: float) -> list[str]:
    """Followers whose closed-loop error is still above 1% of E_i (times.py) at the end of the
    cross-check run (issue #15): said next to the verdict, with the --tf that would show more."""
    closed = getattr(sim, "closed", None)
    if closed is None:
        return []
    from .times import reference_levels

    nbrs: dict[int, list[int]] = {}
    for i, j in closed.edges:
        nbrs.setdefault(i, []).append(j)
    level = reference_levels(
        {(i, j): float(closed.edge_error(i, j)[0]) for i, j in closed.edges}, nbrs
    )
    slow = []
    for i, j in closed.edges:  # relative to E_i, as every time to converge (times.py, #29.2)
        err = closed.edge_error(i, j)
        if level[i] > 0 and err[-1] > 0.01 * level[i]:
            slow.append((i, float(err[-1] / level[i])))
    if not slow:
        return []
    worst: dict[int, float] = {}
    for i, r in slow:
        worst[i] = max(r, worst.get(i, 0.0))
    who = ", ".join(f"agent {i} at {100 * r:.3g}%" for i, r in sorted(worst.items()))
    return [
        f"not converged by t = {tf:g} s (end of the cross-check run): {who} of E_i (the largest "
        f"initial edge error of the agent and its ancestors); "
        f"run with a longer --tf (e.g. --tf {min(1e5, 4 * tf):g}) to see the decay"
    ]
