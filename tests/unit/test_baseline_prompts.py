"""The NavGPT- and MapGPT-style baselines as their originals run them: what each step's one decision
call says, pinned by a snapshot of a hand-made step (the tiny world, step 2), and the calls they make.

Regenerate the snapshots with ``UPDATE_SNAPSHOTS=1`` after reviewing a change.
"""

from __future__ import annotations

import asyncio
import os
import re
from pathlib import Path
from typing import Any

import pytest
from langchain_core.messages import BaseMessage
from langgraph.store.memory import InMemoryStore

from profocus_graph.agents.graph_agent import initial_state
from profocus_graph.context import Context, agent_context
from profocus_graph.envs.synthetic import SyntheticWorld
from profocus_graph.graph import build_graph
from profocus_graph.models import load_models_config
from profocus_graph.roles.llm import llm_roles
from profocus_graph.roles.offline import offline_roles
from profocus_graph.testing import ScriptedChatModel
from tests.unit.tiny_world import TinyWorld

SNAPSHOTS = Path(__file__).parent / "snapshots"


def _text(m: BaseMessage) -> str:
    return m.content if isinstance(m.content, str) else "\n".join(b.get("text", "") for b in m.content if "text" in b)


def _images(m: BaseMessage) -> list[dict[str, Any]]:
    return [] if isinstance(m.content, str) else [b for b in m.content if b.get("type") == "image"]


class Replies:
    """Scripted decisions in order (or by ``rule`` from the request), a caption for every perceiver question."""

    def __init__(self, decisions: list[dict[str, Any]] = (), rule: Any = None):
        self.decisions, self.rule = list(decisions), rule
        self.requests: dict[str, list[list[BaseMessage]]] = {"decide": [], "caption": []}

    def __call__(self, messages: list[BaseMessage]) -> dict[str, Any]:
        if "asks you one question" in _text(messages[0]):
            self.requests["caption"].append(messages)
            return {"answer": "a hallway with a white door", "objects": []}
        self.requests["decide"].append(messages)
        if self.rule is not None:
            return self.rule(messages)
        return self.decisions[min(len(self.requests["decide"]), len(self.decisions)) - 1]


def run(agent: str, replies: Replies, world: Any = None, **settings: Any) -> dict[str, Any]:
    world = world or TinyWorld()
    chats = {r: ScriptedChatModel(script=[replies], repeat_last=True, model_name=r) for r in ("decider", "perceiver")}
    roles = {**offline_roles(), **llm_roles(load_models_config(preset="offline"), chat_models=chats, cache=None)}
    ep = world.episodes()[0] if isinstance(world, TinyWorld) else world.episodes("synthetic", "val")[0]
    env = world.env()
    env.reset(ep.task())
    ctx = agent_context(agent, Context(env=env, roles=roles), **settings)
    out = asyncio.run(
        build_graph()
        .compile(store=InMemoryStore())
        .ainvoke(initial_state(ep.task()), {"recursion_limit": 500}, context=ctx)
    )
    return out


def check_snapshot(name: str, messages: list[BaseMessage]) -> None:
    text = "".join(f"=== {m.type} ===\n{_text(m)}\n" for m in messages)
    path = SNAPSHOTS / name
    if os.environ.get("UPDATE_SNAPSHOTS") == "1":
        path.write_text(text, encoding="utf-8")
    assert text == path.read_text(encoding="utf-8"), f"{name} changed: review, then rerun with UPDATE_SNAPSHOTS=1"


# --------------------------------------------------------------------------- NavGPT-style
NAV_ROUTE = [
    {"action": "move", "waypoint": "W1", "reason": "I start by walking forward, as the instruction says."},
    {"action": "move", "waypoint": "W2", "reason": "The blue chair is ahead; I keep going forward past it."},
    {"action": "move", "waypoint": "W4", "reason": "The sofa should be to the right now."},
    {"action": "stop", "waypoint": None, "reason": "I am at the grey sofa."},
]


def test_navgpt_step_2_prompt_snapshot():
    # Follows NavGPT's one prompt per step (GengzeZhou/NavGPT @62cc22f): nav_src/prompt/planner_prompt.py
    # (VLN_GPT4_PROMPT: role, inputs, angle convention, guidance, think-then-act, the ID rule) and
    # nav_src/agent.py (modify_heading_angles: the eight directions with "Objects in 3m" and "Navigable
    # Viewpoints"; init_trajecotry / get_history / _construct_scratchpad: the history). Sentences are ours.
    replies = Replies(NAV_ROUTE)
    out = run("navgpt", replies)
    assert out["trajectory"] == ["A", "B", "D", "E"] and out["stop_reason"] == "decided"
    check_snapshot("navgpt_step2.txt", replies.requests["decide"][2])


def test_navgpt_makes_one_call_a_step_and_keeps_its_thoughts_in_the_history():
    replies = Replies(NAV_ROUTE)
    out = run("navgpt", replies)
    assert [(c["role"], c["call"]) for c in out["calls"]] == [("decider", "navgpt")] * 4  # no scanner, no captions
    human = _text(replies.requests["decide"][2][-1])
    history, now = human.split("What you observe now:")
    # earlier thoughts and actions verbatim, earlier viewpoints as one turn line and one scene line
    assert NAV_ROUTE[0]["reason"] in history and NAV_ROUTE[1]["reason"] in history and "Action: move to W2" in history
    assert "Observation: Turned 0.00 degrees, from heading right 0.00 to right 0.00.\nCurrent viewpoint W1:" in history
    # the full observation only for the current viewpoint: its eight directions, navigable viewpoints inside them
    assert now.count(" Navigable Viewpoints:") == 8 and "sector 0 at D" in now and "sector 0 at B" not in now
    assert "Rear Navigable Viewpoints: {'W1': 'right 180.00, 2.00m'}" in now
    assert "Right Navigable Viewpoints: {'W4': 'right 90.00, 2.00m'}" in now


def test_navgpt_may_walk_back_to_any_viewpoint_it_has_seen():
    route = [NAV_ROUTE[0], NAV_ROUTE[1], {"action": "move", "waypoint": "W3", "reason": "back to C"}, NAV_ROUTE[3]]
    out = run("navgpt", Replies(route))
    # W3 (C) was seen from B; from D the agent walks D → B → C along known edges
    assert out["trajectory"] == ["A", "B", "D", "B", "C"]
    assert out["steps_log"][2]["decision"]["jump"] is True and not out["fallbacks"]


# --------------------------------------------------------------------------- MapGPT-style
MAP_ROUTE = [
    {"action": "move", "waypoint": "1", "reason": "Walk forward first.", "plan": "Go to Place 1, then on ahead."},
    {"action": "move", "waypoint": "Place 2", "reason": "Ahead is on the way.", "plan": "plan written at step 1"},
    {"action": "move", "waypoint": "4", "reason": "The sofa is to the right.", "plan": "Go to Place 4 and stop."},
    {"action": "stop", "waypoint": None, "reason": "At the sofa.", "plan": "Done."},
]


def test_mapgpt_step_2_prompt_snapshot():
    # Follows MapGPT's one call per step (chen-judge/MapGPT @0d27d03): GPT/one_stage_prompt_manager.py
    # (the task description of make_r2r_json_prompts; make_map_prompt: Trajectory, Map, Supplementary Info;
    # make_action_options; the plan read back as Previous Planning) and GPT/api.py (gpt_infer: one image
    # per observed place, then the text). Sentences are ours; the tiny world's text stands in for images.
    replies = Replies(MAP_ROUTE)
    out = run("mapgpt", replies)
    assert out["trajectory"] == ["A", "B", "D", "E"] and out["stop_reason"] == "decided"
    check_snapshot("mapgpt_step2.txt", replies.requests["decide"][2])


def test_mapgpt_reads_its_plan_back_and_offers_stop_only_from_step_3():
    replies = Replies(MAP_ROUTE)
    out = run("mapgpt", replies)
    humans = [_text(r[-1]) for r in replies.requests["decide"]]
    assert "Previous Planning:\nNavigation has just begun; there is no plan yet." in humans[0]
    assert "Previous Planning:\nplan written at step 1\nAction options (step 2):" in humans[2]
    assert all("- stop" not in h for h in humans[:3]) and "Action options (step 3):\n- stop\n" in humans[3]
    assert "Trajectory: Place 0 1 2\n" in humans[2] and "History: step 0: go forward to Place 1 (Image 1)" in humans[2]
    assert [c["call"] for c in out["calls"]] == ["mapgpt"] * 4


def test_mapgpt_stopping_before_step_3_is_repaired_then_the_first_option_is_taken_and_recorded():
    early = {"action": "stop", "waypoint": None, "reason": "here?", "plan": ""}
    replies = Replies([MAP_ROUTE[0], early, early, MAP_ROUTE[2], MAP_ROUTE[3]])
    out = run("mapgpt", replies)
    note = _text(replies.requests["decide"][2][-1])
    assert "Stopping is not an option yet (only from step 3)" in note
    assert out["steps_log"][1]["decision"]["fallback"] is True and out["trajectory"][:3] == ["A", "B", "D"]
    assert any("before stopping is an option" in f["reason"] for f in out["fallbacks"])


# --------------------------------------------------------------------------- in an image world
@pytest.fixture(scope="module")
def houses(tmp_path_factory) -> SyntheticWorld:
    return SyntheticWorld(houses=1, episodes_per_house=2, root=tmp_path_factory.mktemp("syn"), panorama_size=(512, 256))


def _move_first(kind: str) -> Any:
    def reply(messages: list[BaseMessage]) -> dict[str, Any]:
        human = _text(messages[-1])
        if kind == "mapgpt":
            n = re.findall(r"^- \w[\w ]* to Place (\d+)", human, re.M)[0]
            return {"action": "move", "waypoint": n, "reason": "first", "plan": f"plan {n}"}
        names = re.findall(r"'(W\d+)': '", human.split("What you observe now")[1])
        return {"action": "move", "waypoint": names[0], "reason": "first"}

    return reply


def test_navgpt_captions_each_direction_once_per_viewpoint_where_the_world_has_no_text(houses):
    replies = Replies(rule=_move_first("navgpt"))
    out = run("navgpt", replies, world=houses, max_steps=3)
    calls = [(c["step"], c["call"]) for c in out["calls"]]
    assert all(calls.count((s, "navgpt")) == 1 for s in range(3))
    firsts = {}
    for s, vp in enumerate(out["trajectory"][:3]):
        firsts.setdefault(vp, s)
    for s in range(3):
        assert calls.count((s, "caption")) == (8 if firsts[out["trajectory"][s]] == s else 0)
    assert all(len(_images(m[-1])) == 1 for m in replies.requests["caption"])
    assert "a hallway with a white door" in _text(replies.requests["decide"][0][-1])


def test_mapgpt_attaches_one_view_per_observed_place_every_step(houses):
    replies = Replies(rule=_move_first("mapgpt"))
    out = run("mapgpt", replies, world=houses, max_steps=3)
    assert [c["call"] for c in out["calls"]] == ["mapgpt"] * 3
    for req in replies.requests["decide"]:
        human = _text(req[-1])
        shown = re.findall(r"^Image (\d+): attached image (\d+)$", human, re.M)
        images = _images(req[-1])
        assert len(images) == len(shown) >= 1 and [int(k) for _, k in shown] == list(range(1, len(shown) + 1))
        # every place seen so far but the start has its image, in place order
        places = sorted({int(p) for p in re.findall(r"Place (\d+)", human)} - {0})
        assert [int(n) for n, _ in shown] == places
    assert all(0 < c["pixels"] <= 640 * 480 * c["images"] for c in out["calls"])


def test_a_place_view_lost_from_the_store_is_said_and_recorded(houses, monkeypatch):
    from profocus_graph.memory import MemoryBank

    async def gone(self, viewpoint):
        return None

    monkeypatch.setattr(MemoryBank, "aget_view", gone)
    replies = Replies(rule=_move_first("mapgpt"))
    out = run("mapgpt", replies, world=houses, max_steps=1)
    assert "Image 1: (its image is no longer available)" in _text(replies.requests["decide"][0][-1])
    assert any("could not be read back" in f["reason"] for f in out["fallbacks"])
