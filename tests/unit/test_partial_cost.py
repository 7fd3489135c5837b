"""An episode that fails mid-way still records what it spent: its calls and fallbacks up to the failure."""

from __future__ import annotations

import asyncio
from collections import Counter

import pytest

from profocus_graph.agents.base import partial_of
from profocus_graph.agents.graph_agent import GraphAgent
from profocus_graph.contracts import Decision
from profocus_graph.errors import ModelError
from profocus_graph.evaluation.runner import run_episode
from tests.unit.scripted_roles import Script
from tests.unit.tiny_world import TinyWorld


def _decide_then_fail(inp):
    if inp.step >= 1:
        raise RuntimeError("decider endpoint went away")
    return Decision(action="move", waypoint=inp.candidates[0].label)


def _dead_endpoint(inp):
    if inp.step >= 1:
        raise ModelError("decider/decide with openai:m at http://127.0.0.1:9/v1 is unreachable")
    return Decision(action="move", waypoint=inp.candidates[0].label)


def _run(script: Script) -> dict:
    world = TinyWorld()
    agent = GraphAgent("profocus")
    agent.roles = script.roles()
    return asyncio.run(run_episode(world, agent, world.episodes()[0]))


def test_a_failed_episode_keeps_the_calls_it_made_before_and_during_the_failing_step():
    script = Script(decider=_decide_then_fail)
    rec = _run(script)
    assert rec["error"] and rec["error"].startswith("RuntimeError: decider endpoint went away"), rec["error"]
    by_step = Counter(c["step"] for c in rec["calls"])
    # step 0 ran whole (flushed by act); step 1 ran up to the decision (staged, never flushed): both kept
    assert by_step[0] > 0 and by_step[1] > 0 and set(by_step) == {0, 1}, by_step
    scans_seen = script.count("scanner")
    assert sum(1 for c in rec["calls"] if c["role"] == "scanner") == scans_seen  # each call once, none twice
    assert rec["usage"]["calls"] == len(rec["calls"])


def test_a_finished_episode_records_the_same_calls_as_before():
    ok, failing = _run(Script()), _run(Script(decider=_decide_then_fail))
    assert not ok["error"] and ok["stopped"]
    step0 = [(c["role"], c["call"]) for c in ok["calls"] if c["step"] == 0]
    assert step0 == [(c["role"], c["call"]) for c in failing["calls"] if c["step"] == 0]


def test_the_error_keeps_its_type_so_the_cli_still_names_role_model_and_url():
    world = TinyWorld()
    agent = GraphAgent("profocus")
    agent.roles = Script(decider=_dead_endpoint).roles()
    ep = world.episodes()[0]
    env = world.env()
    env.reset(ep.task())
    with pytest.raises(ModelError, match="127.0.0.1:9") as caught:  # a ProFocusError: the CLI's friendly message
        asyncio.run(agent.arun(ep.task(), env))
    spent = partial_of(caught.value)
    assert spent is not None and {c.step for c in spent.calls} == {0, 1}
