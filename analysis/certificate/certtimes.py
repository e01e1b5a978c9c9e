"""The time to converge of a :class:`~bearcert.certificate.certify.Certificate`, in the one shape
``rates`` and ``simulate`` use (:class:`~bearcert.certificate.times.ConvergenceTimes`; issue #29
item 9: ``time_to_converge`` had one shape in ``certify`` and another in ``rates``/``simulate``).

Certified times come from the validated route where it succeeded (unconditional, every edge of a
follower below 1% / 0.1% of its initial error for all later t), else from the cascade envelope of
Theorem 3 + the Proposition (conditional on hypothesis H); ``certified_from`` says which.  Simulated
times come from the certificate's cross-check run (simulation evidence).
"""

from __future__ import annotations

from .times import ConvergenceTimes, cascade_times, convergence_times, simulated_times

VALIDATED_FROM = "validated route (unconditional: for all t >= 0 on the real closed loop)"
CASCADE_FROM = (
    "cascade envelope (Theorem 3 + Proposition), conditional on hypothesis H (the validated "
    "route did not certify this spec)"
)


def certificate_times(cert) -> ConvergenceTimes | None:
    """Certified and simulated times to converge of ``cert``; None without follower rows (the
    structure or the gains failed before any rate was computed)."""
    if not cert.agents:
        return None
    agents = [a.id for a in cert.agents]
    v = cert.validated
    if v is not None and v.ok:
        certified = {fid: dict(f.time_to_converge) for fid, f in v.followers.items()}
        source = VALIDATED_FROM
    else:
        rows = list(cert.rates)
        traj = getattr(cert.sim, "traj", None)
        certified = cascade_times(cert.spec, rows, traj) if rows else {}
        source = CASCADE_FROM
    closed = getattr(cert.sim, "closed", None)
    simulated = simulated_times(closed, cert.spec.followers) if closed is not None else None
    tf = float(closed.t[-1]) if closed is not None else None
    return convergence_times(certified, simulated, agents, source, tf)
