"""Does a simulated closed loop converge?  "Not converging" only from evidence that supports it.

Issue #29 item 3: a tail fit on a short run is not evidence that an error does not decay (a
hexagon with kp = 1.8, kd = 1.5 levels off by t = 10 s and converges by t = 300 s).  Per follower
whose simulated edge error has not decayed, this module says which of two things holds:

* ``NOT_CONVERGING`` -- supported by at least one of: the bearings of the desired formation are not
  persistently exciting (Definition 1: the PE level's upper bound is <= 0, Lemma 1 fails), the
  exact local rate (the linearisation of the closed loop about the desired formation) is not
  positive, or the run lasted at least :data:`LONG_RUN_TIME_CONSTANTS` time constants of the exact
  local rate and the error still did not decay (simulation evidence for this initial condition);
* ``NOT_YET`` -- none of these: the run is too short to tell; the advice is a ``--tf`` of
  :data:`LONG_RUN_TIME_CONSTANTS` time constants.

Everything here is evidence about one simulated run and its linearisation, not a proof; no verdict
of :func:`bearcert.certify` depends on it (it only words the notes and ``simulate``'s exit code).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

LONG_RUN_TIME_CONSTANTS = 10.0  # a run of 10 / (exact local rate) is long enough to judge
LOCAL_RATE_ZERO = 1e-9  # 1/s: an exact local rate below this is "no decaying mode" (float zero)
TAIL = 0.1  # the last tenth of the run
LEVELLED_OFF = 0.5  # tail error above half the initial one: not decayed
TF_MAX = 1e5  # s: the largest --tf the CLI accepts


class Convergence(StrEnum):
    """What a simulated run says about one follower's closed-loop error."""

    DECAYED = "decayed"
    NOT_YET = "not yet converged"
    NOT_CONVERGING = "not converging"


@dataclass(frozen=True)
class ConvergenceCall:
    """One follower's call, its evidence in words and what to do next.

    ``ratio`` is the largest edge error over the last tenth of the run over the initial one;
    ``fitted_rate`` the tail-fitted rate of the simulated closed loop (1/s, simulation evidence).
    """

    agent: int
    call: Convergence
    ratio: float
    fitted_rate: float | None
    evidence: tuple[str, ...]
    advice: str

    def describe(self, tf: float) -> str:
        """One line: the call, the numbers and the evidence."""
        head = (
            f"agent {self.agent}: its closed-loop error at t = {tf:g} s is {self.ratio:.3g} x its "
            f"initial value (tail-fitted rate {_g(self.fitted_rate)} 1/s)"
        )
        if self.call is Convergence.NOT_CONVERGING:
            return f"{head}; not converging: {'; '.join(self.evidence)}"
        return f"{head}; {self.advice}"


def suggested_tf(local_rate: float | None) -> float | None:
    """:data:`LONG_RUN_TIME_CONSTANTS` time constants of the exact local rate, rounded up to two
    significant digits (None without a positive rate)."""
    if local_rate is None or local_rate <= LOCAL_RATE_ZERO:
        return None
    tf = LONG_RUN_TIME_CONSTANTS / local_rate
    if tf >= TF_MAX:
        return TF_MAX
    digits = 10 ** max(0, math.floor(math.log10(tf)) - 1)
    return float(min(TF_MAX, math.ceil(tf / digits) * digits))


def levelled_off(err: np.ndarray, t: np.ndarray, fitted_rate: float | None) -> float | None:
    """The tail ratio (largest error over the last tenth of the run / initial error) when the error
    ``err`` (K,) sampled at ``t`` (K,) has not decayed -- the ratio is above one half, or the
    tail-fitted rate is not positive -- else None (also for a zero initial error: item 2 of issue
    #29 defines the measure for that case)."""
    x0 = float(err[0])
    if not x0 > 0.0:
        return None
    ratio = float(np.max(err[t >= (1.0 - TAIL) * float(t[-1])])) / x0
    if ratio <= LEVELLED_OFF and (fitted_rate is None or fitted_rate > 0):
        return None
    return ratio


def classify(
    agent: int,
    ratio: float,
    tf: float,
    *,
    pe_upper: float | None,
    local_rate: float | None,
    fitted_rate: float | None,
    lemma1: str = "",
) -> ConvergenceCall:
    """NOT_CONVERGING or NOT_YET for a follower whose error is still ``ratio`` x its initial value
    at the end of a run of ``tf`` s (see the module docstring for the evidence used)."""
    evidence = []
    if pe_upper is not None and pe_upper <= 0:
        why = f"; {lemma1}" if lemma1 else ""
        evidence.append(f"its desired bearings are not PE (mu <= {pe_upper:.3g}{why})")
    if local_rate is not None and local_rate <= LOCAL_RATE_ZERO:
        evidence.append(
            f"its exact local rate is {_g(local_rate)} 1/s: the linearised loop has a mode that "
            "does not decay"
        )
    elif (
        local_rate is not None
        and tf * local_rate >= LONG_RUN_TIME_CONSTANTS
        and (ratio > LEVELLED_OFF or (fitted_rate is not None and fitted_rate <= 0))
    ):
        evidence.append(
            f"the run lasted {tf * local_rate:.3g} time constants of its exact local rate "
            f"{local_rate:.4g} 1/s and the error did not decay (simulation evidence, this "
            "initial condition)"
        )
    if evidence:
        return ConvergenceCall(
            agent, Convergence.NOT_CONVERGING, ratio, fitted_rate, tuple(evidence),
            "a longer --tf will not change this",
        )  # fmt: skip
    tf_next = suggested_tf(local_rate)
    if tf_next is not None and tf_next <= tf:
        tf_next = min(TF_MAX, 4 * tf)
    advice = (
        f"the run is too short to tell (exact local rate {local_rate:.4g} 1/s): run with "
        f"--tf {tf_next:g} ({tf_next * local_rate:.3g} time constants) to tell whether it decays"
        if tf_next is not None and local_rate is not None
        else "the run is too short to tell: run with a longer --tf"
    )
    return ConvergenceCall(agent, Convergence.NOT_YET, ratio, fitted_rate, (), advice)


def classify_row(r, ratio: float, tf: float, fitted_rate: float | None) -> ConvergenceCall:
    """:func:`classify` for a :class:`~bearcert.certificate.ratecert.FollowerRates` row."""
    return classify(
        r.agent, ratio, tf,
        pe_upper=r.pe.level.upper if r.pe.level.refuted else None, local_rate=r.local.rate, fitted_rate=fitted_rate,
        lemma1=r.pe.lemma1.describe(),
    )  # fmt: skip


def convergence_calls(rows: Sequence, closed, fitted: dict[int, float | None]) -> dict:
    """Per follower of ``rows`` (:class:`~bearcert.certificate.ratecert.FollowerRates`), the call
    from the closed-loop run ``closed`` (a SimResult); ``fitted`` maps a follower to its
    tail-fitted closed-loop rate.  Followers whose error decayed are left out."""
    out: dict[int, ConvergenceCall] = {}
    t = np.asarray(closed.t)
    for r in rows:
        cols = [k for k, (i, _j) in enumerate(closed.edges) if i == r.agent]
        if not cols:
            continue
        err = np.asarray(closed.edge_errors[:, cols]).max(axis=1)
        ratio = levelled_off(err, t, fitted.get(r.agent))
        if ratio is not None:
            out[r.agent] = classify_row(r, ratio, float(t[-1]), fitted.get(r.agent))
    return out


def report_calls(rep) -> dict:
    """The calls of a :class:`~bearcert.certificate.simcert.SimulationReport`."""
    return convergence_calls(rep.rates, rep.closed, {c.agent: c.measured_closed for c in rep.checks})


def _g(x: float | None) -> str:
    if x is None:
        return "-"
    return "0" if x == 0 else f"{x:.4g}"
