"""Benchmark (not a test): how much of each model's input a provider's prompt cache can serve.

Episodes run with LLM roles over HTTP to the fake model server, whose simulated prompt cache reports,
per model, each request's longest prefix in common with the requests already answered (OpenAI's rule:
≥ 1,024 tokens, in steps of 128; or DeepSeek's 64-token units). The models are the paper's preset
(``ds3-glm``: DeepSeek-V3 for the orchestrator and decider, GLM-4.5V for the perceiver and scanner), so the
orchestrator and the decider share one cache as they would at the provider. The server's replies follow
the order of the calls, not their text, so two prompt versions walk the same trajectory (compare them with
``PROFOCUS_PROMPTS_DIR``). Prints, per agent and call kind, input tokens and the share cached, and the
orchestrator + decider total (goal ≥ 50 %).

    PROFOCUS_DATA=../shared/data .venv/bin/python evals/perf/bench_prompt_cache.py [--world mp3d] [--episodes 3] [--steps 8]
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from profocus_graph.agents import make_agent  # noqa: E402
from profocus_graph.envs import make_world  # noqa: E402
from profocus_graph.errors import DataError  # noqa: E402
from profocus_graph.evaluation.estimate import fake_models  # noqa: E402
from profocus_graph.evaluation.runner import run_episode  # noqa: E402
from profocus_graph.evaluation.suites import sample_episodes  # noqa: E402
from profocus_graph.fake_server import FakeOpenAIServer  # noqa: E402
from profocus_graph.models import load_models_config  # noqa: E402
from profocus_graph.models.usage import model_requests  # noqa: E402

AGENTS = ("profocus", "profocus-no-bdmcts", "profocus-no-pp", "navgpt", "mapgpt")


async def shares(world, episodes, agent: str, style: str, steps: int, prompts: str | None) -> dict[str, list[int]]:
    fixed = {"action": "move", "sufficient": False, "query": "Is there a doorway on this side?"}
    out: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0])
    with FakeOpenAIServer(fixed=fixed, cache_style=style, by_order=True) as srv:
        models = fake_models(load_models_config(preset="ds3-glm"), srv.url)
        a = make_agent(agent, models=models, max_steps=steps, max_queries=2)
        for ep in episodes:
            rec = await run_episode(world, a, ep)
            if rec.get("error"):
                raise SystemExit(f"{agent}: {rec['error']}")
            for c in model_requests(rec["calls"]):
                for key in (
                    f"{c.role}/{c.call}",
                    "= orchestrator + decider" if c.role in ("orchestrator", "decider") else "",
                ):
                    if key:
                        row = out[key]
                        row[0] += 1
                        row[1] += c.input_tokens
                        row[2] += c.cached_input_tokens
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="mp3d", choices=("mp3d", "synthetic"))
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--agents", nargs="+", default=list(AGENTS))
    ap.add_argument("--styles", nargs="+", default=["openai", "deepseek"])
    args = ap.parse_args(argv)
    try:
        world = make_world(args.world)
    except DataError as e:
        print(f"skipped: the text world needs the real data ({e})")
        return 0
    split = ("r2r", "val_seen") if args.world == "mp3d" else ("synthetic", "val")
    episodes = sample_episodes(world.episodes(*split), args.episodes, 0)
    for style in args.styles:
        print(
            f"\n{style} cache, {args.world} {split[1]}, {args.episodes} episodes × ≤{args.steps} steps, 2 queries a step:"
        )
        print(f"{'agent':<19} {'call':<26} {'calls':>6} {'input':>9} {'cached':>9} {'share':>6}")
        for agent in args.agents:
            rows = asyncio.run(shares(world, episodes, agent, style, args.steps, None))
            for key in sorted(rows, key=lambda k: (k.startswith("="), k)):
                n, tok, cached = rows[key]
                print(f"{agent:<19} {key:<26} {n:>6} {tok:>9,} {cached:>9,} {100 * cached / max(tok, 1):>5.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
