"""The validated route replays the previous lambda fraction's enclosure (route._replay, issue
#24): a rigorous enclosure of the same true solution, so the next fraction's entry tests run on
its piece ends instead of computing it again; a failure that a fresh run would repeat exactly is
raised without recomputing it, and anything else is enclosed afresh."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from bearcert import parse_spec
from bearcert.model.formation import Formation as Model
from bearcert.model.validated import route
from bearcert.model.validated.enclosure import EncOutcome

from .helpers import two_agent_spec


def _spec():
    return parse_spec(two_agent_spec(position="[0.1, 1.1, 0]", velocity="[0, 0, 0]"))


def test_a_failure_that_a_fresh_run_repeats_is_enclosed_once(monkeypatch) -> None:
    """Every fraction's enclosure fails the same way (not a budget): computed once, then every
    later fraction replays it (its entry tests on the recorded pieces) and fails with the same
    named reason."""
    calls: list[int] = []
    real = route.enclose

    def failing(*a, **k):
        calls.append(1)
        enc = real(*a, **{**k, "stop": None, "max_work": 2})  # two true pieces, before entry
        return replace(
            enc,
            status="failed: bootstrap failed (error radius grows too fast)",
            outcome=EncOutcome.FAILED,
        )

    monkeypatch.setattr(route, "enclose", failing)
    res = route.run(Model(_spec()), budget=500)
    assert not res.ok and "bootstrap failed" in res.summary, res.summary
    assert "lambda = 0.5 x" in res.summary  # every fraction was tried ...
    assert len(calls) == 1  # ... on one enclosure


def test_a_budget_failure_is_not_replayed_as_a_failure(monkeypatch) -> None:
    calls: list[int] = []
    real = route.enclose

    def short(*a, **k):
        calls.append(1)
        enc = real(*a, **{**k, "stop": None, "max_work": 6})
        return replace(enc, status="failed: work budget reached", outcome=EncOutcome.WORK_BUDGET)

    monkeypatch.setattr(route, "enclose", short)
    res = route.run(Model(_spec()), budget=500)
    assert not res.ok and "work budget" in res.summary
    assert len(calls) == 1  # a budget failure ends the route (shared budget): no second run


def test_the_replay_certifies_from_the_recorded_pieces_like_a_fresh_run(monkeypatch) -> None:
    """The first fraction's attempt is made to fail after its enclosure (in the assembly); the
    second fraction replays the recorded enclosure, cut where its followers have entered, and
    gives the same certificate as a fresh run of that fraction alone."""
    spec = _spec()
    fresh = route.run(Model(spec), fractions=(0.85,))
    assert fresh.ok, fresh.summary
    calls: list[int] = []
    real_enclose, real_assemble = route.enclose, route._assemble

    def enclose(*a, **k):
        calls.append(1)
        return real_enclose(*a, **k)

    def assemble(data, loc, recs, parents, t_all, *a, **k):
        if assemble.first:  # the first fraction's attempt
            assemble.first = False
            raise route.CannotProveError("test", "first attempt refused")
        return real_assemble(data, loc, recs, parents, t_all, *a, **k)

    assemble.first = True  # type: ignore[attr-defined]
    monkeypatch.setattr(route, "enclose", enclose)
    monkeypatch.setattr(route, "_assemble", assemble)
    res = route.run(Model(spec), fractions=(0.9, 0.85))
    assert res.ok, res.summary
    assert len(calls) == 1  # the 0.85 attempt ran on the 0.9 enclosure
    assert res.lambda_fraction == 0.85
    assert res.t_entry <= fresh.t_entry + 1e-12
    for e, er in ((er.edge, er) for f in res.followers.values() for er in f.envelopes):
        ef = next(x for f in fresh.followers.values() for x in f.envelopes if x.edge == e)
        assert er.rate == ef.rate
        assert np.isclose(er.constant, ef.constant, rtol=1e-9)


def test_groups_leave_bottom_up_under_the_descendants_policy() -> None:
    """blockenc.leaving (the rule the replay checks): a chain 1 <- 2 <- 3 <- 4 in groups {1, 2},
    {3, 4}; "descendants": a group leaves once its followers are inside and every child outside
    it has left."""
    from bearcert.model.validated import blockenc as be
    from bearcert.model.validated.system import FormationSystem

    S = FormationSystem([[0], [1], [2], [3]], [3.0] * 4, [10.0] * 4,
                        [[(1.0, 0, 0)], [(0, 1.0, 0)], [(-1.0, 0, 0.5)], [(0, -1.0, 0)]],
                        1, 0.4, (0, 0, 1))  # fmt: skip
    groups = be.consecutive_groups(4, 2)
    assert be.leaving(S, groups, {0, 1}, "descendants").tolist() == [False, False]
    assert be.leaving(S, groups, {2, 3}, "descendants").tolist() == [False, True]
    assert be.leaving(S, groups, {0, 1, 2, 3}, "descendants").tolist() == [True, True]
    assert be.leaving(S, groups, {0, 1}, "entry").tolist() == [True, False]
    assert be.leaving(S, groups, {0, 1}, "children").tolist() == [False, False]
    assert be.leaving(S, groups, {0, 1, 2}, "children").tolist() == [True, False]


def test_a_block_enclosure_failure_is_enclosed_once(monkeypatch) -> None:
    """The same from route.BLOCK_FROM followers on (the block enclosure; shallow-10): no group
    has left or would leave, so a fresh run would repeat the failure."""
    from . import validated_shapes as shapes

    calls: list[int] = []
    real = route.block_enclose

    def failing(*a, **k):
        calls.append(1)
        enc = real(*a, **{**k, "stop": None, "inside": None, "max_work": 2})
        return replace(
            enc,
            status="failed: bootstrap failed (error radius grows too fast)",
            outcome=EncOutcome.FAILED,
        )

    monkeypatch.setattr(route, "block_enclose", failing)
    spec = parse_spec(shapes.SHAPES["shallow-10"]())
    assert sum(1 for a in spec.agents if a.neighbors) >= route.BLOCK_FROM
    res = route.run(Model(spec), budget=500)
    assert not res.ok and "bootstrap failed" in res.summary, res.summary
    assert "lambda = 0.5 x" in res.summary
    assert len(calls) == 1
