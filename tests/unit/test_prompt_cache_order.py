"""Prompts ordered for providers' prefix caches: stable parts first, what changes step by step after.

The v2 orchestrator prompts are their v1 reordered — the same words, the step number moved from the
trajectory's header to the closing line — so two consecutive steps' prompts share everything up to the
end of the earlier trajectory caption, and a step's repeated calls share everything up to the query
history. The deciders' new versions (decide v3, all_candidates v2, navgpt v3, mapgpt v3) are their
previous versions reordered the same way: the step number to the closing line, and MapGPT's list of the
instruction before the list of the places' images. Measured on a whole episode against the fake server's simulated
prompt cache.
"""

from __future__ import annotations

import asyncio
import os
import re
from collections import Counter

import pytest

from profocus_graph.agents import make_agent
from profocus_graph.evaluation.estimate import fake_models
from profocus_graph.evaluation.runner import run_episode
from profocus_graph.fake_server import FakeOpenAIServer, prompt_text
from profocus_graph.models import load_models_config
from profocus_graph.prompts import PromptLibrary
from tests.fakes.tiny_mp3d import write_tiny_mp3d

REORDERED = ("orchestrator/query", "orchestrator/query_or_sufficient", "orchestrator/value")


DECIDERS = (  # (id, previous version, reordered version)
    ("decider/decide", 2, 3),
    ("decider/all_candidates", 1, 2),
    ("decider/navgpt", 2, 3),
    ("decider/mapgpt", 2, 3),
)
# per agent: the decider prompt's first section that grows step by step, and where it ends
GROWING = {
    "profocus": ("Where the agent has been so far:\n", "\n\nWhat the agent observes at its current position"),
    "navgpt": ("Your history:\n", "\n\nWhat you observe now:"),
    "mapgpt": ("Images of the places (attached after this text, in this order, or in words):\n", "\nHistory: "),
}


def _words(text: str) -> Counter[str]:
    return Counter(re.findall(r"[a-z0-9]+", text.lower()))


@pytest.mark.parametrize("pid", REORDERED)
def test_v2_is_v1_reordered_with_the_same_words(pid):
    lib = PromptLibrary()
    v1, v2 = lib.get(f"{pid}@1"), lib.get(f"{pid}@2")
    assert v1.variables == v2.variables and v1.output == v2.output
    values = {v: f"<{v}>" for v in v1.variables}
    a = dict(v1.render(**values))
    b = dict(v2.render(**values))
    assert a["system"] == b["system"]  # the role's instructions, unchanged and first
    assert _words(b["human"]) - _words(a["human"]) == Counter({"this": 1, "is": 1})  # "This is step N."
    assert not _words(a["human"]) - _words(b["human"])
    head = b["human"].split("<trajectory_caption>")[0]
    assert "<instruction>" in head and "<step>" not in head  # nothing that changes each step before the trajectory


@pytest.mark.parametrize(("pid", "old", "new"), DECIDERS)
def test_the_deciders_new_versions_are_the_old_reordered_with_the_same_words(pid, old, new):
    lib = PromptLibrary()
    a_p, b_p = lib.get(f"{pid}@{old}"), lib.get(f"{pid}@{new}")
    assert a_p.variables == b_p.variables and a_p.output == b_p.output
    values = {v: f"<{v}>" for v in a_p.variables}
    a, b = dict(a_p.render(**values)), dict(b_p.render(**values))
    assert a["system"] == b["system"]
    assert _words(a["human"]) == _words(b["human"])  # only the order changed
    assert a["human"] != b["human"]
    grows = next(f"<{v}>" for v in ("trajectory_caption", "images", "history") if v in a_p.variables)
    assert b["human"].startswith("Instruction:")  # the episode's instruction first, then what grows
    assert b["human"].index("<instruction>") < b["human"].index(grows) < b["human"].index("<step>")


def _run(agent: str, tmp_path) -> list[dict]:
    from profocus_graph.envs.mp3d_text import Mp3dTextWorld

    world = Mp3dTextWorld.from_root(write_tiny_mp3d(tmp_path / "text"))
    episode = world.episodes("r2r", "val_seen")[0]
    fixed = {"action": "move", "sufficient": False, "query": "Is there a doorway on this side?"}
    with FakeOpenAIServer(fixed=fixed, cache_style="deepseek") as srv:
        models = fake_models(load_models_config(preset="ds3-glm"), srv.url)
        rec = asyncio.run(run_episode(world, make_agent(agent, models=models, max_steps=3, max_queries=2), episode))
        assert rec["error"] is None
        return [dict(b) for b in srv.requests], rec


def _common(a: str, b: str) -> int:
    return len(os.path.commonprefix([a, b]))


def test_consecutive_steps_share_the_prompt_up_to_the_earlier_trajectory(tmp_path):
    bodies, rec = _run("profocus", tmp_path)
    firsts = {}
    for body in bodies:
        text = prompt_text(body)[1]
        if "look at more closely" in text and "(none yet)" in text:  # each step's first query
            firsts.setdefault(len(firsts), text)
    assert len(firsts) >= 3
    for t in range(2, len(firsts)):  # from step 2 on, the earlier step has a trajectory caption to share
        earlier, later = firsts[t - 1], firsts[t]
        caption_end = earlier.index("\n\nEgo-centric semantic map")  # the trajectory ends where the map begins
        # the caption's last sentence is where the agent is now ("Now at W1."), the rest only grows
        moves_end = earlier.rindex("Now at ", 0, caption_end)
        assert _common(earlier, later) >= moves_end, t  # system, instruction and the earlier trajectory's moves


def test_an_episode_caches_most_orchestrator_and_decider_input(tmp_path):
    _, rec = _run("profocus", tmp_path)
    text_calls = [c for c in rec["calls"] if c["role"] in ("orchestrator", "decider") and c["prompt_ref"]]
    total = sum(c["input_tokens"] for c in text_calls)
    cached = sum(c["cached_input_tokens"] for c in text_calls)
    assert total > 0 and cached / total >= 0.5
    assert any("orchestrator/query@2" in c["prompt_ref"] for c in text_calls)


def _decider_prompts(bodies: list[dict], head: str, end: str) -> list[str]:
    """Each step's decision prompt (first turns only: a repair turn continues the one before), in order."""
    out: list[str] = []
    for body in bodies:
        text = prompt_text(body)[1]
        first_turn = len(body.get("messages") or []) == 2
        if head in text and end in text and first_turn and (not out or out[-1] != text):
            out.append(text)
    return out


@pytest.mark.parametrize("agent", sorted(GROWING))
def test_consecutive_decisions_share_the_prompt_up_to_the_earlier_steps_record(agent, tmp_path):
    bodies, _ = _run(agent, tmp_path)
    head, end = GROWING[agent]
    prompts = _decider_prompts(bodies, head, end)
    assert len(prompts) >= 3
    grown = 0
    for earlier, later in zip(prompts, prompts[1:]):
        common = _common(earlier, later)
        start = earlier.index(head) + len(head)
        said = earlier.rindex("Instruction:")  # in the human message (MapGPT's system names the section too)
        assert common >= max(start, earlier.index("\n", said + len("Instruction: ")))  # system, instruction: whole
        section = earlier[start : earlier.index(end)]
        if agent == "mapgpt":
            section = ""  # a place's image is the latest view toward it and may change: only the instruction is sure
        elif agent == "profocus" and "Step 0:" not in section:
            section = ""  # nothing done yet: the start's placeholder, replaced by the first move
        elif agent == "profocus":  # the caption's last sentence is the current position ("Now at W2.")
            section = section[: section.rindex("Now at ")]
        if section:
            grown += 1
            assert common >= start + len(section), (agent, common, start + len(section))
    assert grown >= 1 or agent == "mapgpt"
