"""Result types of ``bearcert certify`` (issue #23: typed identities, no display text parsed).

A :class:`Hypothesis` carries a :class:`HypothesisKind` (what it is, a closed set) next to its
display ``name`` (the paper's words, which may be reworded freely); a :class:`RestsOn` entry
carries its :class:`RestsOnKind` and a :class:`RestsOnStatus` instead of a prefixed id.  Decisions
read the kinds and statuses, never the text.  This module is imported by every stage of
``certificate/`` that builds hypotheses (certify, validated, sweep): it imports none of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .. import __version__
from ..spec import Spec
from ..status import Evidence, Status, Verdict
from .check import CheckResult
from .kinds import HypothesisKind, RestsOnKind, RestsOnStatus

__all__ = [
    "CascadeEnvelopeRow",
    "Certificate",
    "FollowerRow",
    "Hypothesis",
    "HypothesisKind",
    "RateRow",
    "RestsOn",
    "RestsOnKind",
    "RestsOnStatus",
]

if TYPE_CHECKING:
    from .ratecert import FollowerRates
    from .simcert import SimulationReport
    from .validated import ValidatedCertificate, ValidatedFollower


@dataclass(frozen=True)
class Hypothesis:
    """One hypothesis of the theorems, checked for one spec.

    Parameters
    ----------
    name : str
        The hypothesis in the paper's words, with its label (e.g. "Assumption 3").
    agent : int or None
        The follower it concerns (None: the whole formation).
    status : Status
        holds / fails / undecided (a string is converted; an unknown one raises ValueError).
    evidence : Evidence
        How it was established; only exact, closed form and validated numerics are rigorous.
    how : str
        The method in words (e.g. "exact (rational arithmetic)").
    detail : str
        Numbers behind the status (short; long details go to the JSON and the report).
    margin : float or None
        Distance to the threshold where there is one.
    tool_check : bool
        True for a check of the tool (the simulation cross-check), which is not a hypothesis of the
        theorems and never lowers the verdict to SUPPORTED.
    kind : HypothesisKind
        What the hypothesis is (keyword-only, required): the identity decisions read.
    """

    name: str
    agent: int | None
    status: Status
    evidence: Evidence
    how: str
    detail: str
    margin: float | None = None
    tool_check: bool = False
    kind: HypothesisKind = field(kw_only=True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))
        object.__setattr__(self, "evidence", Evidence(self.evidence))
        object.__setattr__(self, "kind", HypothesisKind(self.kind))

    @property
    def rigorous(self) -> bool:
        return self.evidence.rigorous


@dataclass(frozen=True)
class RestsOn:
    """A claim or check the verdict depends on that is not proven (``rests_on`` in the JSON).

    Parameters
    ----------
    kind : RestsOnKind
        A hypothesis of this certificate or a claim of proofs_check.
    id : str
        The claim id (``cascade.hypothesis_H``) or the hypothesis's display name; no prefix.
    status : RestsOnStatus
        Its status (a string is converted; an unknown one raises ValueError).
    evidence : str
        The evidence label(s) (display text).
    detail : str
        How it was checked, or the claim's summary (display text).
    agent : int or None
        The follower a hypothesis concerns (None: the formation, or a claim).
    """

    kind: RestsOnKind
    id: str
    status: RestsOnStatus
    evidence: str
    detail: str
    agent: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", RestsOnKind(self.kind))
        object.__setattr__(self, "status", RestsOnStatus(self.status))

    @property
    def label(self) -> str:
        """Display label: ``claim: <id>`` or ``hypothesis: <name> (agent i)``."""
        who = f" (agent {self.agent})" if self.agent is not None else ""
        return f"{self.kind.value}: {self.id}{who}"


@dataclass(frozen=True)
class RateRow:
    """Rates of ||x~_ij|| (1/s) of one follower by every route."""

    as_printed: float | None
    tightened: float | None
    cascade: float | None
    cascade_as_printed: float | None
    exact_local: float | None
    measured: float | None
    measured_fit_window: tuple[float, float] | None
    validated: float | None = None


@dataclass(frozen=True)
class CascadeEnvelopeRow:
    rate: float
    constant: float
    status: str
    max_simulated_ratio: float | None


@dataclass(frozen=True)
class FollowerRow:
    """One follower's numbers in a certificate (PE level, bounds, rates, envelopes)."""

    id: int
    neighbors: tuple[int, ...]
    m: int
    mu: float
    window: float
    gamma_paper: float
    gamma_tight: float
    c_lemma: float
    c_tight: float
    rate: RateRow
    overshoot_as_printed: float | None
    overshoot_tightened: float | None
    tightened_window: float | None
    cascade_envelope: CascadeEnvelopeRow | None
    validated: ValidatedFollower | None = None  # when the validated route succeeded


@dataclass(frozen=True, repr=False)  # a short repr: bearcert.output.notebook (issue #29 item 9)
class Certificate:
    """The result of :func:`certify`: verdict, reasons, every hypothesis and the numbers.

    Attributes
    ----------
    verdict : Verdict
        CERTIFIED / SUPPORTED / NOT_CERTIFIED / INCONCLUSIVE; ``exit_code`` is the CLI's status.
    reasons : tuple of str
        Why the verdict is not CERTIFIED (one short line each).
    hypotheses : tuple of Hypothesis
        Every hypothesis checked, with status and evidence.
    rests_on : tuple of RestsOn
        Every claim or check the verdict depends on that is not proven (empty only when all are).
    agents : tuple of FollowerRow
        Per-follower numbers, in topological order.
    """

    spec: Spec
    verdict: Verdict
    reasons: tuple[str, ...]
    hypotheses: tuple[Hypothesis, ...]
    agents: tuple[FollowerRow, ...]
    check: CheckResult
    rests_on: tuple[RestsOn, ...] = ()
    window: float | None = None
    sim: SimulationReport | None = None
    rates: tuple[FollowerRates, ...] = ()
    validated: ValidatedCertificate | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    command: str = "bearcert certify"

    @property
    def exit_code(self) -> int:
        return self.verdict.exit_code

    @property
    def assumptions(self) -> list[dict[str, Any]]:
        return [
            {
                "name": h.name,
                "kind": h.kind.value,
                "agent": h.agent,
                "status": h.status.value,
                "evidence": h.evidence.value,
                "checked_by": h.how,
                "detail": h.detail,
            }
            for h in self.hypotheses
        ]

    @property
    def next_steps(self) -> tuple[str, ...]:
        """What to do next, in words (issue #29 item 10; :func:`.advice.next_steps`)."""
        from .advice import next_steps

        return next_steps(self)

    def reproduction(self, command: str | None = None) -> str:
        """The command line and version that reproduce this certificate (for reports)."""
        return (
            f"`{command or self.command}` with bearcert {__version__}, "
            f"spec sha256 {self.spec.source_sha256[:16]}"
        )
