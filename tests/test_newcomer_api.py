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
    # 10 s = 0.3 time constants of the exact local rate 0.0296 1/s: no evidence either way (this
    # hexagon's closed loop in fact meets a collision at t = 63 s; --tf 340 says so)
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
def pyramid_cert(paper_pyramid_tf30):
    """certify(paper-pyramid, tf=30.0), once per session (tests/conftest.py)."""
    return paper_pyramid_tf30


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
    # the flat rows carry the certificate's own numbers (not a second computation), and the
    # validated rates are at least 0.8 x the exact local rates (README, issue #24)
    by_id = {a.id: a for a in pyramid_cert.agents}
    for r in rows:
        a = by_id[r["id"]]
        assert r["rate_validated"] == a.rate.validated
        assert a.rate.validated >= 0.8 * a.rate.exact_local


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


# ----------------------------------------------------------------------------- item 9: JSON Schemas
def test_shipped_output_schemas_are_the_built_ones_and_valid() -> None:
    import jsonschema
    from bearcert.output.outschema import KINDS, build_schema, output_schema

    for kind in KINDS:
        shipped = output_schema(kind)
        assert shipped == build_schema(kind), f"{kind}: run python -m bearcert.output.outschema"
        jsonschema.Draft202012Validator.check_schema(shipped)
        assert shipped["properties"]["kind"] == {"const": kind}


def _json_of(capsys, argv: list[str]) -> dict:
    import json

    main(argv)
    return json.loads(capsys.readouterr().out)


def test_every_commands_json_validates_against_its_schema(tmp_path, capsys, pyramid_cert) -> None:
    import jsonschema
    from bearcert.output.outschema import KINDS, output_schema

    docs = {
        "examples": _json_of(capsys, ["examples", "--json"]),
        "check": _json_of(capsys, ["check", "--json"]),
        "pe": _json_of(capsys, ["pe", "--json"]),
        "rates": _json_of(capsys, ["rates", "--json"]),
        "simulation": _json_of(capsys, ["simulate", "--json", "--tf", "5"]),
        "certificate": pyramid_cert.to_dict(),
        "proofs": _json_of(capsys, ["proofs", "--json", "--only", "gains.psd", "--quiet"]),
        "tune": _json_of(capsys, ["tune", "--json", "--budget", "0", "--no-compare",
                                  "--grid", "11", "--agent", "2"]),  # fmt: skip
        "sweep": _json_of(capsys, ["sweep", "--json", "--kp", "3", "--kd", "2:10:2", "--tf", "3",
                                   "--routes", "tightened", "--workers", "1", "--quiet"]),  # fmt: skip
    }
    not_certified = _json_of(capsys, ["certify", _write(tmp_path, CONSTANT_CHAIN), "--json",
                                      "--quiet", "--routes", "cascade"])  # fmt: skip
    assert set(docs) == set(KINDS)
    for kind, doc in [*docs.items(), ("certificate", not_certified)]:
        assert list(doc)[:3] == ["schema_version", "bearcert_version", "kind"], kind
        jsonschema.Draft202012Validator(output_schema(kind)).validate(doc)


def test_time_to_converge_has_one_shape_in_rates_simulate_and_certify(capsys, pyramid_cert) -> None:
    import jsonschema
    from bearcert.output.outschema import TIME_TO_CONVERGE

    rates = _json_of(capsys, ["rates", "--json"])["time_to_converge"]
    cert = pyramid_cert.to_dict()
    for block in (rates, cert["time_to_converge"]):
        jsonschema.validate(block, TIME_TO_CONVERGE)
    assert set(rates) == set(cert["time_to_converge"])
    # schema 3 (issue #29.1): the per-follower rows appear once ("followers"), and their times
    # once, in time_to_converge.followers by id, with whether the follower starts on the motion
    assert "agents" not in cert and cert["schema_version"] == 3
    ids = [a["id"] for a in cert["followers"]]
    times = cert["time_to_converge"]["followers"]
    assert sorted(f["id"] for f in times) == sorted(ids)
    assert all("time_to_converge" not in a for a in cert["followers"])
    assert all(f["starts_on_desired_motion"] is False for f in times)  # validated: E_i > 0
    assert all("starts_on_desired_motion" not in f for f in rates["followers"])


def test_schema_command_prints_a_commands_output_schema(capsys) -> None:
    import json

    assert main(["schema", "--output", "certify"]) == 0
    assert json.loads(capsys.readouterr().out)["title"] == "bearcert certify --json"
    assert main(["schema", "--output", "nope"]) == 2
    assert "--output" in capsys.readouterr().err


# ----------------------------------------------------------------------------- item 9: other results
def test_sweep_shares_are_consistent_and_results_have_short_reprs(capsys) -> None:
    from bearcert.certificate.sweep import sweep

    res = sweep(bearcert.examples.load("paper-pyramid"), kp=(1.0, 3.0), kd=(2.0,), tf=3.0,
                serial=True, routes=("tightened",))  # fmt: skip
    # kp = 3 at kd = 2 is outside kp < 4 - 4/kd^2 = 3 (m = 1): one of the two points fails
    assert res.counts["NOT_CERTIFIED"] == 1 and sum(res.counts.values()) == 2
    assert res.share_of("NOT_CERTIFIED") == 0.5 == res.share_of(bearcert.Verdict.NOT_CERTIFIED)
    assert res.share_certified == res.share_of("CERTIFIED")
    assert res.share_supported == res.share_of("CERTIFIED", "SUPPORTED")
    assert repr(res).startswith("<SweepResult paper-pyramid: 2 points (")
    assert len(res.table()) == 2 and res.to_dict()["kind"] == "sweep"


# ----------------------------------------------------------------------------- item 7
def _numbers(verdict, validated, tight, tcert, tsim):
    from bearcert.certificate.tunecompare import SpecNumbers

    return SpecNumbers(verdict, validated, tight, tcert, "validated route", tsim, 30.0)


def test_tune_comparison_names_every_number_that_got_worse() -> None:
    from bearcert.certificate.tunecompare import TuneComparison

    before = _numbers("CERTIFIED", {3: 0.1, 4: 0.05}, {3: 0.02991, 4: 0.01}, {3: 2.3e4, 4: 100.0},
                      {3: 33.2, 4: 40.0})  # fmt: skip
    after = _numbers("SUPPORTED", {3: None, 4: 0.06}, {3: 0.005038, 4: 0.01}, {3: 5.6e4, 4: 90.0},
                     {3: 31.5, 4: 41.0})  # fmt: skip
    worse = TuneComparison(before, after).worse
    assert worse == [
        "agent 3: validated rate (1/s) 0.1 -> -",  # lost
        "agent 3: tightened Theorem 3 rate (1/s) 0.02991 -> 0.005038",
        "agent 3: certified time to 0.1% (s) 2.3e+04 -> 5.6e+04",
        "agent 4: simulated time to 1% (s) 40 -> 41",
        "formation: validated rate (1/s) 0.05 -> -",
        "formation: tightened Theorem 3 rate (1/s) 0.01 -> 0.005038",
        "formation: certified time to 0.1% (s) 2.3e+04 -> 5.6e+04",
        "formation: simulated time to 1% (s) 40 -> 41",
    ]


def test_tune_says_plainly_when_the_gains_are_unchecked() -> None:
    from bearcert.certificate.tune import tune
    from bearcert.output.design import tune_text

    res = tune(bearcert.examples.load("paper-pyramid"), budget=0, grid=11, agents=[2])
    text = tune_text(res).splitlines()
    assert text[0].startswith("UNCHECKED: the tuned gains are not certified")
    assert text[-1] == text[0] and "not a certified rate" in "\n".join(text)
    assert "UNCHECKED" in repr(res) and len(repr(res)) < 200


@pytest.mark.slow  # two certifies with the validated route (~4 min on a loaded 2-core machine)
def test_tune_cli_reports_certified_and_simulated_before_after(tmp_path, capsys) -> None:
    rc = main(["tune", _write(tmp_path, HEXAGON), "--budget", "0", "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "certificate before -> after: SUPPORTED -> " in out
    assert "validated rate" in out and "Thm3 tight rate" in out and "sim. time 1%" in out
    # the tuned hexagon is faster in the linearisation but its certified numbers get worse
    assert "WORSE after tuning" in out and "tightened Theorem 3 rate (1/s)" in out


# ----------------------------------------------------------------------------- item 8
def _point(i, verdict, measured=0.1, local=0.1, convergence="decayed", collision=False):
    from bearcert.certificate.sweep import SweepPoint

    return SweepPoint(i, 1.0 + i % 2, 2.0 + i // 2, None, None, verdict, True, local, 0.01,
                      measured, collision, "", convergence)  # fmt: skip


def _result(points, kp=(1.0, 2.0), kd=(2.0, 3.0), ics=0, routes=("tightened",)):
    from bearcert.certificate.sweep import SweepResult

    return SweepResult(bearcert.examples.load("paper-pyramid"), tuple(points), kp, kd, None, ics,
                       0.5, 0, 10.0, routes)  # fmt: skip


def test_verdict_map_is_categorical_with_a_named_legend_of_counts() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from bearcert.output.sweepview import VERDICT_COLOURS, draw_verdict_map
    from matplotlib.colors import to_hex

    res = _result([_point(0, "CERTIFIED"), _point(1, "NOT_CERTIFIED"), _point(2, "SUPPORTED"),
                   _point(3, "NOT_CERTIFIED")])  # fmt: skip
    fig, ax = plt.subplots()
    draw_verdict_map(ax, res)
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == [
        "CERTIFIED: 1 point", "SUPPORTED: 1 point", "NOT_CERTIFIED: 2 points"]  # fmt: skip
    assert legend.get_title().get_text() == "verdict (count)"
    colours = [to_hex(h.get_facecolor()) for h in legend.legend_handles]
    assert colours == [VERDICT_COLOURS[v] for v in ("CERTIFIED", "SUPPORTED", "NOT_CERTIFIED")]
    assert len(set(VERDICT_COLOURS.values())) == len(VERDICT_COLOURS)  # each verdict its own
    mesh = ax.collections[0]
    cells = [to_hex(c) for c in mesh.cmap(mesh.norm(mesh.get_array().ravel()))]
    assert cells == [VERDICT_COLOURS[v] for v in ("CERTIFIED", "NOT_CERTIFIED", "SUPPORTED",
                                                  "NOT_CERTIFIED")]  # fmt: skip
    assert not fig.axes[1:]  # no colour bar
    plt.close(fig)


def test_sweep_text_grammar_and_counts_are_labelled() -> None:
    from bearcert.output.design import sweep_text
    from bearcert.output.design_cli import _count

    res = _result([_point(k, "SUPPORTED") for k in range(6)], kp=(), kd=(), ics=6)
    first = sweep_text(res).splitlines()[0]
    assert first.startswith("sweep paper-pyramid: 6 points (6 initial conditions), ")
    one = sweep_text(_result([_point(0, "SUPPORTED")], kp=(), kd=())).splitlines()
    assert one[0].startswith("sweep paper-pyramid: 1 point, cross-check")
    assert one[1] == "number of points per verdict: CERTIFIED 0, SUPPORTED 1, INCONCLUSIVE 0, NOT_CERTIFIED 0"
    assert "the validated route was not run" in "\n".join(one)
    assert (_count(1, "figure"), _count(3, "figure")) == ("1 figure", "3 figures")


def test_worst_point_rests_on_convergence_evidence_not_on_a_short_tail_fit() -> None:
    slow = _point(0, "SUPPORTED", measured=0.01)
    short = _point(1, "SUPPORTED", measured=-1e-16, local=0.03, convergence="not yet converged")
    assert _result([slow, short], kd=(2.0,)).worst is slow  # 0.01 < 0.03, the short run says nothing
    stuck = _point(1, "SUPPORTED", measured=0.5, convergence="not converging")
    assert _result([slow, stuck], kd=(2.0,)).worst is stuck


def test_sweep_runs_certifys_routes_by_default_and_explains_not_certified_points() -> None:
    from bearcert.certificate.sweep import sweep
    from bearcert.status import ROUTES

    # kp = 3 at kd = 2 is outside the gain region: certify stops before any route runs (fast)
    res = sweep(bearcert.examples.load("paper-pyramid"), kp=(3.0,), kd=(2.0,), tf=3.0, serial=True)
    assert res.routes == ROUTES and "validated" in res.routes
    (p,) = res.points
    assert p.verdict == "NOT_CERTIFIED" and "gain condition kp < 4/m" in p.detail


def test_sweep_cli_default_routes_are_certifys() -> None:
    import argparse

    from bearcert.cli import _add_spec_args
    from bearcert.output.design_cli import add_sweep_args
    from bearcert.status import ROUTES

    p = argparse.ArgumentParser()
    _add_spec_args(p)
    add_sweep_args(p)
    assert p.parse_args([]).routes == ",".join(ROUTES)


# ----------------------------------------------------------------------------- item 9: notebook
def test_the_notebook_example_runs_and_its_numbers_are_the_certificates(capsys) -> None:
    import runpy
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "notebook.py"
    ns = runpy.run_path(str(path))
    out = capsys.readouterr().out
    cert, other = ns["cert"], ns["other"]
    assert out.splitlines()[0] == "CERTIFIED 0"
    assert [r["id"] for r in ns["rows"]] == [2, 3, 4] and ns["doc"]["kind"] == "certificate"
    assert other.verdict is bearcert.Verdict.NOT_CERTIFIED and "bearcert tune" in other.next_steps[0]
    assert repr(other) in out and len(ns["ax"].get_lines()) == 6
    assert cert.verdict is bearcert.Verdict.CERTIFIED


def test_readme_python_example_output_is_what_it_prints(capsys, paper_pyramid_tf30) -> None:
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text("utf-8")
    line = next(x for x in readme.splitlines() if x.startswith("print(cert.verdict, cert.verdict.exit_code)"))
    expected = re.sub(r"^.*#\s*", "", line)
    cert = paper_pyramid_tf30  # certify(paper-pyramid, tf=30.0), once per session (conftest)
    print(cert.verdict, cert.verdict.exit_code)
    assert capsys.readouterr().out.strip() == expected
