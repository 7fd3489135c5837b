"""Speculative orchestration (``Context.speculate``): the same prompts, the same results, fewer round trips."""

from __future__ import annotations

import asyncio
import time
from typing import Any

import pytest
from langchain_core.runnables import RunnableLambda

from profocus_graph.context import Context
from profocus_graph.contracts import CallRecord, FocusRegion, Sufficiency, VisualQuery
from profocus_graph.errors import ConfigError
from profocus_graph.models.usage import round_trips
from profocus_graph.roles.base import Role
from tests.unit.scripted_roles import Script
from tests.unit.test_graph import run_episode


def _looping(limit: int):
    """A query that keeps asking until ``limit`` answers, and a check that is sufficient at ``limit``."""

    def query(i: Any) -> VisualQuery:
        return VisualQuery(query=f"q{len(i.query_history)}", region=FocusRegion(heading_from=-30, heading_to=30))

    def check(i: Any) -> Sufficiency:
        return Sufficiency(sufficient=len(i.query_history) >= limit)

    return {"query": query, "sufficiency": check}


def _used(out: dict[str, Any]) -> list[tuple]:
    return [(c["step"], c["role"], c["call"]) for c in out["calls"] if not c.get("discarded")]


@pytest.mark.parametrize("speculate", ["query", "query+value"])
@pytest.mark.parametrize("limit", [1, 2, 3])
def test_speculation_changes_nothing_the_episode_uses(speculate, limit):
    plain, fast = Script(**_looping(limit)), Script(**_looping(limit))
    a = run_episode(plain, Context(max_queries=3))
    b = run_episode(fast, Context(max_queries=3, speculate=speculate))
    assert b["trajectory"] == a["trajectory"] and b["steps_log"] == a["steps_log"]
    assert b["fallbacks"] == a["fallbacks"]
    assert sorted(_used(b)) == sorted(_used(a))  # the same calls used, step by step
    # what every model saw: the inputs of the used calls are the sequential run's, in order
    for key in ("sufficiency", "perceiver", "decider"):
        assert [i.model_dump() for i in fast.seen[key]] == [i.model_dump() for i in plain.seen[key]]
    used_queries = [i.model_dump() for i in fast.seen["query"]]
    assert all(q in used_queries for q in (i.model_dump() for i in plain.seen["query"]))
    assert [i.model_dump() for i in fast.seen["value"]][: len(plain.seen["value"])] or not plain.seen["value"]


def test_speculation_records_what_it_discarded():
    out = run_episode(Script(**_looping(1)), Context(max_queries=3, speculate="query+value"))
    discarded = [c for c in out["calls"] if c.get("discarded")]
    steps = len(out["steps_log"])
    # sufficient at the first check: the query asked alongside it is dropped, the values are used
    assert [c["call"] for c in discarded] == ["query"] * steps
    assert all("speculative" in c["notes"][-1] for c in discarded)
    values = [c for c in out["calls"] if c["call"] == "value"]
    assert values and not any(c.get("discarded") for c in values)


def test_insufficient_checks_discard_the_values_asked_alongside():
    out = run_episode(Script(**_looping(3)), Context(max_queries=3, speculate="query+value"))
    by_step: dict[int, list[str]] = {}
    for c in out["calls"]:
        if c.get("discarded"):
            by_step.setdefault(c["step"], []).append(c["call"])
    assert by_step and all(calls == ["value", "value"] for calls in by_step.values())


def test_speculate_is_validated():
    with pytest.raises(ConfigError, match="speculate"):
        Context().with_(speculate="always")


class _Slow(Role[Any, Any]):
    """A role that takes ``delay`` seconds and records when it ran."""

    def __init__(self, answer: Any, key: str, delay: float) -> None:
        self.answer, self.role, self.call_name, self.delay = answer, key, key, delay

    async def acall(self, input: Any, config: Any = None) -> tuple[Any, CallRecord]:
        t0 = time.perf_counter()
        await asyncio.sleep(self.delay)
        rec = CallRecord(
            role=self.role, call=self.call_name, prompt_ref=f"{self.role}@1", seconds=time.perf_counter() - t0
        )
        return self.answer(input), rec


def test_speculation_overlaps_the_check_with_the_next_query_and_the_values():
    behaviour = Script(**_looping(2)).behaviour
    roles = {k: _Slow(f, k, 0.05) for k, f in behaviour.items()}

    def trips(speculate: str) -> list[int]:
        s = Script()
        s.roles = lambda: roles  # type: ignore[method-assign]
        out = run_episode(s, Context(max_queries=3, speculate=speculate, max_steps=2))
        steps = sorted({c["step"] for c in out["calls"]})
        return [round_trips([c for c in out["calls"] if c["step"] == st]) for st in steps]

    # per step: 8 scans (1) + q p s q p s (6) + value + decide (2) = 9; speculating: 1 + q p [s‖q] p [s‖v] + d = 7
    assert trips("off") == [9, 9]
    assert trips("query+value") == [7, 7]


def test_round_trips_count_overlapping_calls_once():
    def rec(start: float, seconds: float, **kw: Any) -> dict[str, Any]:
        return {"role": "r", "call": "c", "prompt_ref": "p@1", "started_at": start, "seconds": seconds, **kw}

    calls = [rec(0, 1), rec(0.1, 1), rec(1.15, 0.5), rec(2, 1), rec(2.5, 1), rec(9, 1, cache_hit=True)]
    assert round_trips(calls) == 3
    assert round_trips([rec(0, 1), {**rec(0, 1), "prompt_ref": None}]) == 1  # offline roles reach no model


def test_a_plain_runnable_role_gets_a_start_time():
    s = Script()
    out = run_episode(s)
    assert all(isinstance(c["started_at"], float) for c in out["calls"])
    assert isinstance(s.roles()["query"], RunnableLambda)
