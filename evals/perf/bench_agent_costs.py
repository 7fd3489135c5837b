"""Benchmark (not a test): what each agent of the paper's comparison costs per step, over HTTP.

Runs ProFocus, w/o BD-MCTS, w/o PP, NavGPT-style and MapGPT-style on bundled-world episodes with
*every* role an LLM role talking to a local fake OpenAI server (``tests/fakes/openai_server.py``), so
the real client, prompts, image encoding and records are exercised. The server answers each request
from its JSON schema (the output type the role asks for) with a valid, plain reply: the decider moves
to the first option it is shown and stops at step 5, so every agent walks episodes of the same length.

Usage is counted the way a provider would bill it: text input tokens as characters / 4, and image
tokens as one per 28×28-pixel patch of each image *as sent* (the Qwen2.5/3-VL rule; the paper's VLMs
are Qwen3-VL and GLM-4.5V). Prints, per agent: model calls, input tokens (text and image) and pixels
per step, by role; writes each baseline's prompt at step 2 of the first episode under ``--out``.

    .venv/bin/python evals/perf/bench_agent_costs.py [--episodes 50] [--out /tmp/agent-costs]
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import math
import re
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository, for tests/fakes

from profocus_graph.agents.graph_agent import make_graph_agent  # noqa: E402
from profocus_graph.envs.synthetic import bundled_world  # noqa: E402
from profocus_graph.models import load_models_config  # noqa: E402
from profocus_graph.roles.llm import llm_roles  # noqa: E402
from tests.fakes.openai_server import FakeOpenAIServer, Reply  # noqa: E402

AGENTS = ("profocus", "profocus-no-bdmcts", "profocus-no-pp", "navgpt", "mapgpt")
STOP_AT = 5
KEY_ENV = "PROFOCUS_BENCH_KEY"


def _parts(message: dict[str, Any]) -> tuple[str, list[str]]:
    c = message.get("content")
    if isinstance(c, str):
        return c, []
    text = "\n".join(p.get("text", "") for p in c or [] if p.get("type") == "text")
    return text, [p["image_url"]["url"] for p in c or [] if p.get("type") == "image_url"]


def _image_tokens(url: str) -> tuple[int, int]:
    """(tokens, pixels) of a data-URL image: one token per 28×28 patch of the image as sent."""
    raw = np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8)
    h, w = cv2.imdecode(raw, cv2.IMREAD_GRAYSCALE).shape[:2]
    return math.ceil(w / 28) * math.ceil(h / 28), w * h


def _schema_name(body: dict[str, Any]) -> str:
    rf = body.get("response_format") or {}
    if rf.get("type") == "json_schema":
        return rf["json_schema"]["name"]
    tools = body.get("tools") or []
    return tools[0]["function"]["name"] if tools else "?"


def _decision(name: str, human: str) -> dict[str, Any]:
    found = re.search(r"this is step (\d+)", human) or re.search(r"Action options \(step (\d+)\)", human)
    step = int(found[1]) if found else 0
    if name == "PlannedDecision":
        places = re.findall(r"^- [\w ]+ to Place (\d+)", human, re.M)
        if step >= STOP_AT and "\n- stop\n" in human + "\n":
            return {"action": "stop", "waypoint": None, "reason": "bench", "plan": "done"}
        return {"action": "move", "waypoint": places[0], "reason": "bench", "plan": f"go to Place {places[0]}"}
    if step >= STOP_AT:
        return {"action": "stop", "waypoint": None, "reason": "bench"}
    if "What you observe now" in human:  # NavGPT-style: the first navigable viewpoint listed
        label = re.findall(r"'(W\d+)': '", human.split("What you observe now", 1)[1])[0]
    else:
        label = re.findall(r"^(W\d+) \(id", human.split("Candidate waypoints", 1)[1], re.M)[0]
    return {"action": "move", "waypoint": label, "reason": "bench"}


class Backend:
    """Valid replies by output schema, with provider-style usage; keeps every request."""

    def __init__(self) -> None:
        self.usage: list[dict[str, int]] = []

    def reply(self, name: str, human: str) -> dict[str, Any]:
        if name == "ScanResult":
            return {"view_index": 0, "detections": [{"label": "door", "box": [10, 10, 60, 90]}]}
        if name == "VisualQuery":
            if "] A: " in human:  # one query a step, then sufficient
                return {"query": None, "region": None, "reason": "enough"}
            return {"query": "Is there a doorway?", "region": {"heading_from": -45, "heading_to": 45}, "reason": "r"}
        if name == "Sufficiency":
            return {"sufficient": True, "reason": "seen"}
        if name == "SemanticValues":
            labels = dict.fromkeys(re.findall(r"^(W\d+) \(id", human, re.M))
            return {"values": [{"waypoint": w, "value": 0.5, "reason": "r"} for w in labels]}
        if name == "Perception":
            return {"answer": "a doorway with a wooden frame next to a white wall", "objects": []}
        return _decision(name, human)

    def __call__(self, body: dict[str, Any]) -> Reply:
        text_chars, image_tokens = 0, 0
        for m in body["messages"]:
            t, urls = _parts(m)
            text_chars += len(t)
            image_tokens += sum(_image_tokens(u)[0] for u in urls)
        human, _ = _parts(body["messages"][-1])
        content = json.dumps(self.reply(_schema_name(body), human))
        usage = {"prompt_tokens": text_chars // 4 + image_tokens, "completion_tokens": max(1, len(content) // 4)}
        self.usage.append({"text": text_chars // 4, "image": image_tokens})
        return Reply(content=content, usage=usage)


async def run_agent(name: str, url: str, episodes: list[Any], world: Any) -> list[dict[str, Any]]:
    cfg = load_models_config(
        preset="gpt-4o",
        overrides=[f"*.base_url={url}", f"*.api_key_env={KEY_ENV}", "*.model=openai:fake", "*.structured=json_schema"],
    )
    agent = make_graph_agent(name, roles=llm_roles(cfg, cache=None))
    out = []
    for ep in episodes:
        env = world.env()
        env.reset(ep.task())
        res = await agent.arun(ep.task(), env)
        out.append({"steps": len(res.steps), "calls": [c.model_dump() for c in res.calls]})
    return out


def summarise(name: str, runs: list[dict[str, Any]], backend: Backend) -> dict[str, Any]:
    steps = sum(r["steps"] for r in runs)
    by_role: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    for r in runs:
        for c in r["calls"]:
            row = by_role[c["role"]]
            row["calls"] += 1
            row["input_tokens"] += c["input_tokens"]
            row["images"] += c["images"]
            row["pixels"] += c["pixels"]
    total = {k: sum(v[k] for v in by_role.values()) for k in ("calls", "input_tokens", "images", "pixels")}
    total["text_tokens"] = sum(u["text"] for u in backend.usage)
    total["image_tokens"] = sum(u["image"] for u in backend.usage)
    return {"agent": name, "steps": steps, "per_step": {k: v / steps for k, v in total.items()}, "by_role": by_role}


def main() -> None:
    import os

    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--out", default="/tmp/agent-costs")
    args = ap.parse_args()
    os.environ.setdefault(KEY_ENV, "bench-key")
    world = bundled_world()
    episodes = world.episodes("synthetic", "val")[: args.episodes]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in AGENTS:
        backend = Backend()
        with FakeOpenAIServer(script=[backend], repeat_last=True) as srv:
            runs = asyncio.run(run_agent(name, srv.url, episodes, world))
            rows.append(summarise(name, runs, backend))
            if name in ("navgpt", "mapgpt"):
                _write_step2(name, srv.requests, out)
    print(f"per step, {len(episodes)} bundled-world val episodes, every role an LLM over the fake server")
    print(
        f"{'agent':<20}{'steps':>6}{'calls':>7}{'in tokens':>10}{'text':>7}{'image':>7}{'images':>7}{'pixels':>10}"
        "   calls (pixels) by role"
    )
    for r in rows:
        p = r["per_step"]
        roles = ", ".join(
            f"{k} {v['calls'] / r['steps']:.2f} ({v['pixels'] / r['steps']:.0f})"
            for k, v in sorted(r["by_role"].items())
        )
        print(
            f"{r['agent']:<20}{r['steps']:>6}{p['calls']:>7.2f}{p['input_tokens']:>10.0f}{p['text_tokens']:>7.0f}"
            f"{p['image_tokens']:>7.0f}{p['images']:>7.2f}{p['pixels']:>10.0f}   {roles}"
        )
    (out / "summary.json").write_text(json.dumps(rows, indent=1, default=dict))
    print(f"summary and step-2 prompts written under {out}")
    print("mean input tokens per decision call:", _decision_tokens(rows))


def _decision_tokens(rows: list[dict[str, Any]]) -> str:
    return ", ".join(
        f"{r['agent']} {r['by_role']['decider']['input_tokens'] / max(1, r['by_role']['decider']['calls']):.0f}"
        for r in rows
    )


def _write_step2(name: str, requests: list[dict[str, Any]], out: Path) -> None:
    """The first episode's decision request at step 2: every message's text, and the images it carried."""
    decisions = [b for b in requests if _schema_name(b) in ("Decision", "PlannedDecision")]
    body = decisions[2]
    lines = []
    for m in body["messages"]:
        text, urls = _parts(m)
        sizes = [_image_tokens(u) for u in urls]
        lines.append(f"=== {m['role']} ({len(urls)} images: {sum(p for _, p in sizes)} pixels) ===\n{text}\n")
    (out / f"{name}_step2.txt").write_text("".join(lines))


if __name__ == "__main__":
    main()
