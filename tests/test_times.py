"""Time to converge in ``rates`` and ``simulate`` (#14 item 2): certified from the cascade
envelopes, simulated from the closed-loop run; slowest follower first; text and JSON.

Reference values are closed forms computed here: for one exponential C exp(-r t) the time after
which it stays below f x0 is ln(C / (f x0)) / r; the paper-pyramid's initial edge error of
follower 2 is ||x~_21(0)|| = sqrt(3 + 1.16) (p_2(0) - p_2*(0) = (-1, 1, 1), v_2(0) - v_2*(0) =
(+-0.4, 1, 0) with v_2*(0) = w e_z x p_2*(0), w = 0.4)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import bearcert
import numpy as np
import pytest
from bearcert.certificate.times import (
    cascade_times,
    convergence_times,
    envelope_time,
    simulated_times,
)

from .helpers import assert_close


def test_envelope_time_single_exponential_closed_form():
    C, r, x0 = 7.5, 0.3, 2.0
    for frac in ("0.01", "0.001"):
        t = envelope_time(((r, math.log(C)),), x0, frac)
        ref = math.log(C / (float(frac) * x0)) / r
        assert ref <= t <= ref + 0.02, (t, ref)  # certified: never early; resolution 0.01 s


def test_envelope_time_two_terms_against_a_dense_grid():
    terms = ((0.5, math.log(40.0)), (0.05, math.log(0.3)))
    x0 = 1.0
    t = envelope_time(terms, x0, "0.01")
    grid = np.linspace(0.0, 400.0, 400001)
    f = 40.0 * np.exp(-0.5 * grid) + 0.3 * np.exp(-0.05 * grid)
    ref = grid[np.nonzero(f > 0.01 * x0)[0][-1] + 1]  # f is decreasing: the crossing
    assert ref - 1e-3 <= t <= ref + 0.02, (t, ref)
    # no positive rate: nothing certified; zero initial error: converged at once
    assert envelope_time(((0.0, 0.0),), 1.0, "0.01") is None
    assert envelope_time(((0.1, 0.0),), 0.0, "0.01") == 0.0


def test_cascade_times_of_paper_pyramid_follower2():
    from bearcert.certificate.ratecert import analyse_rates

    spec = bearcert.examples.load("paper-pyramid")
    _T, rows = analyse_rates(spec)
    times = cascade_times(spec, rows)
    (env,) = next(r for r in rows if r.agent == 2).envelopes
    ((r, lc),) = env.log_terms
    x0 = math.sqrt(3.0 + 1.16)
    for frac in ("0.01", "0.001"):
        ref = (lc - math.log(float(frac) * x0)) / r
        assert ref <= times[2][frac] <= ref + 0.02
    assert set(times) == {2, 3, 4}


@dataclass
class _Run:  # a closed-loop run as simulated_times reads it
    t: np.ndarray
    errors: dict

    def edge_error(self, i, j):
        return self.errors[(i, j)]


@dataclass
class _Agent:
    id: int
    neighbors: tuple


def test_simulated_times_and_not_reached():
    t = np.linspace(0.0, 10.0, 1001)
    run = _Run(t, {(2, 1): np.exp(-t), (3, 2): np.exp(-0.1 * t), (3, 1): np.exp(-2 * t)})
    sim = simulated_times(run, [_Agent(2, (1,)), _Agent(3, (2, 1))])
    # e^-t < 0.01 from t > ln 100 = 4.605: the first sample after the last one above
    assert_close(sim[2]["0.01"], 4.61, atol=1e-12, what="time to 1%")
    assert_close(sim[2]["0.001"], 6.91, atol=1e-12, what="time to 0.1%")
    assert sim[3] == {"0.01": None, "0.001": None}  # e^{-0.1 t} stays above 1% up to t = 10


def test_table_slowest_first_and_formation():
    cert = {2: {"0.01": 5.0, "0.001": 9.0}, 3: {"0.01": 20.0, "0.001": 30.0},
            4: {"0.01": 1.0, "0.001": 2.0}}  # fmt: skip
    sim = {2: {"0.01": 4.0, "0.001": 8.0}, 3: {"0.01": 3.0, "0.001": None},
           4: {"0.01": 1.0, "0.001": 1.5}}  # fmt: skip
    t = convergence_times(cert, None, [2, 3, 4], "test")
    assert [f.agent for f in t.followers] == [3, 2, 4]
    assert t.formation_certified == {"0.01": 20.0, "0.001": 30.0}
    assert t.formation_simulated is None
    t = convergence_times(cert, sim, [2, 3, 4], "test", tf=10.0)
    assert [f.agent for f in t.followers] == [3, 2, 4]  # 3 has not reached 0.1%: slowest
    assert t.formation_simulated == {"0.01": 4.0, "0.001": None}


def _cli(capsys, *argv):
    from bearcert.cli import main

    code = main(list(argv))
    return code, capsys.readouterr().out


def test_rates_cli_text_and_json(capsys):
    code, out = _cli(capsys, "rates", "--example", "paper-pyramid")
    assert "time to converge" in out and "formation" in out
    lines = out[out.index("time to converge") :].splitlines()
    assert lines[2].split()[0] == "4"  # the slowest follower first (rate 0.0456)
    code, out = _cli(capsys, "rates", "--example", "paper-pyramid", "--json")
    doc = json.loads(out)
    assert "schema_version" in doc
    ttc = doc["time_to_converge"]
    assert [f["id"] for f in ttc["followers"]] == [4, 3, 2]
    assert ttc["formation"]["certified"]["0.001"] == ttc["followers"][0]["certified"]["0.001"]
    assert "hypothesis H" in ttc["certified_from"]


@pytest.mark.parametrize("tf", ["6"])
def test_simulate_cli_says_not_reached(capsys, tf):
    code, out = _cli(capsys, "simulate", "--example", "paper-pyramid", "--tf", tf, "--json")
    doc = json.loads(out)
    ttc = doc["time_to_converge"]
    assert ttc["tf"] == float(tf)
    # within 6 s no follower of the paper's pyramid is at 0.1% (simulated 0.1% times are > 40 s)
    assert all(f["simulated"]["0.001"] is None for f in ttc["followers"])
    assert ttc["formation"]["simulated"]["0.001"] is None
    code, out = _cli(capsys, "simulate", "--example", "paper-pyramid", "--tf", tf)
    assert f"not reached by {tf} s" in out


def _levels_by_definition(x0: dict, neighbors: dict) -> dict:
    """E_i straight from the definition (issue #29.2): the explicit ancestor set of i by a
    breadth-first search, then the maximum over their edges (quadratic on a chain)."""
    out = {}
    for i in neighbors:
        if not neighbors[i]:
            continue
        anc, todo = {i}, [i]
        while todo:
            k = todo.pop()
            for j in neighbors[k]:
                if neighbors.get(j) and j not in anc:
                    anc.add(j)
                    todo.append(j)
        out[i] = max(x0[(k, j)] for k in anc for j in neighbors[k])
    return out


def test_reference_levels_linear_matches_the_definition_on_random_dags():
    """#29.2: the linear (parents-first) E_i equals the ancestor-set definition on seeded random
    DAGs (fixed seeds: the same graphs every run), with exact Fractions and with floats."""
    import random
    from fractions import Fraction

    from bearcert.certificate.times import reference_levels

    for seed in range(40):
        rnd = random.Random(seed)
        n = rnd.randint(2, 30)
        ids = list(range(1, n + 1))
        rnd.shuffle(ids)  # ids in no particular order: the order is the graph's, not the names'
        nbrs: dict = {ids[0]: ()}
        for k in range(1, n):
            m = rnd.randint(1, min(3, k))
            nbrs[ids[k]] = tuple(rnd.sample(ids[:k], m))
        x0 = {
            (i, j): Fraction(rnd.randint(0, 50), rnd.randint(1, 7)) for i in nbrs for j in nbrs[i]
        }
        if seed % 4 == 0:  # some followers start on their desired state
            x0 = {e: (v if rnd.random() < 0.6 else Fraction(0)) for e, v in x0.items()}
        keys = list(nbrs)
        rnd.shuffle(keys)  # the dict's order must not matter either
        shuffled = {k: nbrs[k] for k in keys}
        got = reference_levels(x0, shuffled)
        assert got == _levels_by_definition(x0, shuffled)
        assert list(got) == [k for k in keys if shuffled[k]]
        xf = {e: float(v) for e, v in x0.items()}
        assert reference_levels(xf, shuffled) == _levels_by_definition(xf, shuffled)


def test_reference_levels_deep_chain_has_no_recursion_limit():
    """A 20,000-agent chain 2 -> 1, 3 -> 2, ...: the largest error sits at the top (agent 2), so
    every follower's E_i is it; the old recursive version hit Python's recursion limit here."""
    from bearcert.certificate.times import reference_levels

    n = 20_000
    nbrs = {1: ()} | {i: (i - 1,) for i in range(2, n + 1)}
    x0 = {(i, i - 1): 1.0 / i for i in range(2, n + 1)}
    got = reference_levels(x0, nbrs)
    assert len(got) == n - 1
    assert all(v == 0.5 for v in got.values())
    x0[(n, n - 1)] = 3.0  # the bottom's own error counts for it only
    got = reference_levels(x0, nbrs)
    assert got[n] == 3.0 and got[n - 1] == 0.5
