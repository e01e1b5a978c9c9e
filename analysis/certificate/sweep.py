"""``bearcert sweep``: certify a formation over a gain grid and/or sampled initial conditions, in
parallel on dask.distributed.

Each point is one gain choice (kp, kd for every follower, or for one ``agent``) and one initial
condition.  Initial condition k of ``ics`` (seed S, radius R) draws, from its own generator
``numpy.random.default_rng([S, k])`` (so a point's draw does not depend on the order or the worker
that runs it), a radius r_k uniform in [0, R] and, per follower, unit directions u, w:
p_i(0) = p_i*(0) + r_k u, v_i(0) = v_i*(0) + r_k w (the leader stays on its desired state).

Per point: the verdict of :func:`bearcert.certify` (with the given routes and a short
cross-check simulation), the slowest follower's exact local rate, its certified rate (tightened
Theorem 3, [thm:ES]), the measured rate of the simulated closed loop, and whether the simulation
met a collision (Assumption 3).  The measured rates and the collision flag are simulation evidence;
the region-of-attraction radius of :class:`SweepResult` is an estimate from samples, not a bound.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from ..errors import BearcertError, CollisionError, SpecError
from ..spec import Spec
from ..status import Verdict, parse_routes

DEFAULT_ROUTES = None  # the routes certify runs by default (issue #29 item 8: same verdicts)
VERDICT_ORDER = ("INVALID", "NOT_CERTIFIED", "INCONCLUSIVE", "SUPPORTED", "CERTIFIED")  # worst first


def verdict_name(v) -> str:
    """A point's verdict as its name (a Verdict or its string value)."""
    return str(getattr(v, "value", v))


@dataclass(frozen=True)
class SweepTask:
    """What one point computes (small and picklable)."""

    index: int
    kp: float | None  # None: the spec's gains
    kd: float | None
    ic: int | None  # None: the spec's initial conditions
    seed: int
    radius: float


class SweepVerdict(StrEnum):
    """The verdict of one sweep point: a :class:`~bearcert.status.Verdict`'s value, or INVALID
    when the point is not a valid spec (its own value, never mistaken for a verdict)."""

    CERTIFIED = Verdict.CERTIFIED.value
    SUPPORTED = Verdict.SUPPORTED.value
    NOT_CERTIFIED = Verdict.NOT_CERTIFIED.value
    INCONCLUSIVE = Verdict.INCONCLUSIVE.value
    INVALID = "INVALID"


@dataclass(frozen=True)
class SweepPoint:
    """One point's results.  Rates in 1/s for the slowest follower; ``None`` where not computed."""

    index: int
    kp: float | None
    kd: float | None
    ic: int | None
    ic_radius: float | None
    verdict: SweepVerdict  # a Verdict's value, or INVALID (the point is not a valid spec)
    admissible: bool  # the gain inequalities of Section 4 (exact)
    exact_local: float | None
    certified: float | None  # tightened Theorem 3, slowest follower
    measured: float | None  # fitted on the simulated closed loop (simulation evidence)
    collision: bool
    detail: str = ""
    # what the cross-check run says of convergence (bearcert.certificate.convergence): "decayed",
    # "not yet converged" (the run is too short to tell), "not converging", or "" (no run)
    convergence: str = ""


@dataclass(frozen=True, repr=False)  # a short repr: bearcert.output.notebook (issue #29 item 9)
class SweepResult:
    """All points of a sweep, in task order (independent of the number of workers)."""

    spec: Spec
    points: tuple[SweepPoint, ...]
    kp_values: tuple[float, ...]
    kd_values: tuple[float, ...]
    agent: int | None
    ics: int
    radius: float
    seed: int
    tf: float
    routes: tuple[str, ...]
    # the certified radius of the same ball (issue #26: the validated route from the box,
    # certificate/region.certified_radius, a proof), computed with sampled initial conditions on
    # the spec's own gains (no gain grid); None otherwise or when no radius is certified
    roa_certified: float | None = None
    roa_certified_detail: str = ""

    def share_of(self, *verdicts) -> float:
        """Fraction of the points whose verdict is one of ``verdicts`` (Verdicts or names)."""
        names = {verdict_name(v) for v in verdicts}
        return sum(verdict_name(p.verdict) in names for p in self.points) / max(len(self.points), 1)

    @property
    def counts(self) -> dict[str, int]:
        """Number of points per verdict name, worst verdict first (every verdict listed)."""
        out = {v: 0 for v in VERDICT_ORDER}
        for p in self.points:
            out[verdict_name(p.verdict)] = out.get(verdict_name(p.verdict), 0) + 1
        return out

    @property
    def share_certified(self) -> float:
        """Fraction of the points that are CERTIFIED."""
        return self.share_of(Verdict.CERTIFIED)

    @property
    def share_supported(self) -> float:
        """Fraction of the points that are CERTIFIED or SUPPORTED."""
        return self.share_of(Verdict.CERTIFIED, Verdict.SUPPORTED)

    @property
    def worst(self) -> SweepPoint | None:
        """The slowest point: collisions first, then points that do not converge on evidence
        (:mod:`.convergence`), then the slowest rate -- the measured one where the run decayed,
        the exact local one where the run was too short to tell (issue #29 item 3)."""
        if not self.points:
            return None

        def key(p: SweepPoint):
            rate = p.exact_local if p.convergence == "not yet converged" else p.measured
            return (not p.collision, p.convergence != "not converging", rate is not None,
                    rate or 0.0, p.index)  # fmt: skip

        return min(self.points, key=key)

    @property
    def roa_radius(self) -> float | None:
        """Estimated region-of-attraction radius: the smallest sampled radius whose run did not
        converge (collision, divergence or no positive measured rate) among the points with
        admissible gains, or ``radius`` when every such sample converged; None without sampled
        initial conditions.  Sampled, not a bound."""
        if not self.ics:
            return None
        bad = [
            p.ic_radius
            for p in self.points
            if p.ic_radius is not None and p.admissible and not _converged(p)
        ]
        return min(bad) if bad else self.radius


def _converged(p: SweepPoint) -> bool:
    if p.collision or p.convergence == "not converging":
        return False
    if p.convergence == "not yet converged":  # too short a run is no evidence either way
        return True
    return p.measured is not None and p.measured > 0


# ----------------------------------------------------------------------------- tasks
def grid_values(a: float, b: float, n: int, where: str) -> tuple[float, ...]:
    """n values from a to b (inclusive), rounded to 12 significant digits (short decimals)."""
    if not (isinstance(n, int) and 1 <= n <= 1000):
        raise SpecError(where, f"the number of points must be in 1..1000, got {n!r}")
    if not (0 < a < 1e4 and 0 < b < 1e4 and math.isfinite(a) and math.isfinite(b)):
        raise SpecError(where, f"bounds must be positive numbers below 1e4, got {a!r}:{b!r}")
    vals = np.linspace(a, b, n) if n > 1 else np.array([a])
    return tuple(float(f"{v:.12g}") for v in vals)


def make_tasks(
    kp: Sequence[float] | None, kd: Sequence[float] | None, ics: int, radius: float, seed: int
) -> list[SweepTask]:
    """The points in a fixed order: kd outer, kp inner, initial condition innermost."""
    kps: list[float | None] = list(kp) if kp else [None]
    kds: list[float | None] = list(kd) if kd else [None]
    icl: list[int | None] = list(range(ics)) if ics else [None]
    out: list[SweepTask] = []
    for d in kds:
        for p in kps:
            for k in icl:
                out.append(SweepTask(len(out), p, d, k, seed, radius))
    return out


def _variant(spec: Spec, task: SweepTask, agent: int | None) -> tuple[Spec, float | None]:
    from ..model.trajectory import DesiredTrajectory

    s = spec
    if task.kp is not None or task.kd is not None:
        if agent is not None:
            s = s.with_gains(
                kp=None if task.kp is None else {agent: task.kp},
                kd=None if task.kd is None else {agent: task.kd},
            )
        else:
            s = s.with_gains(kp=task.kp, kd=task.kd)
    if task.ic is None:
        return s, None
    rng = np.random.default_rng([task.seed, task.ic])
    r = float(rng.uniform(0.0, task.radius))
    traj = DesiredTrajectory(s)
    p0 = traj.positions(np.zeros(1))[0]
    v0 = traj.velocities(np.zeros(1))[0]
    agents = []
    for a in s.agents:
        if a.is_leader:
            agents.append(a)
            continue
        u, w = rng.normal(size=3), rng.normal(size=3)
        k = traj.index[a.id]
        pos = p0[k] + r * u / np.linalg.norm(u)
        vel = v0[k] + r * w / np.linalg.norm(w)
        agents.append(
            dataclasses.replace(
                a,
                position=(float(pos[0]), float(pos[1]), float(pos[2])),
                velocity=(float(vel[0]), float(vel[1]), float(vel[2])),
            )
        )
    tag = hashlib.sha256(f"{s.source_sha256}/ic/{task.seed}/{task.ic}".encode()).hexdigest()
    return Spec(s.name, s.description, s.motion, tuple(agents), tag), r


def evaluate_point(
    spec: Spec, task: SweepTask, agent: int | None, tf: float, routes: tuple[str, ...]
) -> SweepPoint:
    """Certify one point and measure its closed loop (runs on a Dask worker)."""
    from ..model.formation import Formation
    from ..model.rates import local_rate
    from ..model.simulate import measure_decay, simulate
    from ..status import Status
    from .certify import certify
    from .results import HypothesisKind

    try:
        s, r = _variant(spec, task, agent)
        model = Formation(s)
        cert = certify(model, None, tf, routes=routes, command="bearcert sweep")
    except (SpecError, BearcertError) as exc:
        return SweepPoint(task.index, task.kp, task.kd, task.ic, None, SweepVerdict.INVALID, False, None,
                          None, None, False, str(exc))  # fmt: skip
    admissible = bool(cert.check.ok)
    collision = any(
        h.kind is HypothesisKind.COLLISION and h.status is Status.FAILS for h in cert.hypotheses
    )
    local = cert_rate = measured = None
    detail = ""
    if cert.agents:
        local = float(
            min(a.rate.exact_local for a in cert.agents if a.rate.exact_local is not None)
        )
        tight = [a.rate.tightened for a in cert.agents]
        known = [t for t in tight if t is not None]
        cert_rate = float(min(known)) if len(known) == len(tight) else None
        meas = [a.rate.measured for a in cert.agents]
        seen = [x for x in meas if x is not None]
        measured = float(min(seen)) if meas and len(seen) == len(meas) else None
    elif model.structure.leader_follower:  # gains outside the region: rates and a run anyway
        try:
            traj = model.traj
            local = min(
                local_rate(traj, a.id, float(a.gains[0]), float(a.gains[1])).rate
                for a in s.followers
            )
            sim = simulate(s, tf, traj=traj)
            fits = [measure_decay(sim.t, sim.edge_errors[:, k]).rate for k in range(len(sim.edges))]
            fitted = [f for f in fits if f is not None]
            measured = None if sim.diverged or len(fitted) < len(fits) else min(fitted)
            if sim.diverged:
                detail = "the simulated state diverged"
        except CollisionError as exc:
            collision, detail = True, str(exc)
        except BearcertError as exc:
            detail = str(exc)
    if collision and not detail:
        detail = next(
            h.detail for h in cert.hypotheses
            if h.kind is HypothesisKind.COLLISION and h.status is Status.FAILS
        )  # fmt: skip
    if not detail and cert.reasons and cert.verdict is not Verdict.CERTIFIED:
        more = len(cert.reasons) - 1
        detail = cert.reasons[0] + (f" (+{more} more)" if more else "")
    return SweepPoint(task.index, task.kp, task.kd, task.ic, r, SweepVerdict(cert.verdict.value),
                      admissible, local, cert_rate, measured, collision, detail,
                      _convergence(cert))  # fmt: skip


def _convergence(cert) -> str:
    """The worst convergence call of the certificate's cross-check run ("" without a run)."""
    from .convergence import Convergence, convergence_calls

    sim = cert.sim
    if sim is None or not cert.rates or getattr(sim, "closed", None) is None:
        return ""
    fitted = {c.agent: c.measured_closed for c in sim.checks}
    calls = {c.call for c in convergence_calls(cert.rates, sim.closed, fitted).values()}
    for worst in (Convergence.NOT_CONVERGING, Convergence.NOT_YET):
        if worst in calls:
            return worst.value
    return Convergence.DECAYED.value


# ----------------------------------------------------------------------------- running
def _bar(total: int, show: bool | None):
    if show is False or (show is None and not sys.stderr.isatty()):
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, file=sys.stderr, unit="point", desc="bearcert sweep")


def sweep(
    spec: Spec,
    *,
    kp: Sequence[float] | None = None,
    kd: Sequence[float] | None = None,
    agent: int | None = None,
    ics: int = 0,
    radius: float = 0.5,
    seed: int = 0,
    tf: float = 10.0,
    routes: Sequence[str] | None = DEFAULT_ROUTES,
    scheduler: str | None = None,
    n_workers: int | None = None,
    client=None,
    serial: bool = False,
    progress: bool | None = None,
    retries: int = 2,
) -> SweepResult:
    """Certify every point of a gain grid x sampled initial conditions.

    Parameters
    ----------
    spec : Spec
        The formation; its gains / initial conditions are used where the sweep gives none.
    kp, kd : sequence of float, optional
        Values of k_p and k_d (the grid is their product), for every follower or for ``agent``.
    agent : int, optional
        Apply the gains to this follower only.
    ics, radius, seed : int, float, int
        Number of sampled initial conditions, their largest displacement radius, and the seed.
    tf : float
        Length of each point's cross-check simulation (s).
    routes : sequence of str, optional
        Certificate routes passed to :func:`certify` (default: the ones ``certify`` runs, the
        validated route included, so that a point's verdict is ``certify``'s).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); default an embedded
        LocalCluster (processes, ``n_workers`` workers, one thread each).
    client : distributed.Client, optional
        Use this client (overrides ``scheduler``).
    serial : bool
        Run in this process without Dask (a reference for the tests).
    progress : bool, optional
        Progress bar on stderr (default: when stderr is a terminal).
    retries : int
        Dask retries of a point whose task raised (a worker that dies is rescheduled by Dask).

    Returns
    -------
    SweepResult
    """
    if agent is not None and (agent not in {a.id for a in spec.followers}):
        raise SpecError("agent", f"{agent} is not a follower id of this spec")
    if not (isinstance(ics, int) and 0 <= ics <= 100000):
        raise SpecError("ics", f"must be an integer in 0..100000, got {ics!r}")
    if not (0 < radius <= 1e3):
        raise SpecError("radius", f"must be in (0, 1e3], got {radius!r}")
    if not (isinstance(seed, int) and 0 <= seed < 2**63):
        raise SpecError("seed", f"must be a non-negative integer, got {seed!r}")
    if not (0 < tf <= 1e4):
        raise SpecError("tf", f"must be in (0, 1e4] seconds, got {tf!r}")
    if n_workers is not None and not (isinstance(n_workers, int) and 1 <= n_workers <= 256):
        raise SpecError("n_workers", f"must be an integer in 1..256, got {n_workers!r}")
    if routes is None:  # the same routes as certify (issue #29 item 8)
        from ..status import ROUTES

        routes = ROUTES
    parse_routes(routes)  # an unknown route is an error here, not an INVALID point each
    routes = tuple(routes)
    tasks = make_tasks(kp, kd, ics, radius, seed)
    if serial:
        points = [evaluate_point(spec, t, agent, tf, routes) for t in tasks]
    else:
        points = _run_dask(spec, tasks, agent, tf, routes, scheduler, n_workers, client, progress,
                           retries)  # fmt: skip
    points.sort(key=lambda p: p.index)
    if [p.index for p in points] != list(range(len(tasks))):
        raise BearcertError("sweep: points were lost")  # never expected: Dask retries and gathers
    r_cert, detail = _certified_radius(spec, ics, kp, kd, radius, routes)
    return SweepResult(spec, tuple(points), tuple(kp or ()), tuple(kd or ()), agent, ics,
                       float(radius), seed, float(tf), routes, r_cert, detail)  # fmt: skip


def _certified_radius(spec, ics, kp, kd, radius, routes) -> tuple[float | None, str]:
    """The certified radius of the sampled ball (around the desired state, at most ``radius``)
    for a sweep of initial conditions on the spec's own gains; (None, why) otherwise."""
    if not ics:
        return None, ""
    if kp or kd:
        return None, "not computed: a gain grid (the certified radius is per gain choice)"
    if "validated" not in routes:
        return None, "not computed: the validated route was not run"
    from ..model.formation import Formation
    from .region import _route_applies, certified_radius

    model = Formation(spec)
    why = _route_applies(model)
    if why is not None:
        return None, f"not computed: {why}"
    r, detail, _runs = certified_radius(model, "desired", float(radius))
    return r, detail


def _key(run: str, task: SweepTask) -> str:
    """A Dask key naming what the point computes (equal keys are equal computations)."""
    return f"bearcert-point-{hashlib.sha256((run + repr(task)).encode()).hexdigest()[:24]}"


def _run_dask(spec, tasks, agent, tf, routes, scheduler, n_workers, client, progress, retries):
    from distributed import Client, LocalCluster, as_completed

    own = []
    try:
        if client is None:
            if scheduler:
                client = Client(scheduler, timeout=30)
            else:
                cluster = LocalCluster(
                    n_workers=n_workers or 2, threads_per_worker=1, processes=True,
                    dashboard_address=":0",
                )  # fmt: skip
                own.append(cluster)
                client = Client(cluster)
            own.insert(0, client)
        spec_f = client.scatter(spec, broadcast=True)
        run = repr((spec.source_sha256, agent, tf, routes))
        futures = [
            client.submit(
                evaluate_point,
                spec_f,
                t,
                agent,
                tf,
                routes,
                retries=retries,
                key=_key(run, t),
                pure=False,
            )  # fmt: skip
            for t in tasks
        ]
        bar = _bar(len(futures), progress)
        for _ in as_completed(futures):
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        return list(client.gather(futures))
    finally:
        for obj in own:
            obj.close()
