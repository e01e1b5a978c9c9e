"""``bearcert simulate``: closed loop + unforced runs, estimator, decay, cross-check, figures."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..model.formation import Formation
from ..model.simulate import Meeting, SimResult, measure_decay, simulate
from ..spec import Spec
from ..tolerances import SIM_STORE_STATES_MAX_AGENTS
from .crosscheck import FollowerCheck, cross_check
from .ratecert import FollowerRates, analyse_rates


@dataclass(frozen=True)
class SimulationReport:
    spec: Spec
    tf: float
    rates: list[FollowerRates]
    closed: SimResult
    unforced: SimResult
    checks: list[FollowerCheck]
    estimator_final: dict[int, float]
    estimator_rate: dict[int, float | None]
    traj: object = None  # the model's DesiredTrajectory (figures reuse it)
    unforced_meeting: Meeting | None = None  # when the unforced run stopped at one (not A3)

    @property
    def notes(self) -> list[str]:
        """Lines to print with the report (the unforced run's meeting, when there is one)."""
        if self.unforced_meeting is None:
            return []
        return [
            f"{self.unforced_meeting.describe()}; the envelope cross-check covers "
            f"t <= {self.unforced.t[-1]:.4g} s only"
        ]


#: s: the unforced run of certify's cross-check (the Theorem 3 envelope check) by default, and the
#: shortest default closed-loop run (the horizon certify used before the validated route)
ENVELOPE_TF = 30.0
#: s: the longest default closed-loop cross-check run
AUTO_TF_MAX = 300.0


def crosscheck_horizons(validated: Any, tf: float | None) -> tuple[float, float]:
    """(closed-loop horizon, unforced horizon) of certify's cross-check (issue #27).

    * The unforced run checks the Theorem 3 envelopes overshoot ||x~_i(0)|| exp(-rate t) of
      Lemma 2's decoupled systems; their certified rates are orders of magnitude below the
      simulated ones, so the comparison is decided on the transient: ENVELOPE_TF (30 s).
    * The closed loop gives Assumption 3 along the run, the measured rates and the simulated times
      to converge that the report sets against the validated route's certified times: it runs to
      1.2 x the longest certified time to 0.1% (in [ENVELOPE_TF, AUTO_TF_MAX]) so that a certified
      time can be contradicted by the run.

    An explicit ``tf`` is the horizon of both runs (the user asked for it)."""
    if tf is not None:
        return float(tf), float(tf)
    ok = validated is not None and getattr(validated, "ok", False)
    times = [f.time_to_converge.get("0.001") for f in (validated.followers.values() if ok else ())]
    longest = max((t for t in times if t is not None), default=0.0)
    closed = float(min(AUTO_TF_MAX, max(ENVELOPE_TF, 1.2 * longest)))
    return closed, min(closed, ENVELOPE_TF)


def default_tf(rows: list[FollowerRates]) -> float:
    """10 time constants of the slowest exact local rate, clamped to [30, 300] s."""
    rates = [r.local.rate for r in rows if r.local.rate > 0]
    return float(min(300.0, max(30.0, 10.0 / min(rates)))) if rates else 30.0


def run_simulation(
    spec: Spec,
    tf: float | None = None,
    window: float | None = None,
    *,
    rows: list[FollowerRates] | None = None,
    samples: int = 3001,
    control_sign: float = 1.0,
    estimator: bool = True,
    model: Formation | None = None,
    envelope_tf: float | None = None,
) -> SimulationReport:
    """Closed-loop and unforced runs (eqs. [eq:double integrator], [eq:ui]) and the cross-check.

    ``tf``: the closed loop's horizon; ``envelope_tf``: the unforced run's (default ``tf``), on
    the same sample grid (spacing tf / (samples - 1), at most 0.1 s)."""
    model = model or Formation(spec)
    if rows is None:
        _, rows = analyse_rates(spec, window, model=model)
    tf = tf if tf is not None else default_tf(rows)
    tf_u = tf if envelope_tf is None else min(float(envelope_tf), tf)
    samples = max(samples, int(10 * tf) + 1)  # simulate's own floor, applied here for the grid
    samples_u = samples if tf_u == tf else int(round((samples - 1) * tf_u / tf)) + 1
    traj = model.traj
    # the closed loop's states are kept only up to a size where a 3-D figure of them is readable;
    # the estimator errors and edge errors are recorded either way (issue #17: memory)
    closed = simulate(
        spec,
        tf,
        samples=samples,
        estimator=estimator,
        control_sign=control_sign,
        traj=traj,
        store_states=len(spec.agents) <= SIM_STORE_STATES_MAX_AGENTS,
    )
    # the unforced run (Theorem 3's systems) stops at a meeting instead of failing Assumption 3:
    # only the closed loop speaks to Assumption 3.  The cross-check needs only the edge errors and
    # SimResult.agent_scale, so the unforced run keeps no (K, n, 3) states (issue #17: memory).
    unforced = simulate(
        spec,
        tf_u,
        samples=samples_u,
        mode="unforced",
        control_sign=control_sign,
        traj=traj,
        on_collision="stop",
        store_states=False,
    )
    checks = cross_check(rows, unforced, closed)
    final, rate = {}, {}
    if estimator:
        est_err = closed.estimator_error  # ||p^_i - p_i|| (K, n), recorded during the run
        assert est_err is not None  # recorded when the run has the estimator
        leader = spec.leader.id
        for k, aid in enumerate(closed.ids):
            if aid == leader:
                continue
            final[aid] = float(est_err[-1, k])
            rate[aid] = measure_decay(closed.t, est_err[:, k]).rate
    return SimulationReport(
        spec, tf, rows, closed, unforced, checks, final, rate, traj, unforced.meeting
    )
