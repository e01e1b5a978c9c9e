"""JSON Schemas (draft 2020-12) of every command's ``--json`` document (issue #29 item 9).

As ``spec.schema.json`` describes the spec format, ``schemas/<kind>.schema.json`` (shipped as
package data, printed by ``bearcert schema --output KIND``) describes the document of one command:
``examples``, ``check``, ``pe``, ``rates``, ``simulation`` (``simulate``), ``certificate``
(``certify``), ``proofs``, ``tune`` and ``sweep``.  Every document starts with ``schema_version``,
``bearcert_version`` and ``kind``; the top level and the per-follower rows name every key
(``additionalProperties: false``), nested records name their required keys.  ``time_to_converge``
has one shape in ``rates``, ``simulate`` and ``certify`` (``$defs/time_to_converge``).

The schemas are built here, once, and written to the JSON files by :func:`write_schemas`;
``tests/test_newcomer_api.py`` checks that the shipped files are what this module builds and
validates every command's output against its schema.  A number that no float can hold is written
as ``"inf"`` / ``"-inf"`` and NaN as null (:func:`bearcert.output.io.to_json`).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

from .jsonout import SCHEMA_VERSION

KINDS = ("examples", "check", "pe", "rates", "simulation", "certificate", "proofs", "tune", "sweep")
COMMAND_OF = {"simulation": "simulate", "certificate": "certify"}
DIALECT = "https://json-schema.org/draft/2020-12/schema"

NUM: dict[str, Any] = {"anyOf": [{"type": "number"}, {"enum": ["inf", "-inf"]}]}
NUM_OR_NULL: dict[str, Any] = {"anyOf": [{"type": "number"}, {"type": "null"}, {"enum": ["inf", "-inf"]}]}  # fmt: skip
STR = {"type": "string"}
INT = {"type": "integer"}
BOOL = {"type": "boolean"}
NULL_OR_STR = {"type": ["string", "null"]}
INTS = {"type": "array", "items": INT}
STRS = {"type": "array", "items": STR}
ANY_OBJ = {"type": "object"}
ANY_OBJ_OR_NULL = {"type": ["object", "null"]}


def obj(props: dict[str, Any], *, closed: bool = True, optional: tuple[str, ...] = ()) -> dict:
    """An object with these properties, all required except ``optional``; ``closed``: no others."""
    out: dict[str, Any] = {
        "type": "object",
        "properties": props,
        "required": [k for k in props if k not in optional],
    }
    if closed:
        out["additionalProperties"] = False
    return out


def arr(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


def nullable(s: dict[str, Any]) -> dict[str, Any]:
    return {"anyOf": [s, {"type": "null"}]}


FRACTION_TIMES = obj({"0.01": NUM_OR_NULL, "0.001": NUM_OR_NULL})
TIME_TO_CONVERGE = obj(
    {
        "fractions": obj({"0.01": STR, "0.001": STR}),
        "definition": STR,
        "certified_from": STR,
        "tf": NUM_OR_NULL,
        "formation": obj({"certified": FRACTION_TIMES, "simulated": nullable(FRACTION_TIMES)}),
        "followers": arr(
            obj(
                {
                    "id": INT,
                    "certified": FRACTION_TIMES,
                    "simulated": nullable(FRACTION_TIMES),
                    "starts_on_desired_motion": nullable(BOOL),  # certify only
                },
                optional=("starts_on_desired_motion",),
            )
        ),
    }
)
EXACT = obj({"exact": STR, "value": NUM})
REF_TIMES = {"anyOf": [{"$ref": "#/$defs/time_to_converge"}, {"type": "null"}]}


#: the document version of each kind: jsonout.SCHEMA_VERSION, except ``proofs``, whose document
#: proofs_check/report.py versions on its own (the schema test validates both against these)
VERSION_OF = {"proofs": 2}


def _document(
    kind: str, body: dict[str, Any], *, title: str, defs: bool = False, optional: tuple[str, ...] = ()
) -> dict:
    head = {
        "schema_version": {"const": VERSION_OF.get(kind, SCHEMA_VERSION)},
        "bearcert_version": STR,
        "kind": {"const": kind},
    }
    schema: dict[str, Any] = {
        "$schema": DIALECT,
        "$id": f"https://bearcert.invalid/schemas/{kind}.schema.json",
        "title": title,
        **obj({**head, **body}, optional=optional),
    }
    if defs:
        schema["$defs"] = {"time_to_converge": TIME_TO_CONVERGE}
    return schema


def _check() -> dict:
    cond = obj({"name": STR, "holds": BOOL, "lhs": EXACT, "rhs": EXACT, "margin": EXACT})
    return _document("check", {
        "bearing_rigidity_note": NULL_OR_STR, "spec": STR, "ok": BOOL, "failures": STRS,
        "structure": obj({"leader_follower": BOOL, "minimal": BOOL, "leader_first_follower": BOOL,
                          "leader": nullable(INT), "order": INTS, "problems": STRS}),
        "agents": arr(obj({"id": INT, "neighbors": INTS, "m": INT, "kp": EXACT, "kd": EXACT,
                           "conditions": arr(cond)})),
        "bearing_rigidity": ANY_OBJ_OR_NULL,
    }, title="bearcert check --json")  # fmt: skip


def _pe() -> dict:
    row = obj({
        "id": INT, "neighbors": INTS, "m": INT, "mu": NUM, "mu_attained": NUM, "pe": BOOL,
        "sigma_level": NUM, "method": STR, "coverage": STR, "guard_band": NUM,
        "lemma1": obj({"pe_directions": INTS, "pair": nullable(INTS), "epsilon": NUM, "text": STR}),
        "lambda_sigma": NUM, "x0_norm": NUM, "gamma": ANY_OBJ, "c": ANY_OBJ,
        "sdp": ANY_OBJ_OR_NULL,
    })  # fmt: skip
    return _document("pe", {"spec": STR, "window": NUM, "followers": arr(row)},
                     title="bearcert pe --json")  # fmt: skip


def _rates() -> dict:
    row = obj({
        "id": INT, "m": INT, "mu_sigma": NUM, "as_printed": ANY_OBJ_OR_NULL,
        "tightened": ANY_OBJ_OR_NULL,
        "cascade": obj({"as_printed": NUM_OR_NULL, "tightened": NUM_OR_NULL}),
        "cascade_envelope": arr(ANY_OBJ),
        "exact_local": obj({"rate": NUM, "method": STR}),
        "ratio_certified_over_exact": NUM_OR_NULL,
    })  # fmt: skip
    return _document("rates", {"spec": STR, "window": NUM, "time_to_converge": REF_TIMES,
                               "followers": arr(row)},
                     title="bearcert rates --json", defs=True)  # fmt: skip


def _simulation() -> dict:
    row = obj({
        "id": INT, "x0_norm": NUM, "envelope_holds": BOOL,
        "max_error_over_tightened_envelope": NUM_OR_NULL, "measured_rate_unforced": NUM_OR_NULL,
        "measured_rate_closed_loop": NUM_OR_NULL, "fit_window": nullable(arr(NUM)),
        "measured_overshoot": NUM_OR_NULL, "exact_local_rate": NUM_OR_NULL,
        "measured_vs_exact_relative_difference": NUM_OR_NULL,
        "certified_rate": obj({"as_printed": NUM_OR_NULL, "tightened": NUM_OR_NULL,
                               "cascade": NUM_OR_NULL}),
        "certified_over_measured": NUM_OR_NULL, "estimator_final_error": NUM_OR_NULL,
        "estimator_rate": NUM_OR_NULL,
    })  # fmt: skip
    return _document("simulation", {"spec": STR, "tf": NUM, "time_to_converge": REF_TIMES,
                                    "samples": INT, "followers": arr(row),
                                    "closest_approach": nullable(obj({
                                        "agents": INTS, "t": NUM, "distance": NUM,
                                        "sensing_edge": BOOL}))},
                     title="bearcert simulate --json", defs=True)  # fmt: skip


def _certificate() -> dict:
    rests = obj({"kind": {"enum": ["hypothesis", "claim"]}, "id": STR, "status": STR,
                 "evidence": STR, "detail": STR, "agent": nullable(INT)})  # fmt: skip
    rate_keys = ("as_printed", "tightened", "cascade", "cascade_as_printed", "exact_local",
                 "measured", "validated")  # fmt: skip
    envelope = obj({"edge": INTS, "rate": NUM, "constant": NUM, "method": STR})
    agent = obj({
        "id": INT, "neighbors": INTS, "m": INT, "mu": NUM, "window": NUM,
        "gamma": obj({"paper": NUM, "tight": NUM}), "c": obj({"lemma": NUM, "tight": NUM}),
        "rate": obj({**{k: NUM_OR_NULL for k in rate_keys},
                     "measured_fit_window": nullable(arr(NUM))}),
        "overshoot": obj({"as_printed": NUM_OR_NULL, "tightened": NUM_OR_NULL}),
        "tightened_window": NUM_OR_NULL, "cascade_envelope": ANY_OBJ_OR_NULL,
        "validated_envelope": nullable(arr(envelope)),
    })  # fmt: skip
    assumption = obj({"name": STR, "kind": STR, "agent": nullable(INT), "status": STR,
                      "evidence": STR, "checked_by": STR, "detail": STR})  # fmt: skip
    return _document("certificate", {
        "verdict": {"enum": ["CERTIFIED", "SUPPORTED", "NOT_CERTIFIED", "INCONCLUSIVE"]},
        "exit_code": INT, "reasons": STRS, "rests_on": arr(rests), "spec": STR,
        "spec_sha256": STR, "window": NUM_OR_NULL, "time_to_converge": REF_TIMES,
        "followers": arr(agent), "validated": ANY_OBJ_OR_NULL, "assumptions": arr(assumption),
        "replaced_formulas": arr(obj({"check": STR, "paper": STR, "used": STR, "why": STR})),
        "notes": STRS, "next_steps": STRS, "reproduction": STR,
        "region": ANY_OBJ_OR_NULL,  # certify --region only: the region document (kind "region")
    }, title="bearcert certify --json", defs=True, optional=("region",))  # fmt: skip


def _examples() -> dict:
    row = obj({"name": STR, "description": STR, "agents": INT})
    return _document("examples", {"examples": arr(row)}, title="bearcert examples --json")


def _proofs() -> dict:
    step = obj({"name": STR, "status": STR, "evidence": STR, "detail": STR}, closed=False)
    claim = obj({"id": STR, "status": STR, "summary": STR, "steps": arr(step)}, closed=False)
    return _document("proofs", {"counts": {"type": "object", "additionalProperties": INT},
                                "claims": arr(claim)},
                     title="bearcert proofs --json")  # fmt: skip


def _tune() -> dict:
    side = obj({"kp": {"type": ["number", "string"]}, "kd": {"type": ["number", "string"]},
                "exact_local_rate": NUM, "penalty": NUM_OR_NULL})  # fmt: skip
    row = obj({"agent": INT, "m": INT, "before": side, "after": side, "method": STR,
               "kd_margin": NUM, "kp_margin": NUM})  # fmt: skip
    cand = obj({"label": STR, "certified": BOOL, "reason": STR, "seconds": NUM, "kept": INTS,
                "time_to_converge_0.1%": NUM_OR_NULL, "gains": ANY_OBJ})  # fmt: skip
    return _document("tune", {
        "spec": STR, "objective": STR, "weight": NUM, "margin": NUM, "rate_before": NUM,
        "rate_after": NUM, "followers": arr(row), "certified": BOOL, "check": STR,
        "budget": NUM, "chosen": nullable(INT), "candidates": arr(cand),
        "comparison": ANY_OBJ_OR_NULL, "certificate": ANY_OBJ,
    }, title="bearcert tune --json")  # fmt: skip


def _sweep() -> dict:
    point = obj({
        "index": INT, "kp": NUM_OR_NULL, "kd": NUM_OR_NULL, "ic": nullable(INT),
        "ic_radius": NUM_OR_NULL,
        "verdict": {"enum": ["CERTIFIED", "SUPPORTED", "NOT_CERTIFIED", "INCONCLUSIVE", "INVALID"]},
        "admissible": BOOL, "exact_local": NUM_OR_NULL, "certified": NUM_OR_NULL,
        "measured": NUM_OR_NULL, "collision": BOOL, "detail": STR,
    }, optional=("convergence",))  # fmt: skip
    point["properties"]["convergence"] = STR
    return _document("sweep", {
        "spec": STR, "points": arr(point), "kp_values": arr(NUM), "kd_values": arr(NUM),
        "agent": nullable(INT), "ics": INT, "radius": NUM, "seed": INT, "tf": NUM,
        "routes": STRS, "counts": {"type": "object", "additionalProperties": INT},
        "share_certified": NUM, "share_certified_or_supported": NUM,
        "roa_radius_estimate": NUM_OR_NULL, "roa_radius_certified": NUM_OR_NULL,
        "roa_radius_certified_detail": STR,
    }, title="bearcert sweep --json")  # fmt: skip


_BUILDERS = {
    "examples": _examples, "check": _check, "pe": _pe, "rates": _rates,
    "simulation": _simulation, "certificate": _certificate, "proofs": _proofs, "tune": _tune,
    "sweep": _sweep,
}  # fmt: skip
# a tune document's optional keys: the comparison (certify before/after) and --certify's verdict
_OPTIONAL = {"tune": ("comparison", "certificate")}


def build_schema(kind: str) -> dict[str, Any]:
    """The schema of the ``kind`` document (see :data:`KINDS`)."""
    schema = _BUILDERS[kind]()
    for key in _OPTIONAL.get(kind, ()):
        schema["required"].remove(key)
    return schema


def schema_file(kind: str) -> str:
    return f"{kind}.schema.json"


def schema_text(kind: str) -> str:
    """The shipped schema file of ``kind`` (package data ``bearcert/output/schemas/``)."""
    if kind not in KINDS:
        raise KeyError(kind)
    return (resources.files(__package__) / "schemas" / schema_file(kind)).read_text("utf-8")


def output_schema(kind: str) -> dict[str, Any]:
    """The shipped schema of ``kind`` as a dict."""
    return json.loads(schema_text(kind))


def render(kind: str) -> str:
    return json.dumps(build_schema(kind), indent=2) + "\n"


def write_schemas(folder: str | Path | None = None) -> list[Path]:
    """Write every schema file (the package's ``schemas/`` folder by default)."""
    out = Path(folder) if folder is not None else Path(__file__).parent / "schemas"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind in KINDS:
        p = out / schema_file(kind)
        p.write_text(render(kind), "utf-8")
        paths.append(p)
    return paths


if __name__ == "__main__":  # python -m bearcert.output.outschema: regenerate the shipped files
    for path in write_schemas():
        print(path)
