"""Cross-check of the certified bounds against simulation (the soundness alarm).

Per follower i, on the *unforced* run (every neighbor on its desired trajectory, the system
Theorem 3 is applied to): ||x~_ij(t)|| <= overshoot * ||x~_i(0)|| * exp(-rate * t) at every sample,
for both the as-printed and the tightened certificate.  A violation raises
:class:`CrossCheckError`: it is a bug in bearcert or an erratum in the paper, never noise
(the comparison allows only the integration tolerance).

Also reported: the measured asymptotic rate (unforced) against the exact local rate, and the
measured rate of the real cascade (closed loop) against the certified cascade rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import CrossCheckError
from ..model.simulate import SimResult, measure_decay
from ..tolerances import ENVELOPE_RTOL
from .ratecert import FollowerRates


@dataclass(frozen=True)
class FollowerCheck:
    agent: int
    x0: float
    envelope_ok: bool
    worst_ratio: float  # max_t ||x(t)|| / envelope(t) for the tightened envelope (<= 1 when sound)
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


def envelope(t: np.ndarray, overshoot: float, rate: float, x0: float) -> np.ndarray:
    return overshoot * x0 * np.exp(-rate * t)


def cross_check(
    rows: list[FollowerRates],
    unforced: SimResult,
    closed: SimResult | None,
    *,
    raise_on_violation: bool = True,
) -> list[FollowerCheck]:
    out = []
    violations = []
    for r in rows:
        errs = np.stack([unforced.edge_error(r.agent, j) for j in r.pe.neighbors], axis=1).max(
            axis=1
        )
        x0 = float(errs[0])
        ok, worst = True, 0.0
        for cert in (r.printed, r.tightened):
            if cert is None or x0 == 0:
                continue
            env = envelope(unforced.t, cert.overshoot, cert.rate, x0)
            ratio = float(np.max(errs / env))
            if cert is r.tightened:
                worst = ratio
            if np.any(errs > env * (1 + ENVELOPE_RTOL) + 1e-12):
                ok = False
                k = int(np.argmax(errs - env))
                violations.append(
                    f"agent {r.agent}: ||x~(t)|| = {errs[k]:.6g} > {cert.variant} envelope {env[k]:.6g} at t = {unforced.t[k]:.4g}"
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
        raise CrossCheckError(
            "certified envelope violated in simulation (a bug or an erratum): "
            + "; ".join(violations)
        )
    return out
