"""Formation spec: TOML -> validated, frozen dataclasses.

All validation lives here (one module, one style of message: ``field: problem``).  Numbers
are read with ``parse_float=Decimal`` so the gains keep their exact decimal text and become
``Fraction`` values for the exact gain inequalities (Section 4, after eq. [eq:ui]).

Field names in messages: ``agent[ID]`` for the agent whose id is ID, ``agent#K`` (1-based
position in the file) while its id is not yet known.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from decimal import Decimal
from fractions import Fraction
from pathlib import Path
from typing import Any

from .errors import SpecError

MAX_AGENTS = 20000
MAX_RATE = (
    100.0  # rad/s: rotation rate and sinusoid frequencies (beyond this nothing can be simulated)
)
MAX_GAIN = 1e4  # kp, kd
MAX_COORD = 1e6  # positions, velocities, translations
MAX_NAME = 200
MAX_DESCRIPTION = 4000


# ----------------------------------------------------------------------------- dataclasses
@dataclass(frozen=True)
class Scale:
    """s(t) = mean + amplitude * sin(frequency * t + phase); constant when amplitude = 0."""

    kind: str
    mean: float
    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0


@dataclass(frozen=True)
class Translation:
    """c(t) = value + velocity * t + amplitude * sin(frequency * t + phase) (componentwise)."""

    kind: str
    value: tuple[float, float, float]
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    amplitude: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frequency: float = 0.0
    phase: float = 0.0


@dataclass(frozen=True)
class MotionSpec:
    """The desired motion as the spec gives it (the ``[motion]`` table; the evaluated motion is
    :class:`bearcert.model.trajectory.Motion`, issue #23: distinct names).  ``kind`` is
    ``similarity`` (p_i*(t) = c(t) + s(t) R(t)^T p_i*(0),
    R(t) = exp(rate * t [axis]x)) or ``expression`` (per-agent component strings in t)."""

    kind: str
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    rate: float = 0.0
    scale: Scale = field(default_factory=lambda: Scale("constant", 1.0))
    translation: Translation = field(
        default_factory=lambda: Translation("constant", (0.0, 0.0, 0.0))
    )
    period: float | None = None
    horizon: float | None = None
    # the exact period as written (e.g. "2*pi"; parsed by the whitelist parser, no t), or None
    # when the spec gives a number: ``period`` is then its float value (issue #16)
    period_text: str | None = None
    # the axis as written before normalisation (Spec.to_toml writes it back: issue #29 item 9)
    axis_given: tuple[float, float, float] | None = field(default=None, compare=False)


@dataclass(frozen=True)
class Agent:
    """One agent.  ``neighbors`` is N_i (i measures j for j in N_i); empty for the leader."""

    id: int
    neighbors: tuple[int, ...]
    kp: Fraction | None
    kd: Fraction | None
    desired: tuple[float, float, float] | None
    trajectory: tuple[str, str, str] | None
    position: tuple[float, float, float] | None
    velocity: tuple[float, float, float] | None

    @property
    def m(self) -> int:
        """m_i = |N_i|."""
        return len(self.neighbors)

    @property
    def is_leader(self) -> bool:
        return not self.neighbors

    @property
    def gains(self) -> tuple[Fraction, Fraction]:
        """(kp_i, kd_i) of a follower, exact (a leader has no gains: ValueError)."""
        if self.kp is None or self.kd is None:
            raise ValueError(f"agent {self.id} is the leader: it has no gains")
        return self.kp, self.kd


@dataclass(frozen=True)
class Spec:
    """A validated formation spec (see the README's spec format).

    Build one with :func:`load_spec` (a path or TOML text), :func:`parse_spec` (TOML text) or
    :meth:`Spec.from_dict` (a Python dict with the same keys as the TOML); derive variants with
    :meth:`with_gains` without re-parsing.

    Attributes
    ----------
    name, description : str
        As in the spec file.
    motion : MotionSpec
        The desired motion (similarity or expression trajectories).
    agents : tuple of Agent
        In spec order; the leader is the one agent with no neighbors.
    source_sha256 : str
        SHA-256 of the source text (of a canonical JSON text for :meth:`from_dict`).
    """

    name: str
    description: str
    motion: MotionSpec
    agents: tuple[Agent, ...]
    source_sha256: str
    _by_id: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._by_id.update({a.id: a for a in self.agents})

    def agent(self, agent_id: int) -> Agent:
        """The agent with this id (KeyError if there is none)."""
        return self._by_id[agent_id]

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> Spec:
        """Validate a dict with the keys of the TOML format (``name``, ``motion``, ``agent``).

        Parameters
        ----------
        data : dict
            E.g. ``{"name": "two", "agent": [{"id": 1, "desired": [0, 0, 0]}, ...]}``; numbers
            may be int, float (taken by their shortest decimal text), Decimal or str-free.
        source : str
            Name used in error messages.

        Returns
        -------
        Spec
            Raises :class:`~bearcert.errors.SpecError` naming the field when the data are invalid.
        """
        import json

        raw = _decimalise(data, "")
        digest = hashlib.sha256(
            json.dumps(data, sort_keys=True, default=str).encode("utf-8")
        ).hexdigest()
        return _spec_from_raw(raw, source, digest)

    def with_gains(
        self,
        kp: Any = None,
        kd: Any = None,
    ) -> Spec:
        """A copy with new gains, validated like the spec file's (no TOML text is built).

        Parameters
        ----------
        kp, kd : number or dict, optional
            k_p_i / k_d_i for every follower (a number), or per follower id (a dict
            ``{id: value}``); None keeps the current gains.

        Returns
        -------
        Spec
        """
        import dataclasses

        def pick(value: Any, a: Agent, name: str) -> Fraction | None:
            old = getattr(a, name)
            if value is None:
                return old
            if isinstance(value, dict):
                if a.id not in value:
                    return old
                value = value[a.id]
            return _positive(_decimalise(value, f"agent[{a.id}].{name}"), f"agent[{a.id}].{name}")

        for where, value in (("kp", kp), ("kd", kd)):
            if isinstance(value, dict):
                for aid in value:
                    if aid not in self._by_id or self._by_id[aid].is_leader:
                        raise SpecError(f"{where}[{aid}]", "not a follower id of this spec")
        agents = tuple(
            a if a.is_leader else dataclasses.replace(a, kp=pick(kp, a, "kp"), kd=pick(kd, a, "kd"))
            for a in self.agents
        )
        tag = hashlib.sha256(
            (self.source_sha256 + repr([(a.id, a.kp, a.kd) for a in agents])).encode()
        ).hexdigest()
        return Spec(self.name, self.description, self.motion, agents, tag)

    def to_toml(self) -> str:
        """TOML text that :func:`parse_spec` reads back to an equal spec (no comments kept)."""
        from .spectoml import spec_to_toml

        return spec_to_toml(self)

    @property
    def leader(self) -> Agent:
        return next(a for a in self.agents if a.is_leader)

    @property
    def followers(self) -> tuple[Agent, ...]:
        return tuple(a for a in self.agents if not a.is_leader)


# ----------------------------------------------------------------------------- primitives
def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, (int, Decimal, float)):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list):
        return "array"
    if isinstance(v, dict):
        return "table"
    return type(v).__name__


def _check_keys(
    table: Any, where: str, allowed: set[str], required: set[str] | frozenset[str] = frozenset()
) -> dict:
    if not isinstance(table, dict):
        raise SpecError(where, f"must be a table, got {_type_name(table)}")
    errors = []
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), sorted(allowed), n=1, cutoff=0.7)
            hint = f"did you mean {close[0]!r}? " if close else ""
            errors.append(
                SpecError(
                    f"{where}.{key}" if where else key,
                    f"unknown key; {hint}allowed keys: {', '.join(sorted(allowed))}",
                )
            )
    for key in sorted(required):
        if key not in table:
            errors.append(SpecError(f"{where}.{key}" if where else key, "required key is missing"))
    if errors:
        raise combined(errors)
    return table


SHOWN_ERRORS = 5  # mistakes named in one message; the count says how many there are


def combined(errors: list[SpecError]) -> SpecError:
    """One SpecError for several mistakes (issue #29 item 15): the first names its field as
    before, the others follow on the same line; ``.errors`` keeps them all."""
    flat = [x for e in errors for x in getattr(e, "errors", [e])]
    if len(flat) == 1:
        return flat[0]
    more = "; ".join(f"{e.field}: {e.problem}" for e in flat[1:SHOWN_ERRORS])
    rest = len(flat) - SHOWN_ERRORS
    tail = f"; and {rest} more" if rest > 0 else ""
    err = SpecError(
        flat[0].field,
        f"{flat[0].problem} (and {len(flat) - 1} more mistake{'s' * (len(flat) > 2)}: "
        f"{more}{tail})",
    )
    err.errors = flat  # type: ignore[attr-defined]
    return err


def _exact(v: Any, where: str) -> Fraction:
    """A finite number as an exact Fraction of its decimal text."""
    if isinstance(v, bool) or not isinstance(v, (int, Decimal)):
        raise SpecError(where, f"must be a number, got {_type_name(v)}")
    if isinstance(v, Decimal) and not v.is_finite():
        raise SpecError(where, f"must be finite, got {v}")
    if isinstance(v, int) and abs(v) > 10**300:
        raise SpecError(where, "number is too large")
    if isinstance(v, Decimal) and v != 0:
        # decide the magnitude from the exponent first: Fraction(Decimal('1e9999999999')) would
        # build a huge integer (a denial of service), so never convert such a value
        if v.adjusted() > 12:
            raise SpecError(where, f"magnitude must be <= 1e12, got {v:.3E}")
        if v.adjusted() < -13:
            raise SpecError(where, f"magnitude must be 0 or >= 1e-12, got {v:.3E}")
        if len(v.as_tuple().digits) > 60:
            raise SpecError(where, "more than 60 significant digits")
    frac = Fraction(v)
    shown = f"{Decimal(v):.3E}" if isinstance(v, Decimal) else str(v)
    if abs(frac) > Fraction(10) ** 12:
        raise SpecError(where, f"magnitude must be <= 1e12, got {shown}")
    if frac != 0 and abs(frac) < Fraction(1, 10**12):
        raise SpecError(where, f"magnitude must be 0 or >= 1e-12, got {shown}")
    return frac


def _number(v: Any, where: str) -> float:
    return float(_exact(v, where))


def _positive(v: Any, where: str) -> Fraction:
    frac = _exact(v, where)
    if frac <= 0:
        raise SpecError(where, f"must be > 0, got {_fmt(frac)}")
    return frac


def _fmt(f: Fraction) -> str:
    return str(f.numerator) if f.denominator == 1 else f"{float(f):.12g}"


def _vector(v: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(v, list):
        raise SpecError(where, f"must be an array of 3 numbers, got {_type_name(v)}")
    if len(v) != 3:
        raise SpecError(where, f"must have 3 components, got {len(v)}")
    out = (
        _number(v[0], f"{where}[0]"),
        _number(v[1], f"{where}[1]"),
        _number(v[2], f"{where}[2]"),
    )
    for k, x in enumerate(out):
        if abs(x) > MAX_COORD:
            raise SpecError(f"{where}[{k}]", f"magnitude must be <= {MAX_COORD:g}, got {x:.6g}")
    return out


def _string(v: Any, where: str, limit: int) -> str:
    if not isinstance(v, str):
        raise SpecError(where, f"must be a string, got {_type_name(v)}")
    if len(v) > limit:
        raise SpecError(where, f"longer than {limit} characters")
    return v


# ----------------------------------------------------------------------------- motion
def _parse_scale(raw: Any, where: str) -> Scale:
    table = _check_keys(
        raw, where, {"kind", "value", "mean", "amplitude", "frequency", "phase"}, {"kind"}
    )
    kind = table["kind"]
    if kind == "constant":
        _check_keys(table, where, {"kind", "value"}, {"value"})
        return Scale("constant", float(_positive(table["value"], f"{where}.value")))
    if kind == "sinusoidal":
        _check_keys(
            table,
            where,
            {"kind", "mean", "amplitude", "frequency", "phase"},
            {"mean", "amplitude", "frequency"},
        )
        mean = float(_positive(table["mean"], f"{where}.mean"))
        amp = _number(table["amplitude"], f"{where}.amplitude")
        freq = _number(table["frequency"], f"{where}.frequency")
        if freq > MAX_RATE:
            raise SpecError(f"{where}.frequency", f"must be <= {MAX_RATE:g} rad/s, got {freq:g}")
        if abs(amp) >= mean:
            raise SpecError(
                f"{where}.amplitude",
                f"|amplitude| must be < mean = {mean:g} so that s(t) > 0, got {amp:g}",
            )
        if freq < 0:
            raise SpecError(f"{where}.frequency", f"must be >= 0, got {freq:g}")
        phase = _number(table.get("phase", 0), f"{where}.phase")
        return Scale("sinusoidal", mean, amp, freq, phase)
    raise SpecError(f"{where}.kind", f"must be 'constant' or 'sinusoidal', got {kind!r}")


def _parse_translation(raw: Any, where: str) -> Translation:
    allowed = {"kind", "value", "velocity", "amplitude", "frequency", "phase"}
    table = _check_keys(raw, where, allowed, {"kind"})
    kind = table["kind"]
    if kind == "constant":
        _check_keys(table, where, {"kind", "value"}, {"value"})
        return Translation("constant", _vector(table["value"], f"{where}.value"))
    if kind == "linear":
        _check_keys(table, where, {"kind", "value", "velocity"}, {"value", "velocity"})
        return Translation(
            "linear",
            _vector(table["value"], f"{where}.value"),
            _vector(table["velocity"], f"{where}.velocity"),
        )
    if kind == "sinusoidal":
        _check_keys(
            table,
            where,
            {"kind", "value", "amplitude", "frequency", "phase"},
            {"value", "amplitude", "frequency"},
        )
        freq = _number(table["frequency"], f"{where}.frequency")
        if not 0 <= freq <= MAX_RATE:
            raise SpecError(
                f"{where}.frequency", f"must be in [0, {MAX_RATE:g}] rad/s, got {freq:g}"
            )
        return Translation(
            "sinusoidal",
            _vector(table["value"], f"{where}.value"),
            amplitude=_vector(table["amplitude"], f"{where}.amplitude"),
            frequency=freq,
            phase=_number(table.get("phase", 0), f"{where}.phase"),
        )
    raise SpecError(f"{where}.kind", f"must be 'constant', 'linear' or 'sinusoidal', got {kind!r}")


def _constant_expression(text: str, where: str) -> float:
    """A positive finite constant written as an expression, e.g. "2*pi" (whitelist parser;
    the exact value is re-parsed where it is used, e.g. by the periodicity proof)."""
    from .expr import parse_expression

    node = parse_expression(text, where)
    if node.free_symbols:
        raise SpecError(where, f"must be a constant (no t), got {text!r}")
    import sympy

    try:  # float evaluation of the parsed tree (sympy's evalf may run for minutes on exp(exp(..)))
        value = float(sympy.lambdify((), node, modules="math")())
    except (ArithmeticError, ValueError, TypeError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise SpecError(where, f"must be a positive finite constant, got {text!r}")
    return value


def _parse_motion(raw: Any) -> MotionSpec:
    table = _check_keys(
        raw, "motion", {"kind", "rotation", "scale", "translation", "period", "horizon"}
    )
    kind = table.get("kind", "similarity")
    if kind == "similarity":
        _check_keys(table, "motion", {"kind", "rotation", "scale", "translation"})
        rot = _check_keys(
            table.get("rotation", {"axis": [0, 0, 1], "rate": 0}),
            "motion.rotation",
            {"axis", "rate"},
            {"axis", "rate"},
        )
        axis = given = _vector(rot["axis"], "motion.rotation.axis")
        norm = math.sqrt(sum(x * x for x in axis))
        if norm < 1e-9:
            raise SpecError("motion.rotation.axis", f"must be a nonzero vector, got {list(axis)}")
        axis = tuple(x / norm for x in axis)  # type: ignore[assignment]
        rate = _number(rot["rate"], "motion.rotation.rate")
        if abs(rate) > MAX_RATE:
            raise SpecError(
                "motion.rotation.rate", f"|rate| must be <= {MAX_RATE:g} rad/s, got {rate:g}"
            )
        scale = (
            _parse_scale(table["scale"], "motion.scale")
            if "scale" in table
            else Scale("constant", 1.0)
        )
        trans = (
            _parse_translation(table["translation"], "motion.translation")
            if "translation" in table
            else Translation("constant", (0.0, 0.0, 0.0))
        )
        return MotionSpec("similarity", axis, rate, scale, trans, axis_given=given)  # type: ignore[arg-type]
    if kind == "expression":
        _check_keys(table, "motion", {"kind", "period", "horizon"})
        if ("period" in table) == ("horizon" in table):
            raise SpecError(
                "motion", "an expression motion declares exactly one of 'period' or 'horizon'"
            )
        if "period" in table:
            if isinstance(table["period"], str):
                value = _constant_expression(table["period"], "motion.period")
                return MotionSpec("expression", period=value, period_text=table["period"].strip())
            return MotionSpec(
                "expression", period=float(_positive(table["period"], "motion.period"))
            )
        return MotionSpec(
            "expression", horizon=float(_positive(table["horizon"], "motion.horizon"))
        )
    raise SpecError("motion.kind", f"must be 'similarity' or 'expression', got {kind!r}")


# ----------------------------------------------------------------------------- agents
_AGENT_KEYS = {"id", "neighbors", "kp", "kd", "desired", "trajectory", "position", "velocity"}


def _parse_agent(raw: Any, k: int, motion: MotionSpec) -> Agent:
    where = f"agent#{k}"
    if isinstance(raw, dict) and isinstance(raw.get("id"), int) and not isinstance(raw["id"], bool):
        if 1 <= raw["id"] <= 10**9:
            where = f"agent[{raw['id']}]"
    table = _check_keys(raw, where, _AGENT_KEYS, {"id"})
    aid = table["id"]
    where = f"agent#{k}"
    if isinstance(aid, bool) or not isinstance(aid, int):
        raise SpecError(f"{where}.id", f"must be an integer, got {_type_name(aid)}")
    if not 1 <= aid <= 10**9:
        raise SpecError(f"{where}.id", f"must be in 1..1e9, got {aid}")
    where = f"agent[{aid}]"
    nbrs_raw = table.get("neighbors", [])
    if not isinstance(nbrs_raw, list):
        raise SpecError(
            f"{where}.neighbors", f"must be an array of agent ids, got {_type_name(nbrs_raw)}"
        )
    nbrs: list[int] = []
    for q, j in enumerate(nbrs_raw):
        if isinstance(j, bool) or not isinstance(j, int):
            raise SpecError(
                f"{where}.neighbors[{q}]", f"must be an agent id (integer), got {_type_name(j)}"
            )
        if j in nbrs:
            raise SpecError(f"{where}.neighbors", f"lists agent {j} twice")
        nbrs.append(j)
    leader = not nbrs
    kp = kd = None
    for gain in ("kp", "kd"):
        if gain in table:
            value = _positive(table[gain], f"{where}.{gain}")
            if value > MAX_GAIN:
                raise SpecError(
                    f"{where}.{gain}", f"must be <= {MAX_GAIN:g}, got {float(value):.4g}"
                )
            if gain == "kp":
                kp = value
            else:
                kd = value
        elif not leader:
            raise SpecError(f"{where}.{gain}", "required for a follower (an agent with neighbors)")
    desired = trajectory = None
    if motion.kind == "similarity":
        if "trajectory" in table:
            raise SpecError(
                f"{where}.trajectory", "only allowed with motion.kind = 'expression'; use 'desired'"
            )
        if "desired" not in table:
            raise SpecError(f"{where}.desired", "required key is missing (p_i*(0))")
        desired = _vector(table["desired"], f"{where}.desired")
    else:
        if "desired" in table:
            raise SpecError(
                f"{where}.desired", "not allowed with an expression motion; use 'trajectory'"
            )
        if "trajectory" not in table:
            raise SpecError(f"{where}.trajectory", "required key is missing (3 expressions in t)")
        traj = table["trajectory"]
        if not isinstance(traj, list) or len(traj) != 3:
            raise SpecError(f"{where}.trajectory", "must be an array of 3 expression strings in t")
        from .expr import parse_expression

        for q in range(3):
            parse_expression(traj[q], f"{where}.trajectory[{q}]")
        trajectory = tuple(traj)
    position = _vector(table["position"], f"{where}.position") if "position" in table else None
    velocity = _vector(table["velocity"], f"{where}.velocity") if "velocity" in table else None
    return Agent(aid, tuple(nbrs), kp, kd, desired, trajectory, position, velocity)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- entry points
def _decimalise(v: Any, where: str) -> Any:
    """Python values of a dict spec as the TOML parser would give them (floats as Decimal)."""
    if isinstance(v, bool):
        return v
    if isinstance(v, float):
        if v != v or v in (float("inf"), float("-inf")):
            raise SpecError(where or "spec", f"must be finite, got {v}")
        return Decimal(repr(v))
    if isinstance(v, Fraction):
        return Decimal(v.numerator) / Decimal(v.denominator)
    if isinstance(v, dict):
        return {k: _decimalise(x, f"{where}.{k}" if where else str(k)) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_decimalise(x, f"{where}[{k}]") for k, x in enumerate(v)]
    return v


def parse_spec(text: str, source: str = "<spec>") -> Spec:
    """Validate TOML text and return a :class:`Spec`; raise :class:`SpecError` otherwise."""
    try:
        raw = tomllib.loads(text, parse_float=Decimal)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(source, f"not valid TOML: {exc}") from None
    except RecursionError:
        raise SpecError(source, "not valid TOML: nested too deeply") from None
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return _spec_from_raw(raw, source, digest)


def _spec_from_raw(raw: Any, source: str, digest: str) -> Spec:
    if not isinstance(raw, dict):
        raise SpecError(source, f"must be a table of keys, got {_type_name(raw)}")
    # several mistakes are reported at once: each part is checked, the errors collected
    errors: list[SpecError] = []
    try:
        _check_keys(raw, "", {"name", "description", "motion", "agent"}, {"name", "agent"})
    except SpecError as e:
        errors.append(e)
        if "agent" not in raw or "name" not in raw:
            raise combined(errors) from None
    try:
        name = _string(raw["name"], "name", MAX_NAME)
        if not name.strip():
            raise SpecError("name", "must not be empty")
    except SpecError as e:
        errors.append(e)
    try:
        description = _string(raw.get("description", ""), "description", MAX_DESCRIPTION)
    except SpecError as e:
        errors.append(e)
    try:
        motion = _parse_motion(raw["motion"]) if "motion" in raw else MotionSpec("similarity")
    except SpecError as e:  # the agents depend on the motion: stop here
        raise combined([*errors, e]) from None
    agents_raw = raw["agent"]
    if not isinstance(agents_raw, list):
        raise SpecError("agent", "must be an array of tables ([[agent]])")
    if len(agents_raw) < 2:
        raise SpecError("agent", f"a formation needs at least 2 agents, got {len(agents_raw)}")
    if len(agents_raw) > MAX_AGENTS:
        raise SpecError(
            "agent", f"at most {MAX_AGENTS} agents are supported, got {len(agents_raw)}"
        )
    agents: list[Agent] = []
    seen: dict[int, int] = {}
    for k, a in enumerate(agents_raw, start=1):
        try:
            agent = _parse_agent(a, k, motion)
        except SpecError as e:
            errors.append(e)
            continue
        if agent.id in seen:
            errors.append(
                SpecError(f"agent#{k}.id", f"duplicate id {agent.id} (also agent#{seen[agent.id]})")
            )
            continue
        seen[agent.id] = k
        agents.append(agent)
    # ids of every agent table, parsed or not (a neighbour that failed to parse is not unknown)
    raw_ids = {a.get("id") for a in agents_raw if isinstance(a, dict)}
    for agent in agents:
        for q, j in enumerate(agent.neighbors):
            if j not in seen and j not in raw_ids:
                errors.append(
                    SpecError(f"agent[{agent.id}].neighbors[{q}]", f"unknown agent id {j}")
                )
    if errors:
        raise combined(errors)
    if not any(a.is_leader for a in agents):
        raise SpecError("agent", "no leader: every agent has neighbors (the leader has none)")
    _check_initial_bearings(motion, agents)
    return Spec(name, description, motion, tuple(agents), digest)


def _check_initial_bearings(motion: MotionSpec, agents: list[Agent]) -> None:
    """A follower that starts on a neighbour has an undefined initial bearing: an input error
    naming both agents (issue #15).  Positions not given default to the desired ones at t = 0
    (known here for similarity motions; for expressions only explicit positions are compared)."""
    by_id = {a.id: a for a in agents}
    s0 = motion.scale.mean + motion.scale.amplitude * math.sin(motion.scale.phase)

    def start(a: Agent):
        if a.position is not None:
            return a.position
        if motion.kind == "similarity" and a.desired is not None:
            return tuple(s0 * x for x in a.desired)  # the common translation cancels below
        return None

    scale = 0.0
    pairs = []
    for a in agents:
        for j in a.neighbors:
            b = by_id[j]
            if a.desired is not None and b.desired is not None:
                scale = max(scale, sum((x - y) ** 2 for x, y in zip(a.desired, b.desired)) ** 0.5)
            pairs.append((a, b))
    scale = max(scale * abs(s0), 1e-300)
    for a, b in pairs:
        pa, pb = start(a), start(b)
        if pa is None or pb is None:
            continue
        if a.position is None and b.position is None:
            continue  # both on their desired positions: checked as the desired bearing
        dist = sum((x - y) ** 2 for x, y in zip(pa, pb)) ** 0.5
        if dist <= 1e-9 * scale:
            raise SpecError(
                f"agent[{a.id}].position",
                f"coincides with agent {b.id}'s initial position: the initial bearing "
                f"g_{a.id}{b.id} is undefined",
            )


def load_spec(path: str | Path) -> Spec:
    """Read and validate a spec: a path to a TOML file, or TOML text itself.

    Parameters
    ----------
    path : str or Path
        A file path; a string that contains a newline or ``[[agent]]`` is taken as TOML text.

    Returns
    -------
    Spec
        Raises :class:`~bearcert.errors.SpecError` (field and problem named) when invalid.
    """
    if isinstance(path, str) and ("\n" in path or "[[agent]]" in path):
        return parse_spec(path, "<text>")
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise SpecError(str(path), f"cannot read file: {exc.strerror}") from None
    if len(data) > 50_000_000:
        raise SpecError(str(path), "file larger than 50 MB")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise SpecError(str(path), "not UTF-8 text") from None
    return parse_spec(text, str(path))
