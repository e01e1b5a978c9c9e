"""``bearcert simulate``: closed loop + unforced runs, estimator, decay, cross-check, figures."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.formation import Formation
from ..model.simulate import SimResult, measure_decay, simulate
from ..spec import Spec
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
) -> SimulationReport:
    """Closed-loop and unforced runs (eqs. [eq:double integrator], [eq:ui]) and the cross-check."""
    model = model or Formation(spec)
    if rows is None:
        _, rows = analyse_rates(spec, window, model=model)
    tf = tf if tf is not None else default_tf(rows)
    traj = model.traj
    closed = simulate(
        spec, tf, samples=samples, estimator=estimator, control_sign=control_sign, traj=traj
    )
    unforced = simulate(
        spec, tf, samples=samples, mode="unforced", control_sign=control_sign, traj=traj
    )
    checks = cross_check(rows, unforced, closed)
    final, rate = {}, {}
    if estimator:
        est_err = np.linalg.norm(closed.p_hat - closed.p, axis=-1)  # (K, n)
        for k, aid in enumerate(closed.ids):
            if spec.agent(aid).is_leader:
                continue
            final[aid] = float(est_err[-1, k])
            rate[aid] = measure_decay(closed.t, est_err[:, k]).rate
    return SimulationReport(spec, tf, rows, closed, unforced, checks, final, rate, traj)



def simulation_json(rep: SimulationReport) -> dict:
    return {
        "spec": rep.spec.name,
        "tf": rep.tf,
        "samples": int(rep.closed.t.size),
        "followers": [
            {
                "id": c.agent,
                "x0_norm": c.x0,
                "envelope_holds": c.envelope_ok,
                "max_error_over_tightened_envelope": c.worst_ratio,
                "measured_rate_unforced": c.measured_unforced,
                "measured_rate_closed_loop": c.measured_closed,
                "fit_window": list(c.fit_window) if c.fit_window else None,
                "measured_overshoot": c.measured_overshoot,
                "exact_local_rate": c.exact_local,
                "measured_vs_exact_relative_difference": c.local_agreement,
                "certified_rate": {
                    "as_printed": r.printed.rate if r.printed else None,
                    "tightened": r.tightened.rate if r.tightened else None,
                    "cascade": r.cascade_tightened,
                },
                "certified_over_measured": (r.tightened.rate / c.measured_unforced)
                if r.tightened and c.measured_unforced
                else None,
                "estimator_final_error": rep.estimator_final.get(c.agent),
                "estimator_rate": rep.estimator_rate.get(c.agent),
            }
            for r, c in zip(rep.rates, rep.checks)
        ],
    }


def simulation_text(rep: SimulationReport) -> str:
    def f(x):
        return f"{x:.4g}" if x is not None else "-"

    lines = [f"bearcert simulate: {rep.spec.name}   tf = {rep.tf:.4g} s", ""]
    lines.append(
        f"{'agent':>5} {'envelope':>9} {'max/env':>8} {'meas unf':>9} {'meas cl':>9} {'exact loc':>9} "
        f"{'rel diff':>8} {'certified':>10} {'cert/meas':>10} {'est. err':>9}"
    )
    for r, c in zip(rep.rates, rep.checks):
        cert = r.tightened.rate if r.tightened else None
        ratio = cert / c.measured_unforced if cert and c.measured_unforced else None
        lines.append(
            f"{c.agent:>5} {'holds' if c.envelope_ok else 'VIOLATED':>9} {f(c.worst_ratio):>8} {f(c.measured_unforced):>9} "
            f"{f(c.measured_closed):>9} {f(c.exact_local):>9} {f(c.local_agreement):>8} {f(cert):>10} {f(ratio):>10} "
            f"{f(rep.estimator_final.get(c.agent)):>9}"
        )
    lines.append("")
    lines.append(
        "envelope: the tightened and as-printed Theorem 3 envelopes checked at every sample of the unforced run"
    )
    lines.append(
        "meas unf / meas cl: tail-fitted rates of the unforced run and of the real cascade"
    )
    return "\n".join(lines)
