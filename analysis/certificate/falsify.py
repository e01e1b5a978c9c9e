"""Falsified radius of the region of initial conditions (issue #26, ``bearcert region``).

A *search*, not a proof: it looks for an initial state within radius r of the centre (every
follower ``||p_i(0) - c_i|| <= r`` and ``||v_i(0) - w_i|| <= r``, the leader on its desired
trajectory) from which two agents come closer than ``threshold`` (1% of the shortest desired
distance between any two agents: a collision, Assumption 3 violated) or the closed loop diverges.
The smallest radius at which one is found is r_fals: the true radius of the certified property
lies in [r_cert, r_fals].

Screening integrates a batch of K initial states at once with a fixed-step classical Runge-Kutta
scheme of the paper's control law (eq. [eq:ui]: u_i = u_i* + sum_j -kp pi_{g_ij} p_ij* +
kd (v_ij - v_ij*)); its right-hand side is bounded near a collision (||pi_g p*|| <= ||p*||), so a
fixed step stays well behaved.  Every counterexample the screen finds is re-simulated by the
project's adaptive DOP853 simulator at rtol 1e-11 (:func:`confirm`) and kept only if that run
confirms it.  The budget is counted in simulated initial states (work), never in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.formation import Formation

# Screening integrator: steps per second of simulated time (RK4, fixed step).  Evidence only:
# what the screen finds is re-simulated at rtol 1e-11 before it is reported.
SCREEN_STEPS_PER_SECOND = 50
CONFIRM_RTOL = 1e-11
CONFIRM_ATOL = 1e-13
COLLISION_FRACTION = 0.01  # a pair closer than 1% of the shortest desired pair distance
GRID_LEVELS = 12  # radii r_max k / 12 screened for every candidate direction


@dataclass(frozen=True)
class Counterexample:
    """An initial state in the ball of radius ``radius`` whose closed loop violates the property,
    re-simulated at rtol 1e-11 (``confirmed``)."""

    radius: float  # max over followers of max(||p_i(0) - c_i||, ||v_i(0) - w_i||)
    positions: dict[int, tuple[float, float, float]]
    velocities: dict[int, tuple[float, float, float]]
    kind: str  # "collision" | "diverges"
    pair: tuple[int, int] | None
    t: float
    distance: float
    threshold: float
    confirmed: bool

    def describe(self) -> str:
        if self.kind == "collision" and self.pair is not None:
            a, b = self.pair
            what = (
                f"agents {a} and {b} come within {self.distance:.3g} (< {self.threshold:.3g}, 1% of "
                f"the shortest desired distance) at t = {self.t:.4g} s"
            )
        else:
            what = f"the closed loop diverges (t = {self.t:.4g} s)"
        how = "re-simulated at rtol 1e-11" if self.confirmed else "screen only, NOT confirmed"
        return f"radius {self.radius:.4g}: {what} ({how})"

    def snippet(self) -> str:
        """The initial state as ``[[agent]]`` lines a user can paste into the spec."""
        lines = []
        for aid in sorted(self.positions):
            p, v = self.positions[aid], self.velocities[aid]
            lines.append(
                f"# agent {aid}\nposition = [{', '.join(repr(float(x)) for x in p)}]\n"
                f"velocity = [{', '.join(repr(float(x)) for x in v)}]"
            )
        return "\n".join(lines)


@dataclass(frozen=True)
class Sample:
    """One screened initial state: its radius and the smallest pair distance / threshold."""

    radius: float
    margin: float  # min over t and pairs of distance / threshold (< 1: a collision)
    diverged: bool


@dataclass(frozen=True)
class Falsification:
    r_fals: float | None  # smallest radius with a confirmed counterexample; None if none found
    r_max: float  # the search covered radii up to this
    counterexample: Counterexample | None
    samples: tuple[Sample, ...] = field(default_factory=tuple)
    simulated: int = 0  # initial states integrated (the work budget's unit)
    tf: float = 0.0
    threshold: float = 0.0


class _Batch:
    """The closed loop of one formation for a batch of initial states (fixed-step RK4)."""

    def __init__(self, model: Formation) -> None:
        spec, traj = model.spec, model.traj
        self.traj = traj
        self.n = len(spec.agents)
        idx = traj.index
        self.ids = [a.id for a in spec.agents]
        self.leader = idx[spec.leader.id]
        by_id = {a.id: a for a in spec.agents}
        self.ei = np.array([idx[e.i] for e in traj.edges], dtype=int)
        self.ej = np.array([idx[e.j] for e in traj.edges], dtype=int)
        self.kp = np.array([float(by_id[e.i].kp) for e in traj.edges])
        self.kd = np.array([float(by_id[e.i].kd) for e in traj.edges])
        G = np.zeros((self.n, len(self.ei)))
        G[self.ei, np.arange(len(self.ei))] = 1.0
        self.G = G

    def desired(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.traj.states_at(t)

    def accel(self, t: float, P: np.ndarray, V: np.ndarray) -> np.ndarray:
        ps, vs, us = self.desired(t)
        pstar = ps[self.ej] - ps[self.ei]
        vstar = vs[self.ej] - vs[self.ei]
        prel = P[:, self.ej] - P[:, self.ei]
        vrel = V[:, self.ej] - V[:, self.ei]
        dist = np.sqrt(np.einsum("kej,kej->ke", prel, prel))
        g = prel / np.maximum(dist, 1e-300)[..., None]
        proj = pstar[None] - g * np.einsum("kej,ej->ke", g, pstar)[..., None]
        term = -self.kp[None, :, None] * proj + self.kd[None, :, None] * (vrel - vstar[None])
        U = us[None] + np.einsum("ne,kej->knj", self.G, term)
        U[:, self.leader] = us[self.leader]
        return U

    def step_size(self) -> float:
        """A fixed RK4 step well inside the stability limit of the damping (kd_i m_i) and fine
        against the desired motion (0.02 s at most)."""
        stiff = float(np.max(np.bincount(self.ei, weights=self.kd, minlength=self.n)))
        return min(1.0 / SCREEN_STEPS_PER_SECOND, 0.5 / max(stiff, 1e-9))

    def run(self, P0: np.ndarray, V0: np.ndarray, tf: float, threshold: float):
        """Integrate K initial states; per state the minimum over the steps of the smallest pair
        distance / threshold, the pair, the time, and whether it diverged."""
        K = P0.shape[0]
        steps = max(1, int(np.ceil(tf / self.step_size())))
        h = tf / steps
        P, V = P0.copy(), V0.copy()
        iu0, iu1 = np.triu_indices(self.n, 1)
        best = np.full(K, np.inf)
        when = np.zeros(K)
        pair_k = np.zeros(K, dtype=int)
        limit = 1e6 * (1.0 + float(np.max(np.abs(np.concatenate([P0, V0], axis=1)))))
        diverged = np.zeros(K, dtype=bool)
        rows = np.arange(K)

        def closest(t: float, P: np.ndarray, Pprev: np.ndarray | None) -> None:
            # the closest approach over the step of the straight segments between the two steps'
            # positions (screening: the confirmation run checks between steps by Hermite bounds)
            d1 = P[:, iu1] - P[:, iu0]
            if Pprev is None:
                d, s = d1, np.zeros(d1.shape[:2])
            else:
                d0 = Pprev[:, iu1] - Pprev[:, iu0]
                delta = d1 - d0
                den = np.einsum("kej,kej->ke", delta, delta)
                s = np.clip(-np.einsum("kej,kej->ke", d0, delta) / np.maximum(den, 1e-300), 0, 1)
                d = d0 + s[..., None] * delta
            d = np.sqrt(np.einsum("kej,kej->ke", d, d))
            m = np.argmin(d, axis=1)
            dm = d[rows, m]
            better = (dm < best) & ~diverged
            tb = t - h * (1.0 - s[rows, m]) if Pprev is not None else np.full(K, t)
            best[better], when[better], pair_k[better] = dm[better], tb[better], m[better]

        closest(0.0, P, None)
        t = 0.0
        for _ in range(steps):
            k1v, k1a = V, self.accel(t, P, V)
            k2v = V + 0.5 * h * k1a
            k2a = self.accel(t + 0.5 * h, P + 0.5 * h * k1v, k2v)
            k3v = V + 0.5 * h * k2a
            k3a = self.accel(t + 0.5 * h, P + 0.5 * h * k2v, k3v)
            k4v = V + h * k3a
            k4a = self.accel(t + h, P + h * k3v, k4v)
            Pprev = P
            P = P + (h / 6.0) * (k1v + 2 * k2v + 2 * k3v + k4v)
            V = V + (h / 6.0) * (k1a + 2 * k2a + 2 * k3a + k4a)
            t += h
            big = ~np.isfinite(P).all(axis=(1, 2)) | (np.abs(P).max(axis=(1, 2)) > limit)
            diverged |= big
            P[diverged], V[diverged] = 0.0, 0.0
            closest(t, P, Pprev)
        pairs = [(self.ids[iu0[m]], self.ids[iu1[m]]) for m in pair_k]
        return best / threshold, pairs, when, diverged


def shortest_desired_distance(model: Formation, tf: float) -> float:
    """The shortest distance between any two agents of the desired formation on [0, tf] (sampled
    every 0.05 s; for a similarity motion with constant scale it is the same for all t)."""
    from scipy.spatial.distance import pdist

    ts = np.linspace(0.0, tf, max(2, int(tf / 0.05) + 1))
    ps = model.traj.positions(ts)
    return float(min(pdist(p).min() for p in ps))


def centres(model: Formation, around: str) -> tuple[np.ndarray, np.ndarray]:
    """(c, w), each (n, 3) in spec order: the desired state at t = 0 (``desired``) or the spec's
    initial state (``initial``)."""
    from ..model.trajectory import initial_states

    t0 = np.zeros(1)
    if around == "desired":
        return model.traj.positions(t0)[0], model.traj.velocities(t0)[0]
    if around == "initial":
        return initial_states(model.spec, model.traj)
    raise ValueError(f"around must be 'desired' or 'initial', got {around!r}")


def _unit_blocks(x: np.ndarray) -> np.ndarray:
    """Normalise every (3,) block of x (..., F, 2, 3) to length <= 1 (a direction in the ball)."""
    nrm = np.linalg.norm(x, axis=-1, keepdims=True)
    return x / np.maximum(nrm, 1.0)


def _candidates(
    model: Formation, c: np.ndarray, rng: np.random.Generator, extra: int, thr: float
) -> tuple[np.ndarray, np.ndarray]:
    """Directions (M, F, 2, 3) with blocks of length <= 1 and, per direction, the radius at which
    it puts two agents within ``thr`` of each other at t = 0 (inf for random directions): each
    follower driven (position and velocity) toward each other agent, pairs of followers driven
    toward each other, and seeded random directions."""
    idx = model.traj.index
    followers = [idx[a.id] for a in model.spec.followers]
    F = len(followers)
    out, hint = [], []
    for a, i in enumerate(followers):
        for j in range(len(c)):
            if j == i:
                continue
            dist = float(np.linalg.norm(c[j] - c[i]))
            u = (c[j] - c[i]) / max(dist, 1e-300)
            d = np.zeros((F, 2, 3))
            d[a, 0], d[a, 1] = u, u
            out.append(d)
            hint.append(max(dist - thr, 0.0))
            b = followers.index(j) if j in followers else None
            if b is not None and b > a:
                d2 = d.copy()
                d2[b, 0], d2[b, 1] = -u, -u
                out.append(d2)
                hint.append(max(dist - thr, 0.0) / 2.0)
    r = rng.normal(size=(extra, F, 2, 3))
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    out.extend(r)
    hint.extend([np.inf] * extra)
    return np.array(out), np.array(hint)


def falsify(
    model: Formation,
    around: str = "desired",
    *,
    r_max: float | None = None,
    tf: float = 20.0,
    budget: int = 400,
    seed: int = 0,
    batch: int = 64,
) -> Falsification:
    """Search for the smallest radius with a counterexample (module docstring).

    Parameters
    ----------
    model : Formation
        The formation (its gains and desired motion; initial states only for ``around='initial'``).
    around : {"desired", "initial"}
        The centre of the ball of initial states.
    r_max : float, optional
        Largest radius searched (default: the longest desired neighbour distance).
    tf : float
        Simulated time per initial state (collisions happen in the transient).
    budget : int
        Initial states integrated at most (work units; the result does not depend on load).
    seed : int
        Seed of the random directions (the search is deterministic for a given seed).
    """
    rng = np.random.default_rng(seed)
    c, w = centres(model, around)
    idx = model.traj.index
    fol = np.array([idx[a.id] for a in model.spec.followers], dtype=int)
    sim = _Batch(model)
    thr = COLLISION_FRACTION * shortest_desired_distance(model, tf)
    if r_max is None:
        r_max = max(
            float(np.linalg.norm(c[idx[e.j]] - c[idx[e.i]])) for e in model.traj.edges
        )
    samples: list[Sample] = []
    used = 0

    def states(dirs: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        K = len(dirs)
        P = np.repeat(c[None], K, axis=0)
        V = np.repeat(w[None], K, axis=0)
        P[:, fol] += radii[:, None, None] * dirs[:, :, 0]
        V[:, fol] += radii[:, None, None] * dirs[:, :, 1]
        return P, V

    def screen(dirs: np.ndarray, radii: np.ndarray):
        nonlocal used
        dirs = _unit_blocks(dirs)
        out = []
        for s in range(0, len(dirs), batch):
            d, r = dirs[s : s + batch], radii[s : s + batch]
            P, V = states(d, r)
            m, pairs, when, div = sim.run(P, V, tf, thr)
            used += len(d)
            for k in range(len(d)):
                samples.append(Sample(float(r[k]), float(m[k]), bool(div[k])))
                out.append((-1.0 if div[k] else float(m[k]), pairs[k], float(when[k])))
        return out

    # 1. every candidate direction on a grid of radii (one batch: the cost is per step, not
    #    per state), the smallest colliding grid radius per direction
    cand, hint = _candidates(model, c, rng, 16, thr)
    keep = max(1, (budget // 3) // GRID_LEVELS)
    cand, hint = cand[:keep], hint[:keep]
    # per direction: GRID_LEVELS radii up to min(r_max, the radius where it starts two agents
    # within thr of each other; beyond it they have crossed at t = 0)
    top_r = np.minimum(r_max, hint)
    radii = (top_r[:, None] * np.arange(1, GRID_LEVELS + 1)[None] / GRID_LEVELS).ravel()
    dirs = np.repeat(cand, GRID_LEVELS, axis=0)
    res = screen(dirs, radii)
    radii = radii.reshape(len(cand), GRID_LEVELS)
    first = {}
    for k, (m, _p, _t) in enumerate(res):
        d = k // GRID_LEVELS
        if m < 1.0 and d not in first:
            first[d] = k % GRID_LEVELS
    found: tuple[float, np.ndarray] | None = None
    if first:
        # 2. bisection between the last safe and the first colliding radius, for the directions
        #    with the smallest colliding radii at once
        top = sorted(first, key=lambda d: radii[d, first[d]])[:12]
        lo = np.array([radii[d, first[d] - 1] if first[d] > 0 else 0.0 for d in top])
        hi = np.array([radii[d, first[d]] for d in top])
        D = cand[top]
        for _ in range(8):
            if used + len(top) > budget:
                break
            mid = 0.5 * (lo + hi)
            out = screen(D, mid)
            hit = np.array([x[0] < 1.0 for x in out])
            hi, lo = np.where(hit, mid, hi), np.where(hit, lo, mid)
        k = int(np.argmin(hi))
        found = (float(hi[k]), D[k])
        # 3. random local refinement of the best direction at a slightly smaller radius
        r0, d0 = found
        while used + 16 <= budget:
            r_try = 0.97 * r0
            trial = d0[None] + 0.3 * rng.normal(size=(16,) + d0.shape)
            out = screen(trial, np.full(16, r_try))
            hits = [k for k, x in enumerate(out) if x[0] < 1.0]
            if not hits:
                break
            r0, d0 = r_try, _unit_blocks(trial[hits[0]])
        found = (r0, d0)
    cex = None
    if found is not None:
        r0, d0 = found
        P, V = states(_unit_blocks(d0)[None], np.array([r0]))
        cex = confirm(model, P[0], V[0], tf, thr, r0)
        used += 1
    return Falsification(
        cex.radius if (cex is not None and cex.confirmed) else None,
        float(r_max),
        cex,
        tuple(samples),
        used,
        float(tf),
        float(thr),
    )


def confirm(
    model: Formation, P: np.ndarray, V: np.ndarray, tf: float, threshold: float, radius: float
) -> Counterexample:
    """Re-simulate one initial state with the project's DOP853 simulator at rtol 1e-11 and check
    the smallest distance between any two agents on dense samples (and the simulator's own
    between-steps check on the sensing edges)."""
    import dataclasses

    from scipy.spatial.distance import pdist

    from ..model.simulate import simulate
    from ..spec import Spec

    spec = model.spec
    idx = model.traj.index
    agents = []
    for a in spec.agents:
        k = idx[a.id]
        if a.is_leader:
            agents.append(a)
            continue
        agents.append(
            dataclasses.replace(
                a,
                position=tuple(float(x) for x in P[k]),
                velocity=tuple(float(x) for x in V[k]),
            )
        )
    s2 = Spec(spec.name, spec.description, spec.motion, tuple(agents), spec.source_sha256)
    res = simulate(
        s2, tf, samples=int(200 * tf) + 1, rtol=CONFIRM_RTOL, atol=CONFIRM_ATOL,
        collision_distance=threshold, on_collision="stop",
    )  # fmt: skip
    ids = res.ids
    iu = np.triu_indices(len(ids), 1)
    best, t_best, pair = np.inf, 0.0, None
    if res.p is not None:
        for k, p in enumerate(res.p):
            d = pdist(p)
            m = int(np.argmin(d))
            if d[m] < best:
                best, t_best, pair = float(d[m]), float(res.t[k]), (ids[iu[0][m]], ids[iu[1][m]])
    kind = "collision"
    if res.meeting is not None and res.meeting.distance <= best:
        best, t_best, pair = res.meeting.distance, res.meeting.t, (res.meeting.i, res.meeting.j)
    if res.diverged:
        kind = "diverges"
    ok = res.diverged or res.meeting is not None or best < threshold
    pos = {a.id: tuple(float(x) for x in P[idx[a.id]]) for a in spec.followers}
    vel = {a.id: tuple(float(x) for x in V[idx[a.id]]) for a in spec.followers}
    return Counterexample(
        float(radius), pos, vel, kind, pair, t_best, float(best), float(threshold), bool(ok)
    )
