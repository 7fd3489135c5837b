"""Prompts ordered for providers' prefix caches: stable parts first, what changes step by step after.

The v2 orchestrator prompts are their v1 reordered — the same words, the step number moved from the
trajectory's header to the closing line — so two consecutive steps' prompts share everything up to the
end of the earlier trajectory caption, and a step's repeated calls share everything up to the query
history. Measured on a whole episode against the fake server's simulated prompt cache.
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
        assert _common(earlier, later) >= caption_end, t  # system, instruction and the whole earlier trajectory


def test_an_episode_caches_most_orchestrator_and_decider_input(tmp_path):
    _, rec = _run("profocus", tmp_path)
    text_calls = [c for c in rec["calls"] if c["role"] in ("orchestrator", "decider") and c["prompt_ref"]]
    total = sum(c["input_tokens"] for c in text_calls)
    cached = sum(c["cached_input_tokens"] for c in text_calls)
    assert total > 0 and cached / total >= 0.5
    assert any("orchestrator/query@2" in c["prompt_ref"] for c in text_calls)
