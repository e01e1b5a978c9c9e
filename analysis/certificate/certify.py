"""``bearcert certify``: one verdict for a formation/gain choice (Theorem 2 [thm:fullstate] with
Theorem 3 [thm:ES] as used in Lemmas 2 and 3).

A certificate is only as strong as its weakest step: every hypothesis carries its
:class:`~bearcert.status.Evidence`.  Verdicts (:class:`~bearcert.status.Verdict`):

* CERTIFIED -- every hypothesis holds by a rigorous method (exact, closed form with a proven
  bound, validated numerics);
* SUPPORTED -- no hypothesis fails, but some hold only on sampled, finite-horizon or simulated
  evidence (they are listed in ``rests_on``);
* NOT_CERTIFIED -- a hypothesis fails (agent, hypothesis and margin named);
* INCONCLUSIVE -- a step could not be decided.

The simulation cross-check of the certified envelopes is a check of the tool, not a hypothesis:
it never raises a verdict, and a violation makes it INCONCLUSIVE.

This module is the pipeline only (issue #23): result types are in :mod:`.results`, the verdict
logic in :mod:`.verdict`, the hypothesis builders in :mod:`.hypotheses`, the simulation stage in
:mod:`.simgroup` and ``rests_on`` in :mod:`.dependencies`.  The names are re-exported here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from ..errors import CannotProveError, NumericResolutionError
from ..model.formation import Formation, as_formation
from ..spec import Spec
from ..status import Evidence, Route, Status, Verdict, parse_routes
from .check import CheckResult, run_check
from .dependencies import rests_for, rests_on
from .errata import REPLACED
from .hypotheses import (
    assumption1_motion,
    collision_lyapunov,
    pe_and_theorem3,
    sanity,
    structure_and_gains,
)
from .ratecert import FollowerRates
from .results import (
    CascadeEnvelopeRow,
    Certificate,
    FollowerRow,
    Hypothesis,
    HypothesisKind,
    RateRow,
    RestsOn,
    RestsOnKind,
    RestsOnStatus,
)
from .simcert import AUTO_TF_MAX, SimulationReport
from .simgroup import not_converged, simulation_group
from .verdict import decide, weak_hypotheses, with_open_claims

if TYPE_CHECKING:
    from .validated import ValidatedCertificate

CERTIFIED, SUPPORTED, NOT_CERTIFIED, INCONCLUSIVE = (
    Verdict.CERTIFIED,
    Verdict.SUPPORTED,
    Verdict.NOT_CERTIFIED,
    Verdict.INCONCLUSIVE,
)

__all__ = [
    "AUTO_TF_MAX",
    "CERTIFIED",
    "INCONCLUSIVE",
    "NOT_CERTIFIED",
    "REPLACED",
    "SUPPORTED",
    "CascadeEnvelopeRow",
    "Certificate",
    "FollowerRow",
    "Hypothesis",
    "HypothesisKind",
    "RateRow",
    "RestsOn",
    "RestsOnKind",
    "RestsOnStatus",
    "certify",
    "decide",
    "rests_on",
    "weak_hypotheses",
]


def _follower_rows(
    rows: Sequence[FollowerRates],
    sim: SimulationReport | None,
    validated: ValidatedCertificate | None,
) -> tuple[FollowerRow, ...]:
    checks = {c.agent: c for c in sim.checks} if sim is not None else {}
    vals = validated.followers if validated is not None and validated.ok else {}
    out = []
    for r in rows:
        c = checks.get(r.agent)
        v = vals.get(r.agent)
        out.append(
            FollowerRow(
                id=r.agent,
                neighbors=tuple(r.pe.neighbors),
                m=r.pe.m,
                mu=r.pe.level.lower,
                window=r.pe.level.window,
                gamma_paper=r.pe.gamma.paper,
                gamma_tight=r.pe.gamma.tight,
                c_lemma=r.pe.c.lemma,
                c_tight=r.pe.c.tight,
                rate=RateRow(
                    as_printed=r.printed.rate if r.printed else None,
                    tightened=r.tightened.rate if r.tightened else None,
                    cascade=r.cascade_tightened,
                    cascade_as_printed=r.cascade_printed,
                    exact_local=r.local.rate,
                    measured=c.measured_closed if c else None,
                    measured_fit_window=(
                        (float(c.fit_window[0]), float(c.fit_window[1]))
                        if c and c.fit_window
                        else None
                    ),
                    validated=v.rate if v is not None else None,
                ),
                overshoot_as_printed=r.printed.overshoot if r.printed else None,
                overshoot_tightened=r.tightened.overshoot if r.tightened else None,
                tightened_window=r.tightened.window if r.tightened else None,
                cascade_envelope=CascadeEnvelopeRow(
                    rate=min(e.rate for e in r.envelopes),
                    constant=max(e.constant for e in r.envelopes),
                    status="conditional on hypothesis H (the paper's cascade step)",
                    max_simulated_ratio=c.cascade_envelope_ratio if c else None,
                )
                if r.envelopes
                else None,
                validated=v,
            )
        )
    return tuple(out)


def _unresolved_step(exc: NumericResolutionError | CannotProveError) -> Hypothesis:
    """A step of Theorem 3's numbers that could not be computed or proven, as an undecided
    hypothesis naming the step (issue #23: "could not prove" is a named reason, not exit 4)."""
    budget = " (work budget reached)" if getattr(exc, "budget_reached", False) else ""
    return Hypothesis(
        "numeric step of Theorem 3",
        exc.agent,
        Status.UNDECIDED,
        Evidence.NUMERIC,
        "floating point" if isinstance(exc, NumericResolutionError) else "not proven",
        str(exc) + budget,
        kind=HypothesisKind.NUMERIC_STEP,
    )


def _early(spec: Spec, hyps: list[Hypothesis], chk: CheckResult, command: str) -> Certificate:
    """The certificate of a run that stopped before the rates (a failed check or step)."""
    verdict, reasons = decide(hyps)
    return Certificate(
        spec, verdict, tuple(reasons), tuple(hyps), (), chk,
        rests_for(verdict, rests_on(hyps, None)), command=command,
    )  # fmt: skip


def certify(
    spec: Spec | Formation,
    window: float | None = None,
    tf: float | None = None,
    progress: Callable[[str], None] | None = None,
    *,
    routes: Sequence[str] | None = None,
    command: str = "bearcert certify",
) -> Certificate:
    """Check every hypothesis of Theorems 2 and 3 for a spec and return a :class:`Certificate`.

    Parameters
    ----------
    spec : Spec or Formation
        The formation (a :class:`~bearcert.model.formation.Formation` built from it is reused).
    window : float, optional
        The PE window T of Definition 1 (default: half a rotation period, see the README).
    tf : float, optional
        Length of both cross-check runs in seconds (default: the unforced envelope check on
        30 s; the closed loop on 30 s, or 1.2 times the validated route's longest time to 0.1%,
        at most 300 s, so that certified and simulated times can be compared;
        :func:`~bearcert.certificate.simcert.crosscheck_horizons`).
    progress : callable, optional
        Receives one line per stage (the CLI prints them on stderr).
    routes : sequence of str or Route, optional
        Certificate routes to run (:class:`~bearcert.status.Route`); ``"validated"`` (the
        validated convergence certificate) is on by default, pass a sequence without it to skip
        it.  An unknown name raises :class:`~bearcert.errors.SpecError` naming ``routes``.
    command : str
        The command line recorded for reproduction.

    Returns
    -------
    Certificate
        The verdict, the reasons, every hypothesis with its evidence, and per-follower numbers.
    """
    chosen = parse_routes(routes) if routes is not None else (Route.VALIDATED,)
    model = as_formation(spec)
    spec = model.spec
    say = progress or (lambda _m: None)
    chk = run_check(spec, model)
    hyps = structure_and_gains(chk)
    if not chk.ok:
        return _early(spec, hyps, chk, command)
    from .ratecert import analyse_rates

    say("PE levels, gamma, c and Theorem 3 rates")
    try:
        T, rows = analyse_rates(spec, window, with_sdp=True, model=model)
    except (NumericResolutionError, CannotProveError) as exc:  # a named step, not a bug
        return _early(spec, hyps + [_unresolved_step(exc)], chk, command)
    hyps += assumption1_motion(model)
    insane = sanity(rows)
    hyps += insane or pe_and_theorem3(rows, model)
    hyps += collision_lyapunov(model, rows)
    validated = None
    notes = []
    if Route.VALIDATED in chosen:
        from .validated import validated_group

        say("validated convergence certificate (enclosure of the real closed loop)")
        try:
            vh, validated = validated_group(model, rows)
            hyps += vh
        except CannotProveError as exc:  # the route is not applied; the other routes stand
            budget = " (work budget reached)" if exc.budget_reached else ""
            notes.append(f"validated route: could not prove {exc}{budget}")
    proven_collision = {
        h.agent or 0
        for h in hyps
        if h.kind is HypothesisKind.COLLISION and h.rigorous and h.status is Status.HOLDS
    }
    from .simcert import crosscheck_horizons  # the horizons' policy (issue #27)

    tf, envelope_tf = crosscheck_horizons(validated, tf)
    say(f"simulating {tf:g} s (closed loop) and {envelope_tf:g} s (unforced) for the cross-check")
    sh, sim = simulation_group(model, rows, tf, window, proven_collision, envelope_tf)
    hyps += sh
    verdict, reasons = decide(hyps)
    rests = rests_on(hyps, validated)
    verdict, reasons = with_open_claims(verdict, reasons, rests)
    rests = rests_for(verdict, rests)
    if model.traj.horizon is not None:
        notes.insert(
            0,
            f"the desired motion is given on a finite horizon of {model.traj.horizon:g} s: "
            "'for all t' means on that horizon",
        )
    if validated is not None and not validated.ok:
        notes.append(f"validated route: {validated.summary}")
    elif validated is not None and validated.scale_text() is not None:
        notes.append(f"validated route: {validated.scale_text()}")
    notes += not_converged(sim, tf, rows)
    return Certificate(
        spec,
        verdict,
        tuple(reasons),
        tuple(hyps),
        _follower_rows(rows, sim, validated),
        chk,
        rests,
        window=T,
        sim=sim,
        rates=tuple(rows),
        validated=validated,
        notes=tuple(notes),
        command=command,
    )
