"""Validated route for similarity motions with a time-varying (sinusoidal) scale and any
translation (issue #25 item 1): breathing-pyramid and held-out breathing/translating specs are
CERTIFIED, and every envelope, certified time and distance bound holds against an INDEPENDENT
inertial-frame simulation written here from the paper's equations.

The reference integrates the paper's closed loop in the inertial frame (eqs. [eq:states_f],
[eq:ui]): p_i'' = u_i with

    u_i = sum_{j in N_i} [ -kp_i pi(g_ij) p*_ij + kd_i (v_ij - v*_ij) ] + u*_i,   u_1 = u*_1,

p*_i(t) = c(t) + s(t) R(t)^T p^0_i, R(t) = exp(w t [a]x), s(t) = mean + amplitude sin(f t + phase)
(spec.Scale, f in rad/s), c(t) = value + velocity t + amplitude sin(f_c t + phase_c) componentwise,
and v*, u* their exact derivatives (written out below), with scipy's DOP853 at rtol 1e-10.  It
shares no code with bearcert beyond reading the spec's numbers.
"""

from __future__ import annotations

import dataclasses
import math

import bearcert
import numpy as np
import pytest
from bearcert.status import Verdict
from scipy.integrate import solve_ivp

from .validated_shapes import reference_levels

BREATHING = "breathing-pyramid"


# ------------------------------------------------------------------ the independent reference
def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], float)


def _desired(spec):
    """t (array (T,)) -> (p*, v*, u*) (T, n, 3) each, from the spec's numbers (the formulas of the
    module docstring)."""
    m = spec.motion
    a = np.asarray(m.axis, float) / np.linalg.norm(m.axis)
    K = _skew(a)
    w = float(m.rate)
    P0 = np.array([ag.desired for ag in spec.agents], float)
    P0K, P0KK = P0 @ K.T, P0 @ (K @ K).T  # rows K p0_i, K^2 p0_i
    sc, tr = m.scale, m.translation
    val, vel = np.asarray(tr.value, float), np.asarray(tr.velocity, float)
    amp_c = np.asarray(tr.amplitude, float)

    def at(t):
        t = np.atleast_1d(np.asarray(t, float))[:, None, None]
        # R(t)^T p0 = exp(-w t K) p0 = p0 - sin(w t) K p0 + (1 - cos(w t)) K^2 p0 (Rodrigues)
        sn, cs = np.sin(w * t), np.cos(w * t)
        q = P0 - sn * P0K + (1 - cs) * P0KK
        dq = -w * (cs * P0K - sn * P0KK)  # = -w K R^T p0
        ddq = w * w * (cs * P0KK + sn * P0K)  # = w^2 K^2 R^T p0
        ph = sc.frequency * t + sc.phase
        s0 = sc.mean + sc.amplitude * np.sin(ph)
        s1 = sc.amplitude * sc.frequency * np.cos(ph)
        s2 = -sc.amplitude * sc.frequency**2 * np.sin(ph)
        pc = tr.frequency * t + tr.phase
        c0 = val + vel * t + amp_c * np.sin(pc)
        c1 = vel + amp_c * tr.frequency * np.cos(pc)
        c2 = -amp_c * tr.frequency**2 * np.sin(pc)
        p = c0 + s0 * q
        v = c1 + s1 * q + s0 * dq
        u = c2 + s2 * q + 2 * s1 * dq + s0 * ddq
        return p, v, u

    return at


def _fast_rhs(spec, ia: list, ib: list, leader: int):
    """The closed loop's right-hand side (module docstring) in plain Python floats: a few agents
    make numpy's per-call overhead dominate.  y = (p_1..p_n, v_1..v_n)."""
    m = spec.motion
    ax = [float(x) for x in m.axis]
    nrm = math.sqrt(sum(x * x for x in ax))
    a = [x / nrm for x in ax]
    w = float(m.rate)
    sc, tr = m.scale, m.translation
    P0 = [[float(x) for x in ag.desired] for ag in spec.agents]
    n = len(P0)

    def cross(x, y):
        return (x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0])

    K1 = [cross(a, p) for p in P0]  # K p0 = a x p0
    K2 = [cross(a, q) for q in K1]  # K^2 p0
    amp_c = [float(x) for x in tr.amplitude]
    velc = [float(x) for x in tr.velocity]
    owner = [spec.agents[i] for i in ia]  # edge (i, j) acts on agent i
    kpe = [float(ag.kp) for ag in owner]
    kde = [float(ag.kd) for ag in owner]

    def rhs(t, y):
        sn, cs = math.sin(w * t), math.cos(w * t)
        ph = sc.frequency * t + sc.phase
        sp, cp = math.sin(ph), math.cos(ph)
        s0 = sc.mean + sc.amplitude * sp
        s1 = sc.amplitude * sc.frequency * cp
        s2 = -sc.amplitude * sc.frequency**2 * sp
        pc = tr.frequency * t + tr.phase
        c1 = [velc[c] + tr.frequency * math.cos(pc) * amp_c[c] for c in range(3)]
        c2 = [-(tr.frequency**2) * math.sin(pc) * amp_c[c] for c in range(3)]
        ps, vs, us = [], [], []
        for i in range(n):
            q = [P0[i][c] - sn * K1[i][c] + (1 - cs) * K2[i][c] for c in range(3)]
            dq = [-w * (cs * K1[i][c] - sn * K2[i][c]) for c in range(3)]
            ddq = [w * w * (cs * K2[i][c] + sn * K1[i][c]) for c in range(3)]
            ps.append([s0 * q[c] for c in range(3)])  # p* - c(t)
            vs.append([c1[c] + s1 * q[c] + s0 * dq[c] for c in range(3)])
            us.append([c2[c] + s2 * q[c] + 2 * s1 * dq[c] + s0 * ddq[c] for c in range(3)])
        u = [list(x) for x in us]
        for e in range(len(ia)):
            i, j = ia[e], ib[e]
            g = [y[3 * j + c] - y[3 * i + c] for c in range(3)]
            r = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
            g = [x / r for x in g]
            pst = [ps[j][c] - ps[i][c] for c in range(3)]
            gp = g[0] * pst[0] + g[1] * pst[1] + g[2] * pst[2]
            o = 3 * n
            for c in range(3):
                dv = (y[o + 3 * j + c] - y[o + 3 * i + c]) - (vs[j][c] - vs[i][c])
                u[i][c] += -kpe[e] * (pst[c] - g[c] * gp) + kde[e] * dv
        u[leader] = us[leader]
        return np.array(y[3 * n :].tolist() + [x for r in u for x in r])

    return rhs


RESOLUTION = 1e-10  # the reference resolves errors down to ~1e-10 x the size of its states (below)


def reference(spec, tf: float, dt: float = 0.01):
    """Independent inertial-frame run on [0, tf] sampled every dt: t, {edge: ||x~_ij(t)||},
    {pair (a, b): ||p_a - p_b||} for every pair of agents, and its floor: the edge errors are
    differences of absolute states, integrated at rtol 1e-10, so values below
    RESOLUTION x (1 + max |state|) are its noise (measured on a held-out spec with states of
    size ~7: edge errors of 2e-11 on [250, 320] s, where the certified envelope had decayed to
    1e-21; the floor there is 8e-10)."""
    ids = [ag.id for ag in spec.agents]
    k = {aid: q for q, aid in enumerate(ids)}
    n = len(ids)
    desired = _desired(spec)
    p0s, v0s, _ = (x[0] for x in desired(0.0))
    pos = np.array(
        [ag.position if ag.position is not None else p0s[k[ag.id]] for ag in spec.agents], float
    )
    vel = np.array(
        [ag.velocity if ag.velocity is not None else v0s[k[ag.id]] for ag in spec.agents], float
    )
    edges = [(ag.id, j) for ag in spec.agents for j in ag.neighbors]
    ia = np.array([k[i] for i, _ in edges])
    ib = np.array([k[j] for _, j in edges])
    leader = k[spec.leader.id]

    rhs = _fast_rhs(spec, [k[i] for i, _ in edges], [k[j] for _, j in edges], leader)
    t = np.arange(0.0, tf + dt / 2, dt)
    sol = solve_ivp(
        rhs, (0.0, t[-1]), np.concatenate([pos.ravel(), vel.ravel()]), t_eval=t,
        method="DOP853", rtol=1e-10, atol=1e-12,
    )  # fmt: skip
    assert sol.success, sol.message
    P = sol.y[: 3 * n].T.reshape(-1, n, 3)
    V = sol.y[3 * n :].T.reshape(-1, n, 3)
    ps, vs, _ = desired(t)
    Pe, Ve = P - ps, V - vs
    err = {}
    for (i, j), a, b in zip(edges, ia, ib):
        x = np.concatenate([Pe[:, b] - Pe[:, a], Ve[:, b] - Ve[:, a]], axis=1)
        err[(i, j)] = np.linalg.norm(x, axis=1)
    dist = {
        (ids[a], ids[b]): np.linalg.norm(P[:, b] - P[:, a], axis=1)
        for a in range(n) for b in range(a + 1, n)
    }  # fmt: skip
    floor = RESOLUTION * (1.0 + float(np.abs(sol.y).max()))
    return t, err, dist, floor


def _exact_local_rate(kp, kd, ds, w, axis) -> float:
    """-max Re eig of [[wK, I], [-kp S, wK - kd m I]] (the rotating frame's linearisation: the
    scale does not enter it), computed here."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = _skew(a)
    S = sum(np.eye(3) - np.outer(d, d) / (np.asarray(d) @ d) for d in map(np.asarray, ds))
    B = np.block([[w * K, np.eye(3)], [-kp * S, w * K - kd * len(ds) * np.eye(3)]])
    return -float(np.max(np.linalg.eigvals(B).real))


def simulated_time(err: np.ndarray, t: np.ndarray, target: float) -> float | None:
    """The time after which the sampled error stays below target (None: not by the end)."""
    above = np.nonzero(err > target)[0]
    if len(above) == 0:
        return 0.0
    if above[-1] + 1 >= len(t):
        return None
    return float(t[above[-1] + 1])


def check_against_reference(spec, cert, tf: float, ratio: float | None = 5.0) -> dict:
    """Every envelope, certified time and the minimum distance of ``cert`` against the
    independent run on [0, tf]; returns measurements {edge: (rate, exact, Tcert, Tsim)}."""
    v = cert.validated
    t, err, dist, floor = reference(spec, tf)
    level = reference_levels(spec, err)
    p0 = {a.id: np.array(a.desired, float) for a in spec.agents}
    out = {}
    for fid, f in v.followers.items():
        ag = spec.agent(fid)
        exact = _exact_local_rate(
            float(ag.kp), float(ag.kd), [p0[j] - p0[fid] for j in ag.neighbors],
            spec.motion.rate, spec.motion.axis,
        )  # fmt: skip
        for e in f.envelopes:
            x = err[e.edge]
            assert abs(e.x0 - x[0]) <= 1e-8 * (1 + x[0]), (e.edge, e.x0, x[0])
            assert np.all(x <= v.envelope(e.edge, t) * (1 + 1e-9) + floor), e.edge
            assert np.all(x <= e.constant * np.exp(-e.rate * t) * (1 + 1e-9) + floor), e.edge
            assert e.level <= level[fid] * (1 + 1e-12), (e.edge, e.level, level[fid])
            times = {}
            for frac, Tc in e.time_to.items():
                assert Tc is not None, (e.edge, frac)
                target = float(frac) * level[fid]
                assert np.all(x[t >= Tc] <= target * (1 + 1e-9)), (e.edge, frac, Tc)
                Ts = simulated_time(x, t, target)
                if ratio is not None:  # tightness (None: soundness only, the ratio recorded)
                    assert Ts is not None and Tc <= ratio * max(Ts, 1e-9), (e.edge, frac, Tc, Ts)
                times[frac] = (Tc, Ts)
            out[e.edge] = (e.rate, exact, times)
    assert min(float(d.min()) for d in dist.values()) >= v.min_distance > 0
    return out


# ------------------------------------------------------------------ breathing-pyramid
@pytest.fixture(scope="module")
def breathing():
    spec = bearcert.examples.load(BREATHING)
    cert = bearcert.certify(spec, tf=30.0)
    return spec, cert


def test_breathing_pyramid_is_certified_by_the_validated_route(breathing) -> None:
    _spec, cert = breathing
    assert cert.verdict is Verdict.CERTIFIED, (cert.reasons, cert.validated.summary)
    assert cert.validated.ok
    assert not [r for r in cert.rests_on if "hypothesis_H" in r.id]


def test_breathing_pyramid_envelopes_hold_over_five_scale_periods(breathing) -> None:
    """Five periods of the scale (2 pi / 0.2 rad/s each: 157 s): every envelope, every certified
    time reached by then, the every-pair distance bound; certified times within 5x."""
    spec, cert = breathing
    period = 2 * math.pi / spec.motion.scale.frequency  # frequency in rad/s (spec.Scale)
    check_against_reference(spec, cert, 5 * period)


def test_breathing_pyramid_says_the_scale_varies_in_every_output(breathing, tmp_path) -> None:
    """The verdict's notes, the JSON and the report name the time-varying scale, its range
    [mean - |amplitude|, mean + |amplitude|] = [1.2, 1.8] and the claims it adds."""
    from bearcert.output.report import write_certificate_report

    _spec, cert = breathing
    v = cert.validated
    assert v.scale_range == (1.2, 1.8) and v.varying_scale
    assert "s(t) in [1.2, 1.8]" in v.summary
    note = next(n for n in cert.notes if "time-varying scale" in n)
    assert "s_min = 1.2" in note and "breathing.scale_caps" in note
    doc = v.to_json()
    assert doc["scale"]["s_min"] == 1.2 and doc["scale"]["s_max"] == 1.8
    assert any(st["step"].startswith("1b time-varying scale") for st in doc["steps"])
    write_certificate_report(cert, tmp_path / "b.md", "bearcert certify --example " + BREATHING)
    md = (tmp_path / "b.md").read_text()
    assert "Scale: time-varying scale s(t) in \\[1.2, 1.8\\]" in md, md[:2000]
    assert "1b time-varying scale" in md


def test_constant_scale_certificate_says_nothing_about_a_scale() -> None:
    from bearcert.certificate.validated import STEPS, ValidatedCertificate

    v = ValidatedCertificate(True, "every follower entered its certified caps by t = 1 s")
    assert v.scale_text() is None and not v.varying_scale
    assert v.to_json()["scale"] is None and v.steps() == STEPS


def test_rests_on_lists_a_breathing_claim_that_is_not_proven(breathing, monkeypatch) -> None:
    """The route's verdict depends on breathing.* (DEPENDS_ON_FOR_VARYING_SCALE): were one of them
    not machine-checked, rests_on would list it and the verdict could not be CERTIFIED."""
    from bearcert.certificate.dependencies import rests_on
    from bearcert.certificate.verdict import with_open_claims
    from bearcert.proofs_check import status

    _spec, cert = breathing
    assert [r.id for r in rests_on(cert.hypotheses, cert.validated) if "breathing" in r.id] == []
    known = dict(status.KNOWN)
    known["breathing.scale_caps"] = ("undecided", "open", "undecided (test)")
    monkeypatch.setattr(status, "KNOWN", known)
    rests = rests_on(cert.hypotheses, cert.validated)
    assert "breathing.scale_caps" in [r.id for r in rests]
    verdict, _reasons = with_open_claims(cert.verdict, cert.reasons, rests)
    assert verdict is not Verdict.CERTIFIED


@pytest.mark.slow
def test_breathing_pyramid_certified_times_hold_past_the_last_one(breathing) -> None:
    """The same on [0, 1.1 x the largest certified time to 0.1%] (past five periods)."""
    spec, cert = breathing
    period = 2 * math.pi / spec.motion.scale.frequency
    last = max(e.time_to["0.001"] for f in cert.validated.followers.values() for e in f.envelopes)
    check_against_reference(spec, cert, max(5 * period, 1.1 * last))


# ------------------------------------------------------------------ held-out specs (built here)
HELD_OUT = {
    # slower scale with a phase and a negative amplitude, a sinusoidal translation, a tilted axis,
    # a DAG with two-neighbour followers, a moving leader
    "breathe-translate": """
name = "held-out-breathe-translate"
[motion]
rotation = { axis = [1, 1, 2], rate = -0.3 }
scale = { kind = "sinusoidal", mean = 2.0, amplitude = -0.5, frequency = 0.5, phase = 1.0 }
translation = { kind = "sinusoidal", value = [1, -2, 3], amplitude = [0.5, 0, 0.2], frequency = 0.3, phase = 0.4 }
[[agent]]
id = 1
desired = [0, 0, 0]
velocity = [0.05, 0, 0]
[[agent]]
id = 2
neighbors = [1]
kp = 2.0
kd = 6.0
desired = [1, 0, 0]
position = [2.6, -1.7, 3.3]
velocity = [0.1, 0, -0.1]
[[agent]]
id = 3
neighbors = [1, 2]
kp = 1.0
kd = 4.0
desired = [0, 1, 0.5]
position = [1.2, 0.2, 4.1]
[[agent]]
id = 4
neighbors = [2, 3]
kp = 1.0
kd = 4.0
desired = [1, 1, -0.5]
position = [3.1, 0.3, 1.9]
velocity = [0, 0.2, 0]
""",
    # the scale breathes faster (2 rad/s, +-40%) than the loop converges; a far linear translation
    "fast-breathing": """
name = "held-out-fast-breathing"
[motion]
rotation = { axis = [0, 1, 0], rate = 0.5 }
scale = { kind = "sinusoidal", mean = 1.0, amplitude = 0.4, frequency = 2.0, phase = -0.6 }
translation = { kind = "linear", value = [10, 0, -5], velocity = [0.2, -0.1, 0.3] }
[[agent]]
id = 1
desired = [0, 0, 0]
[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 8.0
desired = [0.7, 0, 0.7]
position = [10.9, 0.3, -4.2]
velocity = [0, 0, 0]
[[agent]]
id = 3
neighbors = [2]
kp = 3.0
kd = 8.0
desired = [0, 1, 0]
position = [9.8, 1.2, -5.3]
""",
}


def _held_out(name: str) -> None:
    spec = bearcert.parse_spec(HELD_OUT[name])
    cert = bearcert.certify(spec, tf=10.0)
    assert cert.verdict is Verdict.CERTIFIED, (cert.reasons, cert.validated.summary)
    v = cert.validated
    period = 2 * math.pi / spec.motion.scale.frequency
    last = max(e.time_to["0.001"] for f in v.followers.values() for e in f.envelopes)
    tf = max(5 * period, 1.1 * last)
    check_against_reference(spec, cert, tf)


@pytest.mark.slow
def test_held_out_breathing_translating_spec_is_certified_and_sound() -> None:
    _held_out("breathe-translate")


@pytest.mark.slow
def test_held_out_fast_breathing_spec_is_certified_and_sound() -> None:
    _held_out("fast-breathing")


def _vec(v) -> str:
    return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"


def random_breathing_spec(rng, k: int) -> str:
    """A seeded held-out spec: 3-4 agents, a random DAG (1-2 earlier neighbours), gains inside
    the Section 4 conditions, a sinusoidal scale (amplitude up to 60% of the mean, either sign,
    frequency 0.1-1.5 rad/s), a linear or sinusoidal translation, a tilted rotation axis, and
    initial velocities off the desired ones by up to 0.05-1."""
    n = rng.choice([3, 4])
    mean = rng.uniform(1.0, 3.0)
    amp = rng.choice([-1, 1]) * rng.uniform(0.1, 0.6) * mean
    freq = rng.choice([0.1, 0.3, 0.8, 1.5])
    axis, rate = [rng.uniform(-1, 1) for _ in range(3)], rng.uniform(-0.6, 0.6)
    val = _vec([rng.uniform(-5, 5) for _ in range(3)])
    if rng.random() < 0.5:
        tr = f'{{ kind = "linear", value = {val}, velocity = {_vec([rng.uniform(-0.3, 0.3) for _ in range(3)])} }}'
    else:
        a3 = _vec([rng.uniform(0, 1) for _ in range(3)])
        tr = f'{{ kind = "sinusoidal", value = {val}, amplitude = {a3}, frequency = {rng.uniform(0.1, 1):.3f}, phase = {rng.uniform(0, 3):.3f} }}'
    lines = [
        f'name = "held-out-random-{k}"', "[motion]",
        f"rotation = {{ axis = {_vec(axis)}, rate = {rate:.3f} }}",
        f'scale = {{ kind = "sinusoidal", mean = {mean:.3f}, amplitude = {amp:.3f}, frequency = {freq}, phase = {rng.uniform(-3, 3):.3f} }}',
        f"translation = {tr}",
    ]  # fmt: skip
    pts = [[0.0, 0.0, 0.0]]
    while len(pts) < n:
        p = [rng.uniform(-1.5, 1.5) for _ in range(3)]
        if min(math.dist(p, q) for q in pts) > 0.6:
            pts.append(p)
    pert = rng.choice([0.05, 0.2, 0.5, 1.0])
    for i in range(n):
        lines += ["[[agent]]", f"id = {i + 1}", f"desired = {_vec(pts[i])}"]
        if i == 0:
            continue
        nb = sorted(rng.sample(range(1, i + 1), min(i, rng.choice([1, 2]))))
        m = len(nb)
        kd = rng.uniform(1.5 / m, 8.0 / m)
        kp = rng.uniform(0.3, 0.95) * (4 / m - 4 / (kd * kd * m**3))
        lines += [f"neighbors = {nb}", f"kp = {kp:.3f}", f"kd = {kd:.3f}"]
        lines += [f"velocity = {_vec([rng.uniform(-pert, pert) for _ in range(3)])}"]
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_random_held_out_breathing_specs_are_sound() -> None:
    """Six seeded held-out specs (measured: all six CERTIFIED in 79 s; worst certified / simulated
    time per spec 2.5x to 10x, the larger ratios from the compositional rate rule r_i <= r_j: a
    fast follower of a slow parent gets the parent's rate, the same with a constant scale): every certified envelope, time and distance holds against the independent reference
    over max(5 scale periods, 1.1 x the last certified time), at most 800 s."""
    import random

    rng = random.Random(2512)
    certified = 0
    for k in range(6):
        spec = bearcert.parse_spec(random_breathing_spec(rng, k))
        cert = bearcert.certify(spec, tf=10.0)
        if cert.verdict is not Verdict.CERTIFIED:
            continue
        certified += 1
        v = cert.validated
        period = 2 * math.pi / spec.motion.scale.frequency
        last = max(e.time_to["0.001"] for f in v.followers.values() for e in f.envelopes)
        out = check_against_reference(spec, cert, min(max(5 * period, 1.1 * last), 800.0), None)
        ratios = [tc / max(ts or 1e-9, 1e-9) for *_, tt in out.values() for tc, ts in tt.values()]
        worst = max(ratios)
        print(f"{spec.name}: CERTIFIED, sound; certified / simulated times <= {worst:.3g}")
    assert certified >= 4  # non-vacuous (measured: 6 of 6)


# ------------------------------------------------------------------ refusals
def test_scale_not_bounded_away_from_zero_is_an_input_error(tmp_path, capsys) -> None:
    from bearcert.cli import main

    text = bearcert.examples.text(BREATHING).replace("amplitude = 0.3", "amplitude = -1.5")
    path = tmp_path / "zero-scale.toml"
    path.write_text(text)
    assert main(["certify", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "motion.scale.amplitude" in err and "Traceback" not in err


def test_route_names_the_reason_when_s_min_is_not_positive() -> None:
    """A model built in code (not through spec.py, which refuses it) gets a named reason from
    ``applicable``, not a crash."""
    from bearcert.certificate.validated import applicable
    from bearcert.model.formation import Formation

    spec = bearcert.examples.load(BREATHING)
    sc = dataclasses.replace(spec.motion.scale, amplitude=1.5)  # mean 1.5: s_min = 0
    spec0 = dataclasses.replace(spec, motion=dataclasses.replace(spec.motion, scale=sc))
    why = applicable(Formation(spec0))
    assert why is not None and "mean - |amplitude| = 0" in why and "\n" not in why
    assert applicable(Formation(spec)) is None


# ------------------------------------------------------------------ the system and its claims
def _phase_system():
    from fractions import Fraction as Fr

    from bearcert.model.validated.system import FormationSystem, SinusoidalScale

    par = [[0], [0, 1], [2]]
    d = [[(0, 1, 0)], [(Fr(1, 2), -1, 0), (Fr(1, 2), -2, 0)], [(1, -1, Fr(1, 3))]]
    sc = SinusoidalScale.of(1.5, 0.3, 0.2, 0.7)
    return FormationSystem(par, [3, 1.5, 3], [10, 5, 10], d, 1, 0.4, (0, 0, 1), scale=sc), par, d


def _field_here(Z, par, d):
    """The rotating-frame field with s = 1.5 + 0.3 sigma (docs/validated note section 1b), here."""
    s = 1.5 + 0.3 * Z[-2]
    om = np.array([0, 0, 0.4])
    out = np.zeros_like(Z)
    for i, (kp, kd) in enumerate(((3, 10), (1.5, 5), (3, 10))):
        y, u = Z[6 * i : 6 * i + 3], Z[6 * i + 3 : 6 * i + 6]
        acc = np.zeros(3)
        for j, dv in zip(par[i], d[i]):
            yj = np.zeros(3) if j == 0 else Z[6 * (j - 1) : 6 * (j - 1) + 3]
            uj = np.zeros(3) if j == 0 else Z[6 * (j - 1) + 3 : 6 * j]
            q = s * np.array([float(x) for x in dv]) + yj - y
            acc += kp * (np.eye(3) - np.outer(q, q) / (q @ q)) @ (yj - y) + kd * (uj - u)
        out[6 * i : 6 * i + 3] = np.cross(om, y) + u
        out[6 * i + 3 : 6 * i + 6] = np.cross(om, u) + acc
    out[-2], out[-1] = 0.2 * Z[-1], -0.2 * Z[-2]
    return out


def test_phase_system_field_jacobian_and_taylor_series() -> None:
    from bearcert.model.validated.interval import Interval

    S, par, d = _phase_system()
    assert S.n == 6 * 3 + 2 and S.nz == 18
    Z = 0.2 * np.cos(np.arange(S.n) * 1.7)  # a fixed, generic state
    Z[-2], Z[-1] = math.sin(0.9), math.cos(0.9)
    ref = _field_here(Z, par, d)
    assert np.allclose(S.f(Z), ref, rtol=0, atol=1e-14)
    box = S.f_interval(Interval.point(Z))
    assert np.all(box.lo <= ref + 1e-14) and np.all(ref - 1e-14 <= box.hi)
    h = 1e-6
    fd = np.array([(_field_here(Z + h * e, par, d) - _field_here(Z - h * e, par, d)) / (2 * h)
                   for e in np.eye(S.n)]).T  # fmt: skip
    assert np.allclose(S.jac(Z), fd, atol=1e-8)
    Z0 = np.zeros(S.n)
    Z0[-2], Z0[-1] = math.sin(0.9), math.cos(0.9)
    assert np.allclose(S.jac(Z0), S.linearisation(), atol=1e-14)  # dh/dsigma = 0 at Z = 0
    X, Xf = S.taylor(Z, 16), S.taylor_fast(Z, 16)
    assert np.allclose(X, Xf, rtol=1e-12, atol=1e-12)
    tau = 0.05
    sol = solve_ivp(lambda t, z: _field_here(z, par, d), (0, tau), Z, method="DOP853",
                    rtol=1e-13, atol=1e-14)  # fmt: skip
    assert np.allclose(sum(X[m] * tau**m for m in range(17)), sol.y[:, -1], atol=1e-12)


def test_region_box_keeps_the_phase_exact() -> None:
    """bearcert region's box of initial states (certificate/region.py) widens the errors by r and
    keeps the phase states (sin, cos)(phase) exactly: widening them would let s(t) leave the
    spec's sinusoid (sigma outside [-1, 1] or a shifted phase)."""
    from bearcert.certificate.region import _initial_set
    from bearcert.model.formation import Formation

    model = Formation(bearcert.examples.load(BREATHING))
    for around in ("desired", "initial"):
        data = _initial_set(model, around, 0.25)
        nz = data.system.nz
        assert data.Z0.lo.shape == (nz + 2,)
        ph = (math.sin(0.0), math.cos(0.0))  # breathing-pyramid: phase 0
        for c in range(2):
            assert data.Z0.lo[nz + c] <= ph[c] <= data.Z0.hi[nz + c]
            assert data.Z0.hi[nz + c] - data.Z0.lo[nz + c] < 1e-15
        width = data.Z0.hi[:nz] - data.Z0.lo[:nz]
        assert np.all(width >= 0.5) and np.all(width < 0.5 + 1e-6)


def test_phase_initial_state_has_the_scale_rate_term() -> None:
    """u_i(0) = (v_i - v_0) + s(0) w a x b - s'(0) b and Z(0) ends with (sin, cos)(phase)."""
    S, _par, _d = _phase_system()
    b = S.base_shape()
    pos = [[0, 0, 0]] + [[float(x) for x in bi] for bi in b[1:]]  # the shape itself
    vel = [[0, 0, 0]] * 4
    Z0 = S.initial_state(pos, vel, as_interval=True)
    s0 = 1.5 + 0.3 * math.sin(0.7)
    s1 = 0.3 * 0.2 * math.cos(0.7)
    for i in range(1, 4):
        bi = np.array([float(x) for x in b[i]])
        e = bi - s0 * bi
        u = s0 * np.cross([0, 0, 0.4], bi) - s1 * bi
        lo, hi = Z0.lo[6 * (i - 1) : 6 * i], Z0.hi[6 * (i - 1) : 6 * i]
        want = np.concatenate([e, u])
        assert np.all(lo <= want + 1e-14) and np.all(want - 1e-14 <= hi)
    assert Z0.lo[-2] <= math.sin(0.7) <= Z0.hi[-2] and Z0.lo[-1] <= math.cos(0.7) <= Z0.hi[-1]


def test_breathing_claims_are_proven_and_their_mutation_is_not() -> None:
    from bearcert.proofs_check.claims import breathing
    from bearcert.proofs_check.claims._symbols import finish
    from bearcert.proofs_check.core import ARGUED, PROVEN
    from bearcert.proofs_check.runner import run_checks

    for r in run_checks(["breathing.error_equations", "breathing.scale_caps"]):
        assert r.outcome is not None and r.outcome.status == PROVEN, r.check.id
    assert finish(breathing.scale_caps_steps(sign=-1), "").status not in (PROVEN, ARGUED)
