"""Issue #29 items 3, 7-11: what a new user of the CLI and of the Python API trips on."""

from __future__ import annotations

import math

import bearcert
import pytest
from bearcert.certificate.convergence import Convergence, classify, suggested_tf
from bearcert.cli import main
from hypothesis import given
from hypothesis import strategies as st

from .strategies import formations


def _hexagon() -> str:
    """A chain 2->1, 3->2, ..., 7->6 on a unit hexagon rotating about a tilted axis, kp = 1.8,
    kd = 1.5 (admissible for m = 1: kp < 4 - 4/kd^2 = 2.22); every follower starts off its
    desired position."""
    lines = ['name = "tilted-hexagon"', "[motion]", "rotation = { axis = [0.3, 0.2, 1], rate = 0.4 }",
             "[[agent]]", "id = 1", "desired = [0, 0, 0]"]  # fmt: skip
    for k in range(1, 7):
        a = 2 * math.pi * (k - 1) / 6
        d = [round(math.cos(a), 4), round(math.sin(a), 4), 0.0]
        p = [round(d[0] + 0.3 * math.sin(3 * k), 3), round(d[1] + 0.3 * math.cos(5 * k), 3),
             round(0.2 * math.sin(k), 3)]  # fmt: skip
        lines += ["[[agent]]", f"id = {k + 1}", f"neighbors = [{k}]", "kp = 1.8", "kd = 1.5",
                  f"desired = {d}", f"position = {p}"]  # fmt: skip
    return "\n".join(lines) + "\n"


HEXAGON = _hexagon()

CONSTANT_CHAIN = """
name = "translating-chain"
[motion]
translation = { kind = "linear", value = [0, 0, 0], velocity = [0.2, 0, 0] }
[[agent]]
id = 1
desired = [0, 0, 0]
[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
desired = [0, 1, 0]
position = [0.3, 1.2, 0]
[[agent]]
id = 3
neighbors = [2]
kp = 3.0
kd = 10.0
desired = [1, 1, 0]
position = [1.3, 0.8, 0.1]
"""

# agent 2 starts 0.05 from its desired position: the Lyapunov bound proves its Assumption 3;
# agent 3 has no such proof
NEAR_CHAIN = """
name = "near-chain"
[motion]
rotation = { axis = [0, 0, 1], rate = 0.4 }
[[agent]]
id = 1
desired = [0, 0, 0]
[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
desired = [0, 1, 0]
position = [0, 1.05, 0]
[[agent]]
id = 3
neighbors = [2]
kp = 3.0
kd = 10.0
desired = [0.8660254037844386, 0.5, 0]
position = [-2, -1, -1]
velocity = [1, 0, 0]
"""


def _write(tmp_path, text: str, name: str = "s.toml") -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


# ----------------------------------------------------------------------------- item 3
def test_a_short_run_of_a_decaying_loop_is_not_yet_converged_not_not_converging() -> None:
    # local rate 0.03 1/s, 10 s run (0.3 time constants): too short; 10 / 0.03 = 333 -> 340
    c = classify(4, 0.67, 10.0, pe_upper=0.3, local_rate=0.03, fitted_rate=1e-16)
    assert c.call is Convergence.NOT_YET and "--tf 340" in c.advice
    # the same levelled-off error after 400 s = 12 time constants is evidence of no convergence
    c = classify(4, 0.67, 400.0, pe_upper=0.3, local_rate=0.03, fitted_rate=1e-16)
    assert c.call is Convergence.NOT_CONVERGING and "12 time constants" in c.evidence[0]


def test_not_pe_or_no_local_decay_is_not_converging_at_any_tf() -> None:
    c = classify(2, 0.66, 1.0, pe_upper=0.0, local_rate=0.0, fitted_rate=1e-5)
    assert c.call is Convergence.NOT_CONVERGING and len(c.evidence) == 2
    assert "not PE" in c.evidence[0] and "longer --tf will not" in c.advice


def test_suggested_tf_is_ten_time_constants_rounded_up() -> None:
    assert suggested_tf(0.02993) == 340.0  # 10 / 0.02993 = 334.1
    assert suggested_tf(0.5) == 20.0
    assert suggested_tf(0.0) is None and suggested_tf(-1e-16) is None
    assert suggested_tf(1e-9 * 2) == 1e5  # capped at the CLI's largest --tf


def test_simulate_short_run_of_the_hexagon_is_not_called_not_converging(tmp_path, capsys) -> None:
    rc = main(["simulate", _write(tmp_path, HEXAGON), "--tf", "10"])
    out = capsys.readouterr().out
    assert "NOT CONVERGING" not in out and rc == 0
    assert "not converged yet" in out and "run with --tf 340" in out


def test_certify_of_a_constant_bearing_chain_does_not_advise_a_longer_run(tmp_path, capsys) -> None:
    rc = main(["certify", _write(tmp_path, CONSTANT_CHAIN), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "longer --tf (e.g." not in out
    assert "agent 2 does not converge" in out and "not PE" in out


# ----------------------------------------------------------------------------- item 11
def test_rests_on_lists_assumption3_where_only_simulation_supports_it() -> None:
    cert = bearcert.certify(bearcert.parse_spec(NEAR_CHAIN), routes=("cascade",))
    lyap = [h for h in cert.hypotheses if h.name.startswith("Assumption 3 on its edges")]
    assert [h.agent for h in lyap] == [2]  # proven for agent 2 only
    sim = [r for r in cert.rests_on if "Assumption 3" in r.id and "simulated run" in r.id]
    assert len(sim) == 1 and sim[0].evidence == "simulation"
    assert any("agent(s) 3" in h.detail for h in cert.hypotheses if "simulated run" in h.name)
    assert any("Assumption 3" in r and "simulation evidence only" in r for r in cert.reasons)


# ----------------------------------------------------------------------------- item 10
def test_a_gain_failure_suggests_tune_and_rests_on_nothing_it_would_have() -> None:
    from bearcert.output.text import certificate_text

    spec = bearcert.examples.load("paper-pyramid").with_gains(kd=0.5)  # m = 1: kd > 1 fails
    cert = bearcert.certify(spec, command="bearcert certify --example paper-pyramid")
    assert cert.verdict is bearcert.Verdict.NOT_CERTIFIED
    assert any("bearcert tune --example paper-pyramid -o tuned.toml" in s for s in cert.next_steps)
    assert cert.rests_on == ()  # the gain failure is exact: nothing weak to rest on
    text = certificate_text(cert)
    assert "next: agent(s) 2, 3, 4" in text and "rests on claims" not in text


def test_a_pe_failure_suggests_a_second_neighbour_or_a_rotation(tmp_path, capsys) -> None:
    import json

    main(["certify", _write(tmp_path, CONSTANT_CHAIN), "--quiet", "--json", "--routes", "cascade"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict"] == "NOT_CERTIFIED"
    # the PE failure is decided on a float eigenvalue: that, and only that, is what it rests on
    assert doc["rests_on"] and all(r["status"] == "fails" for r in doc["rests_on"])
    assert not any(r["id"].startswith("claim:") for r in doc["rests_on"])
    steps = doc["next_steps"]
    assert any(s.startswith("agent 2:") and "second neighbour" in s and "rotate" in s for s in steps)


# ----------------------------------------------------------------------------- item 9: Spec.to_toml
def _same(a, b) -> None:
    assert (a.name, a.description, a.motion, a.agents) == (b.name, b.description, b.motion, b.agents)


@given(formations(max_agents=6, admissible=None))
def test_to_toml_round_trips_generated_formations(f) -> None:
    spec = bearcert.parse_spec(f.text)
    back = bearcert.parse_spec(spec.to_toml())
    _same(spec, back)
    assert back.motion.axis_given == spec.motion.axis_given


# the spec's numbers: 0 or a magnitude in [1e-12, 1e6] (coordinates), either sign
_finite = st.one_of(
    st.just(0.0), st.builds(lambda s, x: s * x, st.sampled_from([1.0, -1.0]), st.floats(1e-12, 1e6))
)
_vec = st.lists(_finite, min_size=3, max_size=3)


@given(
    name=st.text(min_size=1, max_size=30).filter(lambda s: s.strip() == s and s),
    description=st.text(max_size=60),
    d2=_vec, p2=_vec, v2=_vec, amp=_vec,
    kp=st.decimals("0.001", "9.999", places=3), kd=st.decimals("0.001", "99.99", places=2),
    freq=st.one_of(st.just(0.0), st.floats(0.1, 100)), phase=_finite,
)  # fmt: skip
def test_to_toml_round_trips_any_floats_and_strings(name, description, d2, p2, v2, amp, kp, kd,
                                                    freq, phase) -> None:  # fmt: skip
    from hypothesis import assume

    assume(max(abs(x) for x in d2) > 1e-3)  # agent 2's desired position differs from the leader's
    data = {
        "name": name, "description": description,
        "motion": {"rotation": {"axis": [1, 2, 3], "rate": 0.25},
                   "translation": {"kind": "sinusoidal", "value": [0, 0, 0], "amplitude": amp,
                                   "frequency": freq, "phase": phase}},
        "agent": [{"id": 1, "desired": [0, 0, 0]},
                  {"id": 2, "neighbors": [1], "kp": kp, "kd": kd, "desired": d2,
                   "position": p2, "velocity": v2}],
    }  # fmt: skip
    try:
        spec = bearcert.Spec.from_dict(data)
    except bearcert.SpecError:
        assume(False)  # e.g. a start on the leader; the round trip concerns valid specs
    _same(spec, bearcert.parse_spec(spec.to_toml()))


def test_decimal_of_is_exact_and_refuses_a_repeating_decimal() -> None:
    from fractions import Fraction

    from bearcert.spectoml import decimal_of

    assert decimal_of(Fraction(3, 8)) == "0.375" and decimal_of(Fraction(-25, 2)) == "-12.5"
    assert decimal_of(Fraction(7)) == "7.0" and decimal_of(Fraction(1, 1000)) == "0.001"
    with pytest.raises(ValueError):
        decimal_of(Fraction(1, 3))


# ----------------------------------------------------------------------------- item 9: the results
@pytest.fixture(scope="module")
def pyramid_cert():
    return bearcert.certify(bearcert.examples.load("paper-pyramid"), tf=30.0)


def test_certificate_repr_is_short_and_names_the_verdict(pyramid_cert) -> None:
    r = repr(pyramid_cert)
    assert len(r) < 200 and r.startswith("<Certificate paper-pyramid: CERTIFIED (exit 0)")
    assert "3 followers" in r


def test_certificate_html_has_the_verdict_and_one_row_per_follower(pyramid_cert) -> None:
    import xml.etree.ElementTree as ET

    h = pyramid_cert._repr_html_()
    root = ET.fromstring(h)  # well-formed
    assert "CERTIFIED" in "".join(root.itertext())
    rows = root.findall(".//tbody/tr")
    assert len(rows) == 3 and [r[0].text for r in rows] == ["2", "3", "4"]


def test_certificate_to_dict_is_the_json_document_and_to_json_loads(pyramid_cert) -> None:
    import json

    d = pyramid_cert.to_dict()
    assert d["kind"] == "certificate" and d["verdict"] == "CERTIFIED"
    assert json.loads(pyramid_cert.to_json()) == json.loads(json.dumps(d))


def test_certificate_table_rows_are_flat_and_labelled(pyramid_cert) -> None:
    rows = pyramid_cert.table()
    assert [r["id"] for r in rows] == [2, 3, 4]
    for r in rows:
        assert all(not isinstance(v, (dict, list, tuple)) for v in r.values())
        assert r["rate_validated"] > 0 and r["time_0.1%_certified"] > r["time_1%_certified"]
    # README: validated rates 0.1238, 0.1176, 0.03649 1/s on paper-pyramid
    assert [round(r["rate_validated"], 4) for r in rows] == [0.1238, 0.1176, 0.0365]


def test_to_pandas_passes_the_flat_rows_or_says_how_to_install(pyramid_cert, monkeypatch) -> None:
    import sys
    import types

    monkeypatch.setitem(sys.modules, "pandas", None)  # as if pandas were not installed
    with pytest.raises(ImportError, match="pip install pandas"):
        pyramid_cert.to_pandas()
    fake = types.ModuleType("pandas")
    fake.DataFrame = lambda rows: ("DataFrame", rows)  # records what to_pandas passes
    monkeypatch.setitem(sys.modules, "pandas", fake)
    kind, rows = pyramid_cert.to_pandas()
    assert kind == "DataFrame" and rows == pyramid_cert.table()


def test_certificate_plot_draws_simulated_curves_and_envelopes(pyramid_cert) -> None:
    import matplotlib

    matplotlib.use("Agg")
    ax = pyramid_cert.plot()
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert labels == [f"agent {i} {w}" for i in (2, 3, 4)
                      for w in ("simulated", "validated envelope")]  # fmt: skip
    assert ax.get_yscale() == "log" and ax.get_xlabel() == "t (s)"
    env = ax.get_lines()[1]  # agent 2's envelope: C exp(-r t) with the certificate's numbers
    e = pyramid_cert.agents[0].validated.envelopes[0]
    assert env.get_ydata()[0] >= e.constant * (1 - 1e-12)
