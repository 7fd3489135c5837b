"""Benchmark (not a test): decision-prompt size against step number, ProFocus vs w/o BD-MCTS.

Runs the offline roles on the 30 longest R2R val_seen episodes (Matterport3D text world) and, at
every decision, renders the prompt the LLM decider *would* receive for that DecideInput (the real
`decider/decide` prompt file), recording its size in characters. Focused reasoning should keep it
flat while the ablation, which lists every historical candidate, grows.

    .venv/bin/python evals/perf/bench_decision_prompt.py --data ../shared/data [--longest 30]
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
from collections import defaultdict
from typing import Any

from profocus_graph.agents.graph_agent import make_graph_agent
from profocus_graph.envs.mp3d_text import Mp3dTextWorld
from profocus_graph.models import load_models_config
from profocus_graph.roles.base import Role
from profocus_graph.roles.llm import llm_roles
from profocus_graph.roles.offline import offline_roles
from profocus_graph.testing import ScriptedChatModel


class PromptProbe(Role):
    """Delegates to the offline decider; records the size of the LLM prompt for the same input."""

    def __init__(self, offline: Any, renderer: Any, sizes: dict[int, list[int]], counts: dict[int, list[int]]):
        self.offline, self.renderer, self.sizes, self.counts = offline, renderer, sizes, counts

    async def acall(self, input, config=None):
        messages, _ = self.renderer.messages(input)
        self.sizes[input.step].append(
            sum(
                len(m.content) if isinstance(m.content, str) else sum(len(b.get("text", "")) for b in m.content)
                for m in messages
            )
        )
        self.counts[input.step].append(len(input.candidates))
        out, rec = await self.offline.acall(input, config)
        return out, rec


async def run(
    world: Mp3dTextWorld, agent_name: str, episodes: list[Any]
) -> tuple[dict[int, list[int]], dict[int, list[int]]]:
    sizes: dict[int, list[int]] = defaultdict(list)
    counts: dict[int, list[int]] = defaultdict(list)
    key = "all_candidates_decider" if agent_name == "profocus-no-bdmcts" else "decider"
    renderer = llm_roles(
        load_models_config(preset="offline"), chat_models={"decider": ScriptedChatModel()}, cache=None
    )[key]
    roles = offline_roles()
    roles[key] = PromptProbe(roles[key], renderer, sizes, counts)
    agent = make_graph_agent(agent_name, roles=roles)
    for ep in episodes:
        env = world.env()
        env.reset(ep.task())
        await agent.arun(ep.task(), env)
    return sizes, counts


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=None)
    ap.add_argument("--longest", type=int, default=30)
    args = ap.parse_args()
    world = Mp3dTextWorld.from_root(args.data)
    eps = world.episodes("r2r", "val_seen")
    eps = sorted(eps, key=lambda e: (-world.graph(e.scan).path_length(e.path), e.instr_id))[: args.longest]
    runs = {name: asyncio.run(run(world, name, eps)) for name in ("profocus", "profocus-no-bdmcts")}
    result = {name: r[0] for name, r in runs.items()}
    counts = {name: r[1] for name, r in runs.items()}
    steps = sorted(set().union(*[set(r) for r in result.values()]))

    def med(xs: list[int]) -> float:
        return statistics.median(xs) if xs else float("nan")

    print(
        f"decision prompt (median characters, median candidates) over the {len(eps)} longest R2R val_seen episodes still running"
    )
    print(
        f"{'step':>4} {'profocus':>10} {'cands':>6} {'(n)':>4} {'w/o BD-MCTS':>12} {'cands':>6} {'(n)':>4} {'ratio':>6}"
    )
    for s in steps:
        a, b = result["profocus"].get(s, []), result["profocus-no-bdmcts"].get(s, [])
        ca, cb = counts["profocus"].get(s, []), counts["profocus-no-bdmcts"].get(s, [])
        print(
            f"{s:4d} {med(a):10.0f} {med(ca):6.1f} {len(a):4d} {med(b):12.0f} {med(cb):6.1f} {len(b):4d} "
            f"{med(b) / med(a) if a and b else float('nan'):6.2f}"
        )


if __name__ == "__main__":
    main()
