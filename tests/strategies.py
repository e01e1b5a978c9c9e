"""Shared hypothesis strategies, built constructively (no filtering with assume).

``formations()`` draws a random leader-follower DAG (agent k senses 1..3 earlier agents), a
desired configuration with no two agents closer than 0.5, a motion (rotation axis and rate,
including 0; constant or sinusoidal scale; constant or linear translation), gains inside or
outside the admissible region (including just inside / just outside each boundary) and initial
conditions, and renders it as TOML text together with the facts the tests need.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from hypothesis import strategies as st


@dataclass(frozen=True)
class Formation:
    text: str
    ids: list[int]
    neighbors: dict[int, list[int]]
    gains: dict[int, tuple[Fraction, Fraction]]
    admissible: bool  # every follower's gains satisfy both inequalities
    rate: float


def kp_bound(kd: Fraction, m: int) -> Fraction:
    return Fraction(4, m) - Fraction(4) / (kd * kd * m**3)


@st.composite
def gains(draw, m: int, admissible: bool | None = None):
    """(kp, kd) as exact decimals; ``admissible`` None draws either side."""
    kd = Fraction(draw(st.integers(int(1000 / m) + 50, 20000)), 1000)  # kd > 1/m, three decimals
    bound = kp_bound(kd, m)
    side = (
        draw(st.sampled_from(["inside", "just-inside", "just-outside", "outside"]))
        if admissible is None
        else (
            draw(st.sampled_from(["inside", "just-inside"]))
            if admissible
            else draw(st.sampled_from(["just-outside", "outside"]))
        )
    )
    eps = Fraction(1, 10**6)
    if side == "inside":
        kp = Fraction(draw(st.integers(50, 900)), 1000) * bound
    elif side == "just-inside":
        kp = bound - eps
    elif side == "just-outside":
        kp = bound + eps
    else:
        kp = bound * Fraction(draw(st.integers(1100, 3000)), 1000)
    kp = Fraction(round(kp * 10**9), 10**9)  # nine decimals, exact in the TOML text
    if side == "just-inside" and kp >= bound:
        kp -= Fraction(1, 10**9)
    if side == "just-outside" and kp <= bound:
        kp += Fraction(1, 10**9)
    return kp, kd


@st.composite
def formations(
    draw,
    max_agents: int = 8,
    admissible: bool | None = True,
    allow_static: bool = True,
    max_neighbors: int = 3,
):
    n = draw(st.integers(2, max_agents))
    ids = (
        draw(st.permutations(list(range(1, n + 1))))
        if draw(st.booleans())
        else list(range(1, n + 1))
    )
    mult = draw(st.sampled_from([1, 7]))
    ids = [i * mult for i in ids]  # sometimes sparse labels
    # positions on a jittered grid: pairwise distances >= 0.5
    cells = draw(
        st.lists(
            st.tuples(st.integers(-3, 3), st.integers(-3, 3), st.integers(-3, 3)),
            min_size=n,
            max_size=n,
            unique=True,
        )
    )
    jitter = draw(st.lists(st.tuples(*[st.floats(-0.2, 0.2)] * 3), min_size=n, max_size=n))
    pos = [[round(float(c[q]) + j[q], 6) for q in range(3)] for c, j in zip(cells, jitter)]
    neighbors: dict[int, list[int]] = {ids[0]: []}
    for k in range(1, n):
        m = draw(st.integers(1, min(max_neighbors, k)))
        neighbors[ids[k]] = sorted(
            draw(st.lists(st.sampled_from(ids[:k]), min_size=m, max_size=m, unique=True))
        )
    g: dict[int, tuple[Fraction, Fraction]] = {}
    ok = True
    # admissible=None: half the time every follower is admissible, else exactly one is not
    bad = None if admissible is not False else draw(st.integers(1, n - 1))
    if admissible is None and draw(st.booleans()):
        bad = draw(st.integers(1, n - 1))
    for k in range(1, n):
        want = (k != bad) if admissible is None else (admissible if admissible else k != bad)
        kp, kd = draw(gains(len(neighbors[ids[k]]), want))
        g[ids[k]] = (kp, kd)
        ok &= kd > Fraction(1, len(neighbors[ids[k]])) and kp < kp_bound(kd, len(neighbors[ids[k]]))
    rate = (
        draw(st.sampled_from([0.0, 0.3, 0.5, 0.8, -0.4]))
        if allow_static
        else draw(st.sampled_from([0.3, 0.5, 0.8, -0.4]))
    )
    axis = draw(st.sampled_from([[0, 0, 1], [0, 1, 1], [1, 0, 2], [1, 1, 1]]))
    lines = ['name = "random"', "[motion]", f"rotation = {{ axis = {axis}, rate = {rate} }}"]
    if draw(st.booleans()):
        lines.append(
            'scale = { kind = "sinusoidal", mean = 1.5, amplitude = 0.3, frequency = 0.2 }'
        )
    if draw(st.booleans()):
        lines.append('translation = { kind = "linear", value = [0, 0, 0], velocity = [0.1, 0, 0] }')
    order = list(range(n))
    if draw(st.booleans()):
        order = draw(st.permutations(order))  # agents listed in any order
    for k in order:
        aid = ids[k]
        p = pos[k]
        lines += ["[[agent]]", f"id = {aid}", f"desired = [{p[0]!r}, {p[1]!r}, {p[2]!r}]"]
        if neighbors[aid]:
            kp, kd = g[aid]
            lines += [f"neighbors = {neighbors[aid]}", f"kp = {float(kp)!r}", f"kd = {float(kd)!r}"]
            off = draw(st.tuples(*[st.floats(-0.1, 0.1)] * 3))
            q = [round(p[r] + off[r], 6) for r in range(3)]
            lines.append(f"position = [{q[0]!r}, {q[1]!r}, {q[2]!r}]")
            lines.append("velocity = [0, 0, 0]")
    return Formation("\n".join(lines) + "\n", ids, neighbors, g, ok, rate)


def relabel(text: str, mapping: dict[int, int]) -> str:
    """The same formation with agent ids renamed (ids and neighbor lists)."""
    import re

    def ids_in(m):
        return (
            "[" + ", ".join(str(mapping[int(x)]) for x in m.group(1).split(",") if x.strip()) + "]"
        )

    out = re.sub(r"^id = (\d+)$", lambda m: f"id = {mapping[int(m.group(1))]}", text, flags=re.M)
    return re.sub(
        r"^neighbors = \[([^\]]*)\]$", lambda m: "neighbors = " + ids_in(m), out, flags=re.M
    )
