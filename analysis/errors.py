"""Exceptions with structure: every user-facing error names the field and what was wrong."""

from __future__ import annotations


class BearcertError(Exception):
    """Base class of every error bearcert raises on purpose."""


class SpecError(BearcertError, ValueError):
    """A formation spec (or a command-line value) is invalid.

    Parameters
    ----------
    field : str
        Where the problem is, e.g. ``agent[3].kd`` or ``motion.rotation.axis``.
    problem : str
        What is wrong, e.g. ``must be > 0, got -1``.
    """

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class BearingUndefinedError(BearcertError):
    """Two agents that are joined by an edge are at the same point (a bearing is undefined)."""

    def __init__(self, i: int, j: int, t: float, what: str = "desired") -> None:
        self.i, self.j, self.t, self.what = i, j, t, what
        super().__init__(
            f"{what} bearing g_{i}{j} is undefined at t = {t:.6g}: agents {i} and {j} coincide"
        )


class CannotProveError(BearcertError):
    """A rigorous step did not find a certificate: not a bug and not a failed hypothesis.

    The one "could not prove" error of bearcert (issue #23): every path where a certificate is
    searched for and not found (a local Lyapunov certificate, a cap, a rate snap, an enclosure that
    does not reach its region, a work budget reached) raises this, and the caller maps it to a
    named reason (the route is not applied, the step is INCONCLUSIVE or numeric evidence stands).
    Any other exception raised inside a proof is a bug and must propagate.

    Parameters
    ----------
    step : str
        The step that could not be proven, e.g. ``local certificate`` or ``enclosure``.
    detail : str
        Why, in one short phrase.
    agent : int or None
        The follower concerned (spec id), when there is one.
    budget_reached : bool
        True when the step stopped because its work budget ran out (it might succeed with more).
    """

    def __init__(
        self, step: str, detail: str, agent: int | None = None, *, budget_reached: bool = False
    ) -> None:
        self.step, self.detail, self.agent = step, detail, agent
        self.budget_reached = budget_reached
        who = f"agent {agent}: " if agent is not None else ""
        super().__init__(f"{who}{step}: {detail}")


class SimulationBudgetError(BearcertError):
    """The integration needed more right-hand-side evaluations than the budget (a stiff or
    pathological formation): the cross-check could not be run."""


class CollisionError(BearcertError):
    """Assumption 3 violated during a simulation."""

    def __init__(self, i: int, j: int, t: float, d: float) -> None:
        self.i, self.j, self.t, self.d = i, j, t, d
        super().__init__(
            f"Assumption 3 violated: agents {i} and {j} meet at t = {t:.4g} s (distance {d:.2g}); "
            "the bearing g_" + f"{i}{j} is undefined and the run was stopped"
        )


class CrossCheckError(BearcertError):
    """A simulated error exceeded a certified envelope."""


class NumericResolutionError(BearcertError):
    """A float step next to an exactly decided quantity cannot represent or resolve it (an exact
    margin below floating-point resolution, a constant that overflows a float, a float input where
    the exact value was needed).  Not a bug and not a failed hypothesis: the verdict is
    INCONCLUSIVE with ``step`` named.

    Parameters
    ----------
    step : str
        The quantity that could not be computed, e.g. ``lambda_min(M_i)`` or ``c_i (Lemma A2)``.
    detail : str
        Why, in one short phrase (``below floating-point resolution (~1e-400)``).
    agent : int or None
        The follower concerned, when there is one.
    """

    def __init__(self, step: str, detail: str, agent: int | None = None) -> None:
        self.step, self.detail, self.agent = step, detail, agent
        who = f"agent {agent}: " if agent is not None else ""
        super().__init__(f"{who}{step}: {detail}")


class EnvelopeViolationError(CrossCheckError):
    """A simulated error exceeded a certified envelope by more than the simulation's own numerical
    error.  ``str()`` is one short line (the count and the worst case); ``violations`` holds every
    case (agent, variant, t, error, envelope, allowed slack) for the JSON and the report."""

    def __init__(self, summary: str, violations: tuple = ()) -> None:
        self.violations = tuple(violations)
        super().__init__(summary)
