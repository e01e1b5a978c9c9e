"""JSON documents of every command (``check``, ``pe``, ``rates``, ``simulate``, ``certify``).

Each document is an object that starts with ``schema_version`` and ``bearcert_version``
(:func:`document`); the typed results are turned into JSON by one serializer (:func:`jsonable`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..certificate.check import CheckResult
    from ..certificate.pecert import FollowerPE
    from ..certificate.ratecert import FollowerRates
    from ..certificate.simcert import SimulationReport
    from ..model.rates import Theorem3
    from ..spec import Spec

import dataclasses
from enum import Enum
from fractions import Fraction
from typing import Any

from .. import __version__

#: 3 (issue #29.1): certify's per-follower rows once (``followers``; the ``agents`` copy is gone) and
#: their times to converge once, in ``time_to_converge.followers`` (by ``id``)
SCHEMA_VERSION = 3


def jsonable(obj: Any) -> Any:
    """Frozen dataclasses, enums, fractions, tuples and numpy scalars to plain JSON values."""
    if isinstance(obj, Enum):
        return obj.value
    if isinstance(obj, Fraction):
        return float(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalar
        return obj.item()
    return obj


def document(kind: str, body: dict) -> dict:
    """A JSON document of one command: versions first, then ``kind`` and the body."""
    return {
        "schema_version": SCHEMA_VERSION,
        "bearcert_version": __version__,
        "kind": kind,
        **body,
    }


def check_json(res: CheckResult) -> dict:
    s = res.structure
    return document(
        "check",
        {
            "bearing_rigidity_note": getattr(res, "rigidity_note", None),
            "spec": res.spec.name,
            "ok": res.ok,
            "failures": res.failures(),
            "structure": {
                "leader_follower": s.leader_follower,
                "minimal": s.minimal,
                "leader_first_follower": s.lff,
                "leader": s.leader,
                "order": list(s.order),
                "problems": list(s.problems),
            },
            "agents": [
                {
                    "id": g.agent,
                    "neighbors": list(res.spec.agent(g.agent).neighbors),
                    "m": g.m,
                    "kp": _frac(g.kp),
                    "kd": _frac(g.kd),
                    "conditions": [
                        {
                            "name": c.name,
                            "holds": c.holds,
                            "lhs": _frac(c.lhs),
                            "rhs": _frac(c.rhs),
                            "margin": _frac(c.margin),
                        }
                        for c in (g.kd_condition, g.kp_condition)
                    ],
                }
                for g in res.gains
            ],
            "bearing_rigidity": None
            if res.rigidity is None
            else {
                "infinitesimally_rigid": res.rigidity.rigid,
                "rank": res.rigidity.rank,
                "required_rank": res.rigidity.required,
                "rank_tolerance": res.rigidity.tolerance,
                "note": "classical rigidity is not required: bearing PE replaces it (the paper's point)",
            },
        },
    )


def _frac(x) -> dict:
    return {"exact": str(x), "value": float(x)}


def pe_json(spec: Spec, T: float, rows: list[FollowerPE]) -> dict:
    return document(
        "pe",
        {
            "spec": spec.name,
            "window": T,
            "followers": [
                {
                    "id": r.agent,
                    "neighbors": list(r.neighbors),
                    "m": r.m,
                    "mu": r.level.lower,
                    "mu_attained": r.level.upper,
                    "pe": r.level.pe,
                    "sigma_level": r.level.sigma_level,
                    "method": r.level.method,
                    "coverage": r.level.coverage,
                    "guard_band": r.level.guard,
                    "lemma1": {
                        "pe_directions": list(r.lemma1.pe_directions),
                        "pair": list(r.lemma1.best_pair) if r.lemma1.best_pair else None,
                        "epsilon": r.lemma1.epsilon,
                        "text": r.lemma1.describe(),
                    },
                    "lambda_sigma": r.lambda_sigma,
                    "x0_norm": r.x0_norm,
                    "gamma": {
                        "paper": r.gamma.paper,
                        "tight": r.gamma.tight,
                        "lambda_M": r.gamma.lambda_M,
                        "lambda_min_M": r.gamma.lambda_min_M,
                        "alpha2_paper": r.gamma.alpha2_paper,
                        "alpha2_tight": r.gamma.alpha2_tight,
                    },
                    "c": {
                        "lemma": r.c.lemma,
                        "tight": r.c.tight,
                        "tight_exact_check": r.c.exact_check,
                        "sdp": r.c.sdp,
                        "sdp_status": r.c.sdp_status,
                    },
                    "sdp": None
                    if r.sdp is None
                    else {
                        "mu": r.sdp.value,
                        "status": r.sdp.status,
                        "recheck": r.sdp.recheck,
                        "certified": r.sdp.certified,
                        "detail": r.sdp.detail,
                    },
                }
                for r in rows
            ],
        },
    )


def _t3(x: Theorem3 | None) -> dict | None:
    if x is None:
        return None
    return {
        "window": x.window,
        "rho": x.rho,
        "sigma": x.sigma,
        "rate": x.rate,
        "b": x.b,
        "overshoot": x.overshoot,
    }


_TIME_DEFINITION = (
    "seconds after which every edge error ||x~_ij(t)|| of the follower stays below the fraction "
    "of E_i, the largest initial edge error ||x~_kl(0)|| of the follower and its ancestors "
    "(0 when E_i = 0: the follower starts on the desired motion)"
)


def times_json(t, on_desired: dict | None = None) -> dict | None:
    """A :class:`bearcert.certificate.times.ConvergenceTimes` (seconds; null: not certified, or
    not reached by tf), followers slowest first; ``on_desired``: see :func:`_times_row`."""
    if t is None:
        return None
    return {
        "fractions": {"0.01": "1%", "0.001": "0.1%"},
        "definition": _TIME_DEFINITION,
        "certified_from": t.certified_from,
        "tf": t.tf,
        "formation": {"certified": t.formation_certified, "simulated": t.formation_simulated},
        "followers": [_times_row(f, on_desired) for f in t.followers],
    }


def _times_row(f, on_desired: dict | None) -> dict:
    """One ``followers`` item of ``time_to_converge``; ``on_desired`` (certify only): follower ->
    whether it starts on the desired motion (E_i = 0), None where the validated route has no word."""
    row = {"id": f.agent, "certified": f.certified, "simulated": f.simulated}
    if on_desired is not None:
        row["starts_on_desired_motion"] = on_desired.get(f.agent)
    return row


def rates_json(spec: Spec, T: float, rows: list[FollowerRates], times=None) -> dict:
    return document(
        "rates",
        {
            "spec": spec.name,
            "window": T,
            "time_to_converge": times_json(times),
            "followers": [
                {
                    "id": r.agent,
                    "m": r.pe.m,
                    "mu_sigma": r.pe.level.sigma_level,
                    "as_printed": _t3(r.printed),
                    "tightened": _t3(r.tightened),
                    "cascade": {"as_printed": r.cascade_printed, "tightened": r.cascade_tightened},
                    "cascade_envelope": [
                        {
                            "edge": list(e.edge),
                            "rate": e.rate,
                            "constant": e.constant,
                            "terms": [{"rate": a, "coefficient": b} for a, b in e.terms],
                            "status": "conditional on hypothesis H (uniform Theorem 3 envelope of the unforced transition matrix)",
                        }
                        for e in r.envelopes
                    ],
                    "exact_local": {"rate": r.local.rate, "method": r.local.method},
                    "ratio_certified_over_exact": None
                    if not r.tightened or r.local.rate <= 0
                    else r.tightened.rate / r.local.rate,
                }
                for r in rows
            ],
        },
    )


def simulation_json(rep: SimulationReport, times=None) -> dict:
    return document(
        "simulation",
        {
            "spec": rep.spec.name,
            "tf": rep.tf,
            "time_to_converge": times_json(times),
            "samples": int(rep.closed.t.size),
            "closest_approach": (  # every pair of agents, closed loop (issue #22.1)
                rep.closed.closest.as_dict() if rep.closed.closest is not None else None
            ),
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
        },
    )


# ----------------------------------------------------------------------------- certify
def _follower_json(a) -> dict:
    """One per-follower row of certify (its times to converge are in ``time_to_converge``, by id)."""
    rt = a.rate
    out = {
        "id": a.id,
        "neighbors": list(a.neighbors),
        "m": a.m,
        "mu": a.mu,
        "window": a.window,
        "gamma": {"paper": a.gamma_paper, "tight": a.gamma_tight},
        "c": {"lemma": a.c_lemma, "tight": a.c_tight},
        "rate": {
            "as_printed": rt.as_printed,
            "tightened": rt.tightened,
            "cascade": rt.cascade,
            "cascade_as_printed": rt.cascade_as_printed,
            "exact_local": rt.exact_local,
            "measured": rt.measured,
            "measured_fit_window": list(rt.measured_fit_window) if rt.measured_fit_window else None,
            "validated": rt.validated,
        },
        "overshoot": {"as_printed": a.overshoot_as_printed, "tightened": a.overshoot_tightened},
        "tightened_window": a.tightened_window,
        "cascade_envelope": jsonable(a.cascade_envelope),
        "validated_envelope": None,
    }
    v = a.validated
    if v is not None:
        out["validated_envelope"] = [
            {"edge": list(e.edge), "rate": e.rate, "constant": e.constant, "method": e.method}
            for e in v.envelopes
        ]
    return out


def certificate_json(cert, command: str | None = None) -> dict:
    """The JSON document of ``bearcert certify`` (fields documented in the README)."""
    from ..certificate.certify import REPLACED
    from ..certificate.certtimes import certificate_times

    times = certificate_times(cert)
    on_desired = {
        a.id: (None if a.validated is None else a.validated.on_desired) for a in cert.agents
    }
    return document(
        "certificate",
        {
            "verdict": cert.verdict.value,
            "exit_code": cert.exit_code,
            "reasons": list(cert.reasons),
            "rests_on": [jsonable(r) for r in cert.rests_on],
            "spec": cert.spec.name,
            "spec_sha256": cert.spec.source_sha256,
            "window": cert.window,
            "time_to_converge": times_json(times, on_desired),
            # "followers" as in pe / rates (issue #29 item 15), once (schema 3: the "agents" copy
            # doubled the document, 60 MB at 20,000 agents)
            "followers": [_follower_json(a) for a in cert.agents],
            "validated": None if cert.validated is None else cert.validated.to_json(),
            "assumptions": cert.assumptions,
            "replaced_formulas": [
                {"check": c, "paper": p, "used": u, "why": w} for c, p, u, w in REPLACED
            ],
            "notes": list(cert.notes),
            "next_steps": list(cert.next_steps),
            "reproduction": command or cert.command,
        },
    )
