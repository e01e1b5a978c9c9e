"""The closed sets that identify a certificate's entries (issue #23): what a hypothesis is, what a
``rests_on`` entry is and its status.  No imports from certificate/: every module of the layer
(results, verdict, advice, validated, sweep) may import it."""

from __future__ import annotations

from enum import StrEnum


class HypothesisKind(StrEnum):
    """What a :class:`Hypothesis` is (its identity; the ``name`` is display text only).

    Several hypotheses may share a kind (Assumption 3 is established in closed form for followers
    of the leader, by the validated route, or along the simulated run)."""

    STRUCTURE = "structure"  # Definition 2 / Assumption 2
    GAIN_CONDITION = "gain condition"  # Section 4: kd > 1/m, kp < 4/m - 4/(kd^2 m^3)
    NUMERIC_STEP = "numeric step"  # a float step of Theorem 3 that could not be resolved
    PERIODICITY = "periodicity"  # Assumption 1 "for all t" via one declared period
    BOUNDED_MOTION = "bounded motion"  # Assumption 1: sup ||v*||, sup ||u*||
    BEARINGS_DEFINED = "bearings defined"  # Assumption 1: p_ij* != 0
    SANITY = "sanity"  # computed quantities that cannot be what they are (Assumption 1)
    PE = "bearing PE"  # Definition 1
    GAMMA = "gamma"  # Lemma A1
    THEOREM3_CONDITION2 = "theorem 3 condition 2"  # Lemma A2
    COLLISION = "collision"  # Assumption 3, collisions (every pair of agents)
    OCCLUSION = "occlusion"  # Assumption 3, line of sight of the sensing edges (validated route)
    CONVERGENCE = "convergence"  # Theorem 2 without hypothesis H (validated route)
    SIMULATED_CONVERGENCE = "simulated convergence"  # the cross-check run reached its horizon
    CROSS_CHECK = "cross-check"  # simulation vs certified envelopes (a check of the tool)


class RestsOnKind(StrEnum):
    """Whether a :class:`RestsOn` entry is a hypothesis of this certificate or a claim of
    proofs_check (``bearcert proofs``)."""

    HYPOTHESIS = "hypothesis"
    CLAIM = "claim"


class RestsOnStatus(StrEnum):
    """Status of a :class:`RestsOn` entry: a hypothesis's :class:`~bearcert.status.Status` or a
    claim's effective status (proofs_check.core.STATUSES)."""

    HOLDS = "holds"
    FAILS = "fails"
    UNDECIDED = "undecided"
    PROVEN = "proven"
    PROVEN_BY_ARGUMENT = "proven-by-argument"
    REFUTED = "refuted"
    NUMERIC = "numeric"
    ERROR = "error"  # a claim whose check raised (recomputed statuses only)
