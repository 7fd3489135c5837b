"""The ProFocus graph's wiring and behaviour, with scripted roles on a hand-made world."""

from __future__ import annotations

import asyncio
import os
from pathlib import Path
from typing import Any

import pytest
from langgraph.checkpoint.memory import InMemorySaver
from langgraph.graph import END, START, StateGraph
from langgraph.store.memory import InMemoryStore

from profocus_graph.agents.graph_agent import GraphAgent, initial_state
from profocus_graph.context import Context
from profocus_graph.contracts import (
    Decision,
    FocusRegion,
    SemanticValues,
    Sufficiency,
    VisualQuery,
    WaypointValue,
)
from profocus_graph.graph import build_graph
from profocus_graph.state import ProFocusState
from tests.unit.scripted_roles import Script
from tests.unit.tiny_world import TinyWorld

SNAPSHOT = Path(__file__).parent / "snapshots" / "graph.mmd"


def run_episode(
    script: Script, ctx: Context | None = None, *, episode: int = 0, store=None, checkpointer=None
) -> dict[str, Any]:
    world = TinyWorld()
    ep = world.episodes()[episode]
    env = world.env()
    env.reset(ep.task())
    compiled = build_graph().compile(store=store or InMemoryStore(), checkpointer=checkpointer)
    context = (ctx or Context()).with_(env=env, roles=script.roles())
    out = asyncio.run(
        compiled.ainvoke(
            initial_state(ep.task()), {"recursion_limit": 500, "configurable": {"thread_id": "t"}}, context=context
        )
    )
    out["env_trajectory"] = [vp for vp, _, _ in env.trajectory]
    return out


def test_graph_shape_matches_snapshot():
    mermaid = build_graph().compile().get_graph().draw_mermaid()
    if os.environ.get("UPDATE_SNAPSHOTS") == "1":
        SNAPSHOT.write_text(mermaid)
    assert mermaid == SNAPSHOT.read_text(), "graph shape changed: review, then rerun with UPDATE_SNAPSHOTS=1"


def test_episode_runs_and_trajectory_matches_environment():
    out = run_episode(Script())
    assert out["done"] and out["stop_reason"] == "decided"
    assert out["trajectory"] == out["env_trajectory"]
    assert out["trajectory"][0] == "A" and len(out["steps_log"]) == 4


def test_scan_fans_out_one_call_per_view_per_step():
    s = Script()
    out = run_episode(s, Context(num_views=6))
    steps = len(out["steps_log"])
    assert s.count("scanner") == 6 * steps
    assert sorted(i.view_index for i in s.seen["scanner"][:6]) == list(range(6))


def test_perception_loop_stops_when_sufficient():
    s = Script(
        sufficiency=lambda i: Sufficiency(sufficient=len(i.query_history) >= 2),
        query=lambda i: VisualQuery(
            query=f"q{len(i.query_history)}", region=FocusRegion(heading_from=-30, heading_to=30)
        ),
    )
    out = run_episode(s, Context(max_queries=3))
    steps = len(out["steps_log"])
    assert s.count("perceiver") == 2 * steps
    assert all(log["loop_end"] == "sufficient" for log in out["steps_log"])
    # H_query grows within a step: the second query saw the first answer
    assert [len(i.query_history) for i in s.seen["query"][:2]] == [0, 1]


def test_perception_loop_never_exceeds_the_cap():
    s = Script(
        sufficiency=lambda i: Sufficiency(sufficient=False),
        query=lambda i: VisualQuery(
            query=f"q{len(i.query_history)}", region=FocusRegion(heading_from=-30, heading_to=30)
        ),
    )
    out = run_episode(s, Context(max_queries=2))
    steps = len(out["steps_log"])
    assert s.count("perceiver") == 2 * steps
    assert all(log["loop_end"] == "cap" and len(log["queries"]) == 2 for log in out["steps_log"])


def test_focus_crop_answers_only_what_is_in_the_region():
    seen = []
    s = Script(
        perceiver=lambda i: (
            seen.append(i) or __import__("profocus_graph.contracts", fromlist=["Perception"]).Perception(answer="ok")
        ),
        query=lambda i: (
            VisualQuery(query=None)
            if i.query_history
            else VisualQuery(query="left?", region=FocusRegion(heading_from=-100, heading_to=-80))
        ),
    )
    run_episode(s)
    first = seen[0]  # at A facing +y: the red chair is at (-1, 1) → heading -45°, outside [-100, -80]
    assert first.region.heading_from == -100 and all(-100 <= a.heading <= -80 for a in first.annotations)


def test_semantic_values_flow_into_the_tree():
    s = Script(
        value=lambda i: SemanticValues(
            values=tuple(WaypointValue(waypoint=c.label, value=0.77) for c in i.new_waypoints)
        )
    )
    out = run_episode(s)
    first = out["steps_log"][0]
    assert [c["value"] for c in first["candidates"]] == [0.77]
    assert first["top_k"][0]["v_path"] > 0.5  # root 0.5 blended with the child's 0.77


def test_decider_sees_only_the_top_k_with_memory_along_their_paths():
    s = Script(
        decider=lambda i: (
            Decision(action="stop") if i.step >= 3 else Decision(action="move", waypoint=i.candidates[-1].label)
        )
    )
    run_episode(s, Context(top_k=2))
    for inp in s.seen["decider"]:
        assert 1 <= len(inp.candidates) <= 2
    later = [inp for inp in s.seen["decider"] if inp.step >= 1]
    assert later and any(any("W0 (step 0)" in m for m in c.memory) for inp in later for c in inp.candidates)


def test_unknown_waypoint_gets_one_repair_turn_then_a_recorded_fallback():
    calls = []

    def decider(i):
        calls.append(i.note)
        return Decision(action="stop") if i.step >= 1 else Decision(action="move", waypoint="W99")

    s = Script(decider=decider)
    out = run_episode(s)
    assert calls[0] == "" and "W99" in calls[1]
    assert any(f["role"] == "decider" and "W99" in f["reason"] for f in out["fallbacks"])
    assert out["steps_log"][0]["decision"]["fallback"] is True


def test_missing_and_out_of_range_values_are_clipped_or_defaulted_and_recorded():
    s = Script(
        value=lambda i: (
            SemanticValues(values=(WaypointValue(waypoint=i.new_waypoints[0].label, value=1.7),))
            if i.step == 0
            else SemanticValues(values=())
        )
    )
    out = run_episode(s)
    reasons = [f["reason"] for f in out["fallbacks"]]
    assert any("clipped to 1.0" in r for r in reasons)
    assert any("no value for" in r for r in reasons)
    assert out["steps_log"][0]["candidates"][0]["value"] == 1.0


def test_ablations_change_only_what_they_should():
    base, nopp, nav, mapg, nobd = Script(), Script(), Script(), Script(), Script()
    run_episode(base)
    run_episode(nopp, Context(perception="passive"))
    run_episode(nav, Context(perception="none", reasoning="navgpt"))
    run_episode(mapg, Context(perception="none", reasoning="mapgpt"))
    run_episode(nobd, Context(reasoning="all-candidates"))
    assert base.count("query") > 0 and nopp.count("query") == 0 and nopp.count("describe") == nopp.count("decider")
    assert nav.count("query") == nav.count("value") == 0 and nav.count("navgpt_decider") > 0
    # the baselines bring their own observation: no ProFocus scanner call at all (the tiny world has text)
    assert nav.count("scanner") == mapg.count("scanner") == 0 and nav.count("perceiver") == 0
    assert all(c.adjacent for i in nav.seen["navgpt_decider"] for c in i.candidates)
    assert mapg.count("mapgpt_decider") > 0 and mapg.count("decider") == 0
    # MapGPT's options are the adjacent places, named by place number
    assert all(c.adjacent and c.label.isdigit() for i in mapg.seen["mapgpt_decider"] for c in i.candidates)
    # w/o BD-MCTS has its own decider and sees every frontier node; ProFocus at most k of them
    assert nobd.count("decider") == 0 and nobd.count("all_candidates_decider") > 0
    most = max(len(i.candidates) for i in nobd.seen["all_candidates_decider"])
    assert most >= max(len(i.candidates) for i in base.seen["decider"])


def test_step_cap_ends_the_episode():
    s = Script(decider=lambda i: Decision(action="move", waypoint=i.candidates[0].label))
    out = run_episode(s, Context(max_steps=2))
    assert out["stop_reason"] == "step-cap" and len(out["trajectory"]) >= 3


def test_graph_runs_as_a_subgraph_without_duplicating_records():
    compiled = build_graph().compile(store=InMemoryStore())
    parent = StateGraph(ProFocusState, context_schema=Context)
    parent.add_node("navigate", compiled)
    parent.add_edge(START, "navigate")
    parent.add_edge("navigate", END)
    app = parent.compile(store=InMemoryStore())
    world = TinyWorld()
    ep = world.episodes()[0]
    env = world.env()
    env.reset(ep.task())
    s = Script()
    out = asyncio.run(
        app.ainvoke(initial_state(ep.task()), {"recursion_limit": 500}, context=Context(env=env, roles=s.roles()))
    )
    ids = [c["id"] for c in out["calls"]]
    assert (
        len(ids)
        == len(set(ids))
        == s.count("scanner")
        + s.count("query")
        + s.count("sufficiency")
        + s.count("perceiver")
        + s.count("value")
        + s.count("decider")
    )
    assert out["done"] and out["trajectory"][0] == "A"


def test_episode_resumes_from_a_checkpoint_after_a_node_raised():
    reference = run_episode(Script())
    boom = {"armed": True}

    def flaky(i):
        if i.step == 1 and boom["armed"]:
            boom["armed"] = False
            raise RuntimeError("provider went away")
        return Script().behaviour["decider"](i)

    s = Script(decider=flaky)
    world = TinyWorld()
    ep = world.episodes()[0]
    env = world.env()
    env.reset(ep.task())
    compiled = build_graph().compile(store=InMemoryStore(), checkpointer=InMemorySaver())
    ctx = Context(env=env, roles=s.roles())
    config = {"recursion_limit": 500, "configurable": {"thread_id": "resume"}}
    with pytest.raises(RuntimeError, match="provider went away"):
        asyncio.run(compiled.ainvoke(initial_state(ep.task()), config, context=ctx))
    scans_before = s.count("scanner")
    out = asyncio.run(compiled.ainvoke(None, config, context=ctx))
    assert out["trajectory"] == reference["trajectory"]
    assert s.count("scanner") > scans_before  # later steps ran; the crashed step's scans were not redone
    assert s.count("scanner") == 8 * len(reference["steps_log"])


def test_graph_agent_reports_calls_fallbacks_and_steps():
    world = TinyWorld()
    ep = world.episodes()[0]
    env = world.env()
    env.reset(ep.task())
    agent = GraphAgent(roles=Script().roles())
    logs = []
    res = asyncio.run(agent.arun(ep.task(), env, on_step=logs.append))
    assert res.stopped and len(res.steps) == len(logs) == 4
    assert {c.role for c in res.calls} == {"scanner", "orchestrator", "perceiver", "decider"}


def test_observer_sees_every_phase_and_a_broken_one_cannot_break_the_episode():
    from profocus_graph.hooks import GraphObserver

    class Counting(GraphObserver):
        def __init__(self):
            self.events = []

        def __getattribute__(self, name):
            if name.startswith("on_"):
                return lambda **kw: object.__getattribute__(self, "events").append((name, kw["step"]))
            return object.__getattribute__(self, name)

    class Broken(GraphObserver):
        def on_decision(self, **kw):
            raise ValueError("recorder bug")

    seen = Counting()
    out = run_episode(Script(), Context(observer=seen))
    names = {n for n, _ in seen.events}
    assert names == {
        "on_observation",
        "on_scan",
        "on_semantic_map",
        "on_query",
        "on_values",
        "on_search",
        "on_decision",
        "on_step_end",
    }
    broken = Broken()
    out2 = run_episode(Script(), Context(observer=broken))
    assert broken.errors == len(out2["steps_log"]) and out2["trajectory"] == out["trajectory"]


def test_merged_sufficiency_mode_makes_one_orchestrator_call_per_query():
    asked = []

    def merged(i):
        asked.append(len(i.query_history))
        return (
            VisualQuery(query=None)
            if len(i.query_history) >= 2
            else VisualQuery(query=f"q{len(i.query_history)}", region=FocusRegion(heading_from=-30, heading_to=30))
        )

    s = Script(query_or_sufficient=merged)
    out = run_episode(s, Context(sufficiency_mode="merged"))
    steps = len(out["steps_log"])
    assert s.count("sufficiency") == 0 and s.count("query") == 0
    assert s.count("query_or_sufficient") == 3 * steps and s.count("perceiver") == 2 * steps


def test_memory_shared_by_candidates_is_given_once_per_decision():
    s = Script(
        decider=lambda i: (
            Decision(action="stop") if i.step >= 3 else Decision(action="move", waypoint=i.candidates[-1].label)
        )
    )
    run_episode(s, Context(top_k=3))
    multi = [i for i in s.seen["decider"] if len(i.candidates) >= 2 and i.step >= 1]
    assert multi
    for inp in multi:
        full = [m for c in inp.candidates for m in c.memory if not m.startswith("(also on this path")]
        assert len(full) == len(set(full))  # no context text repeated across candidates
