"""Cross-check of the certified bounds against simulation (the soundness alarm).

Per follower i, on the *unforced* run (every neighbor on its desired trajectory, the system
Theorem 3 is applied to): ||x~_ij(t)|| <= overshoot * ||x~_i(0)|| * exp(-rate * t) at every sample,
for both the as-printed and the tightened certificate, up to the simulation's own numerical
error: the comparison is against envelope (1 + ENVELOPE_RTOL) + SIM_ERROR_FLOOR ||x~_i(0)|| +
sqrt(6) SIM_GLOBAL_ERROR_FACTOR (rtol * state scale + atol), the last term the integrator's global
error bound from its tolerances (a follower that starts on its desired state, ||x~(0)|| = 1e-16,
has an envelope of 1e-16 and a simulated error at the integrator's tolerance level, 1e-9: that is
not a violation).  A violation beyond that raises :class:`EnvelopeViolationError` (a
:class:`CrossCheckError`) with a one-line message and every case in ``violations``: it is a bug
in bearcert or an erratum in the paper, never noise.

Also reported: the measured asymptotic rate (unforced) against the exact local rate, and the
measured rate of the real cascade (closed loop) against the certified cascade rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import EnvelopeViolationError
from ..model.simulate import SimResult, measure_decay
from ..tolerances import (
    ENVELOPE_RTOL,
    SIM_ATOL,
    SIM_ERROR_FLOOR,
    SIM_GLOBAL_ERROR_FACTOR,
    SIM_RTOL,
)
from .ratecert import FollowerRates


@dataclass(frozen=True)
class FollowerCheck:
    agent: int
    x0: float
    envelope_ok: bool
    worst_ratio: (
        float  # max_t ||x(t)|| / (envelope(t) + numerical slack), tightened (<= 1 when sound)
    )
    measured_unforced: float | None
    measured_closed: float | None
    fit_window: tuple[float, float] | None
    measured_overshoot: float
    exact_local: float
    cascade_tightened: float | None
    cascade_envelope_ratio: float | None = (
        None  # max_t ||x~(t)|| / conditional cascade envelope (closed loop)
    )

    @property
    def local_agreement(self) -> float | None:
        if self.measured_unforced is None or self.exact_local <= 0:
            return None
        return abs(self.measured_unforced - self.exact_local) / self.exact_local


@dataclass(frozen=True)
class Violation:
    """One sample where the simulated error exceeds a certified envelope plus the allowed slack."""

    agent: int
    variant: str  # "as_printed" | "tightened"
    t: float
    error: float  # ||x~(t)|| simulated
    envelope: float  # the certified envelope at t
    allowed: float  # envelope + slack (numerical error bound of the run)
    samples: int  # how many samples of this agent/variant exceed ``allowed``

    def describe(self) -> str:
        return (
            f"agent {self.agent}: ||x~(t)|| = {self.error:.6g} > {self.variant} envelope "
            f"{self.envelope:.6g} (allowed {self.allowed:.3g}) at t = {self.t:.4g}"
        )

    def as_dict(self) -> dict:
        return {
            "agent": self.agent,
            "variant": self.variant,
            "t": self.t,
            "error": self.error,
            "envelope": self.envelope,
            "allowed": self.allowed,
            "samples": self.samples,
        }


def envelope(t: np.ndarray, overshoot: float, rate: float, x0: float) -> np.ndarray:
    return overshoot * x0 * np.exp(-rate * t)


def numerical_error_bound(
    sim: SimResult, agent: int, rtol: float | None = None, atol: float | None = None
) -> np.ndarray:
    """Bound on the integrator's global error in ||x~_ij(t)|| of ``agent`` at each sample
    (tolerances.py SIM_GLOBAL_ERROR_FACTOR): sqrt(6) F (rtol * scale(t) + atol), scale(t) = the
    largest |component| of p_i and v_i over [0, t] (the error up to t was made there).  In the
    unforced run the neighbor is the exact desired state, so only agent i's 6 integrated
    components carry error."""
    rtol = rtol if rtol is not None else float(getattr(sim, "rtol", SIM_RTOL))
    atol = atol if atol is not None else float(getattr(sim, "atol", SIM_ATOL))
    k = sim.index_of(agent)
    if sim.agent_scale is not None:  # kept by every run, with or without stored states
        per_t = sim.agent_scale[:, k]
    else:
        assert sim.p is not None and sim.v is not None  # a run without agent_scale keeps states
        per_t = np.maximum(np.abs(sim.p[:, k]).max(axis=-1), np.abs(sim.v[:, k]).max(axis=-1))
    scale = np.maximum.accumulate(per_t)
    return np.sqrt(6.0) * SIM_GLOBAL_ERROR_FACTOR * (rtol * scale + atol)


def summarize(violations: list[Violation]) -> str:
    """One short line: how many agents/cases, and the worst (largest error/allowed) case."""
    worst = max(violations, key=lambda v: v.error / v.allowed if v.allowed > 0 else np.inf)
    agents = sorted({v.agent for v in violations})
    return (
        f"certified envelope violated in simulation (a bug or an erratum): "
        f"{len(violations)} case(s), {len(agents)} agent(s); worst: {worst.describe()}"
    )


def cross_check(
    rows: list[FollowerRates],
    unforced: SimResult,
    closed: SimResult | None,
    *,
    raise_on_violation: bool = True,
    rtol: float | None = None,
    atol: float | None = None,
) -> list[FollowerCheck]:
    """Per follower: the envelope check (raises :class:`EnvelopeViolationError` unless
    ``raise_on_violation`` is False), the measured rates and the cascade-envelope ratio.
    ``rtol``/``atol``: the tolerances the unforced run was integrated with (default: the run's
    own ``rtol``/``atol`` attributes if it has them, else SIM_RTOL/SIM_ATOL)."""
    out = []
    violations: list[Violation] = []
    for r in rows:
        errs = np.stack([unforced.edge_error(r.agent, j) for j in r.pe.neighbors], axis=1).max(
            axis=1
        )
        x0 = float(errs[0])
        ok, worst = True, 0.0
        slack = SIM_ERROR_FLOOR * x0 + numerical_error_bound(unforced, r.agent, rtol, atol)
        for cert in (r.printed, r.tightened):
            if cert is None or x0 == 0:
                continue
            env = envelope(unforced.t, cert.overshoot, cert.rate, x0)
            allowed = env * (1 + ENVELOPE_RTOL) + slack
            ratio = float(np.max(errs / allowed)) if cert is r.tightened else 0.0
            if cert is r.tightened:
                worst = ratio
            bad = errs > allowed
            if np.any(bad):
                ok = False
                k = int(np.argmax(errs / allowed))
                violations.append(
                    Violation(
                        r.agent,
                        cert.variant,
                        float(unforced.t[k]),
                        float(errs[k]),
                        float(env[k]),
                        float(allowed[k]),
                        int(np.count_nonzero(bad)),
                    )
                )
        du = measure_decay(unforced.t, errs)
        dc = None
        cas_ratio = None
        if closed is not None:
            ce = np.stack([closed.edge_error(r.agent, j) for j in r.pe.neighbors], axis=1).max(
                axis=1
            )
            dc = measure_decay(closed.t, ce)
            if r.envelopes:
                cas_ratio = max(
                    float(np.max(closed.edge_error(*e.edge) / e(closed.t))) for e in r.envelopes
                )
        out.append(
            FollowerCheck(
                r.agent,
                x0,
                ok,
                worst,
                du.rate,
                dc.rate if dc else None,
                du.window,
                du.overshoot,
                r.local.rate,
                r.cascade_tightened,
                cas_ratio,
            )
        )
    if violations and raise_on_violation:
        raise EnvelopeViolationError(summarize(violations), tuple(violations))
    return out
