"""Length units of the validated route: the route runs on the formation measured in a unit L of
order its median desired sensing edge, with L an exact power of two (issue #24, "invariances
hold").

Why.  The closed loop of the paper (control law [eq:ui], double integrators) is equivariant under
a change of length unit: if (p(t), v(t)) solves it for the desired motion p*(t), then
(p(t)/L, v(t)/L) solves it for p*(t)/L with the same gains (kp_i multiplies a length to give an
acceleration, kd_i a velocity; the bearings g_ij and the projections pi_g do not change), so every
edge error and every distance scales by 1/L and every rate and time is unchanged (claim
``validated.scale_equivariance``).  The enclosure's step control and a few of its safeguards are
absolute numbers (a minimum scale of 1 in the Taylor step, a maximum error radius), so without a
unit the same formation drawn in millimetres and in kilometres was proven differently (the red
team: the paper example scaled by 1e-3 CERTIFIED, by 1e3 SUPPORTED).  Dividing by a power of two
is exact in binary floating point and in rationals, so the normalised spec is the exact image of
the user's, and multiplying the route's lengths back by L is exact as well (no rounding: the
safe-direction rounding of every exported number is kept).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["unit_of", "unit_of_spec", "normalized", "rescale"]


def unit_of_spec(spec) -> int:
    """The exponent k of the length unit L = 2**k of a spec: the power of two nearest (in log) to
    the median desired sensing-edge length at t = 0 (the lower median of the sorted lengths, so
    the choice is deterministic; 0 when some desired position is not given, e.g. an expression
    motion, or no length is positive and finite).  The median, not the shortest edge: a formation
    that mixes length scales (an edge of 1e-3 beside edges of 1) is proven in the unit of most of
    its edges, as it was before the unit existed (the red team's short-edge spec certified with
    k = 0 and not with k = -10)."""
    pts = {a.id: a.desired for a in spec.agents}
    s = abs(float(spec.motion.scale.mean))
    lengths = []
    for a in spec.agents:
        for j in a.neighbors:
            pa, pb = pts.get(a.id), pts.get(j)
            if pa is None or pb is None:
                return 0
            lengths.append(s * float(np.linalg.norm(np.subtract(pb, pa, dtype=float))))
    lengths = sorted(x for x in lengths if 0 < x < math.inf)
    if not lengths:
        return 0
    return int(round(math.log2(lengths[(len(lengths) - 1) // 2])))


def unit_of(model) -> int:
    """:func:`unit_of_spec` of a :class:`~bearcert.model.formation.Formation`."""
    return unit_of_spec(model.spec)


def _div(v, L: float):
    return None if v is None else tuple(float(x) / L for x in v)


def normalized(model):
    """(model in the unit L, k) with L = 2**k (module docstring); the model itself when k = 0."""
    k = unit_of(model)
    if k == 0:
        return model, 0
    from ..formation import Formation

    L = math.ldexp(1.0, k)
    spec = model.spec
    tr = spec.motion.translation
    motion = dataclasses.replace(
        spec.motion,
        translation=dataclasses.replace(
            tr,
            value=_div(tr.value, L),
            velocity=_div(tr.velocity, L),
            amplitude=_div(tr.amplitude, L),
        ),
    )
    agents = tuple(
        dataclasses.replace(
            a,
            desired=_div(a.desired, L),
            position=_div(a.position, L),
            velocity=_div(a.velocity, L),
        )
        for a in spec.agents
    )
    return Formation(dataclasses.replace(spec, motion=motion, agents=agents)), k


def _up(x, k: int):
    """x * 2**k, exact (a power-of-two scaling of a float; None stays None)."""
    return None if x is None else math.ldexp(float(x), k)


def rescale(result, k: int):
    """The route's result measured in the user's unit again: every length (envelope constants,
    initial edge errors and their reference levels, the enclosure's per-piece bounds, the every-
    pair and line-of-sight distances) times 2**k, exactly; rates and times are unchanged."""
    if k == 0:
        return result
    followers = {
        f: dataclasses.replace(
            fr,
            envelopes=tuple(
                dataclasses.replace(
                    e, constant=_up(e.constant, k), x0=_up(e.x0, k), level=_up(e.level, k)
                )
                for e in fr.envelopes
            ),
        )
        for f, fr in result.followers.items()
    }
    pieces = {e: tuple(_up(b, k) for b in bs) for e, bs in result.pieces_bound.items()}
    summary = result.summary
    if not result.ok:
        summary = f"{summary} (lengths in this reason in units of 2^{k} = {math.ldexp(1.0, k):g})"
    return dataclasses.replace(
        result,
        summary=summary,
        followers=followers,
        pieces_bound=pieces,
        min_distance=_up(result.min_distance, k),
        sight_radius=_up(result.sight_radius, k),
    )
