"""Each ablation changes one thing: its prompts differ from ProFocus's only where the ablation says.

The same hand-made episode (the tiny world, the same scripted replies, the same route) runs as
ProFocus, w/o BD-MCTS and w/o PP through the LLM roles; the prompts of every call kind are compared.
"""

from __future__ import annotations

import asyncio
import re
from typing import Any

import numpy as np
import pytest
from langchain_core.messages import BaseMessage
from langgraph.store.memory import InMemoryStore

from profocus_graph.agents.graph_agent import initial_state
from profocus_graph.context import Context, agent_context
from profocus_graph.contracts import ViewImage
from profocus_graph.envs.synthetic import SyntheticWorld
from profocus_graph.graph import build_graph
from profocus_graph.models import load_models_config
from profocus_graph.nodes.describe import tiles
from profocus_graph.roles.llm import llm_roles
from profocus_graph.roles.offline import offline_roles
from profocus_graph.testing import ScriptedChatModel
from tests.unit.tiny_world import TinyWorld

ANSWER, DESCRIPTION = "a blue wooden chair", "a hall with a grey sofa"
ROUTE = ["W1", "W2"]  # A → B → D, then stop


def _text(m: BaseMessage) -> str:
    return m.content if isinstance(m.content, str) else "\n".join(b.get("text", "") for b in m.content if "text" in b)


KINDS = (
    ("query", "look at more closely"),
    ("sufficiency", "have been asking a perception agent"),
    ("value", "just discovered new waypoints"),
    ("describe", "from your description alone"),
    ("answer", "asks you one question"),
    ("decide", "decision agent"),
)


class Replies:
    def __init__(self) -> None:
        self.requests: dict[str, list[list[BaseMessage]]] = {}
        self.asked = 0

    def __call__(self, messages: list[BaseMessage]) -> dict[str, Any]:
        system = _text(messages[0])
        kind = next(k for k, phrase in KINDS if phrase in system)
        self.requests.setdefault(kind, []).append(messages)
        if kind == "query":
            self.asked += 1
            return {"query": "What colour is the chair?", "region": {"heading_from": -40, "heading_to": 40}}
        if kind == "sufficiency":
            return {"sufficient": True}
        if kind == "value":
            labels = set(re.findall(r"\bW\d+\b", _text(messages[-1]).split("ew waypoints", 1)[-1]))
            return {"values": [{"waypoint": w, "value": 0.5} for w in sorted(labels)]}
        if kind in ("answer", "describe"):
            return {"answer": ANSWER if kind == "answer" else DESCRIPTION, "objects": []}
        n = len(self.requests["decide"])
        return {"action": "move", "waypoint": ROUTE[n - 1]} if n <= len(ROUTE) else {"action": "stop"}


def run(agent: str) -> Replies:
    world = TinyWorld()
    replies = Replies()
    chats = {r: ScriptedChatModel(script=[replies], repeat_last=True) for r in ("orchestrator", "perceiver", "decider")}
    # the scanner stays offline: the tiny world is text, and no ablation changes the scan
    roles = {**offline_roles(), **llm_roles(load_models_config(preset="offline"), chat_models=chats, cache=None)}
    ep = world.episodes()[0]
    env = world.env()
    env.reset(ep.task())
    ctx = agent_context(agent, Context(env=env, roles=roles))
    out = asyncio.run(
        build_graph()
        .compile(store=InMemoryStore())
        .ainvoke(initial_state(ep.task()), {"recursion_limit": 500}, context=ctx)
    )
    assert out["trajectory"] == ["A", "B", "D"], agent
    return replies


@pytest.fixture(scope="module")
def prompts() -> dict[str, Replies]:
    return {name: run(name) for name in ("profocus", "profocus-no-bdmcts", "profocus-no-pp")}


def _messages(r: Replies, kind: str) -> list[list[str]]:
    return [[_text(m) for m in req] for req in r.requests.get(kind, [])]


def test_without_bd_mcts_only_the_decision_prompt_changes_and_only_in_its_candidates(prompts):
    base, ablated = prompts["profocus"], prompts["profocus-no-bdmcts"]
    for kind in ("query", "sufficiency", "answer", "value"):
        assert _messages(base, kind) == _messages(ablated, kind), kind
    assert len(_messages(base, "decide")) == len(_messages(ablated, "decide")) == 3
    for (b_sys, b_hum), (a_sys, a_hum) in zip(_messages(base, "decide"), _messages(ablated, "decide")):
        b_par, a_par = b_sys.split("\n\n"), a_sys.split("\n\n")
        # the system message: only what the search did (its first paragraph) and the scores it gave
        assert [i for i, (x, y) in enumerate(zip(b_par, a_par)) if x != y] == [0, 1] and len(b_par) == len(a_par)
        assert "narrowed the choice" in b_par[0] and "no\nsearch has ranked or filtered them" in a_par[0]
        assert "path value" in b_par[1] and "path value" not in a_par[1]
        b_hum_par, a_hum_par = b_hum.split("\n\n"), a_hum.split("\n\n")
        diff = [i for i, (x, y) in enumerate(zip(b_hum_par, a_hum_par)) if x != y]
        # the human message: only the candidate list (every discovered waypoint, no search scores)
        assert all(b_hum_par[i].startswith("Candidate waypoints") for i in diff) and len(b_hum_par) == len(a_hum_par)
        assert "score" not in a_hum and "path value" not in a_hum


def _without_answers(texts: list[list[str]]) -> list[list[str]]:
    qa = re.compile(rf"Q: [^\n]*? A: (?:{ANSWER}|{DESCRIPTION})")
    return [[qa.sub("<Q&A>", t) for t in req] for req in texts]


def test_without_pp_the_prompts_differ_only_in_the_answers(prompts):
    base, ablated = prompts["profocus"], prompts["profocus-no-pp"]
    assert (
        "query" not in ablated.requests and "sufficiency" not in ablated.requests and "answer" not in ablated.requests
    )
    assert len(_messages(ablated, "describe")) == len(_messages(base, "answer")) == 3  # one each a step
    # value and decision prompts are the same once each step's question and answer are blanked out
    for kind in ("value", "decide"):
        assert _without_answers(_messages(base, kind)) == _without_answers(_messages(ablated, kind)), kind
        assert _messages(base, kind) != _messages(ablated, kind)  # … and they do carry the answers


def test_without_pp_the_panorama_goes_at_the_crops_resolution_in_tiles(tmp_path):
    """The pixel budgets side by side: ProFocus's crops are cut from the panorama at its own resolution;
    the passive description sends the whole panorama at that resolution, as four 90° tiles."""
    world = SyntheticWorld(houses=1, episodes_per_house=1, root=tmp_path, panorama_size=(1024, 512))
    sent: list[Any] = []

    def describe(messages: list[BaseMessage]) -> dict[str, Any]:
        sent.append(messages)
        return {"answer": DESCRIPTION, "objects": []}

    chats = {"perceiver": ScriptedChatModel(script=[describe], repeat_last=True)}
    roles = {**offline_roles(), **llm_roles(load_models_config(preset="offline"), chat_models=chats, cache=None)}
    ep = world.episodes("synthetic", "val")[0]
    env = world.env()
    env.reset(ep.task())
    ctx = agent_context("profocus-no-pp", Context(env=env, roles=roles), max_steps=1)
    out = asyncio.run(
        build_graph()
        .compile(store=InMemoryStore())
        .ainvoke(initial_state(ep.task()), {"recursion_limit": 500}, context=ctx)
    )
    (call,) = [c for c in out["calls"] if c["call"] == "describe"]
    assert call["images"] == 4 and call["pixels"] == 1024 * 512  # all of it: 0.52 MP, not a 0.26 MP thumbnail
    blocks = [b for b in sent[0][-1].content if b.get("type") == "image"]
    assert len(blocks) == 4
    # 256 px per 90° tile = 2.84 px/degree, the density a 90° focus crop of this panorama is cut at
    parts = tiles(ViewImage(pixels=np.zeros((512, 1024, 3), np.uint8)), 4)
    assert [p.size for p in parts] == [(256, 512)] * 4
    assert [(p.heading_from, p.heading_to) for p in parts] == [(-180, -90), (-90, 0), (0, 90), (90, 180)]
