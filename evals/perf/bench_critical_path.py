"""Benchmark (not a test): the critical path of a step at model speed, per agent and sufficiency mode.

Every LLM role goes over real HTTP to the loopback fake model server answering each request after a
fixed latency (default 300 ms), in the bundled (image) world with the default 8 views of 512×512 — so
the scans, crops and prompts are what a real run sends. The server is told to keep the loop going
(``sufficient: false``, a non-null ``query``) up to ``--queries`` per step and the decider to keep moving.
Per step it reports: model requests, sequential round trips (read from the calls' timestamps: calls that
overlap in time count once), wall time, and the overhead beyond round trips × latency (the time that is
not the models'), with the speculative modes' discarded calls and tokens, and this process's CPU time per
step (the client's own work: on a loaded machine the overhead is mostly waiting for a core, and the CPU
time is what the overhead would be on an idle one, at most).

    .venv/bin/python evals/perf/bench_critical_path.py [--latency 0.3] [--queries 1 2] [--episodes 2] [--steps 3]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from profocus_graph.agents import make_agent  # noqa: E402
from profocus_graph.envs import make_world  # noqa: E402
from profocus_graph.evaluation.estimate import fake_models, profile  # noqa: E402
from profocus_graph.evaluation.runner import run_episode  # noqa: E402
from profocus_graph.models import load_models_config  # noqa: E402

CONFIGS: list[tuple[str, str, dict]] = [
    ("profocus", "two-call", {}),
    ("profocus", "two-call + speculate=query", {"speculate": "query"}),
    ("profocus", "two-call + speculate=query+value", {"speculate": "query+value"}),
    ("profocus", "merged", {"sufficiency_mode": "merged"}),
    ("profocus", "merged + speculate=query+value", {"sufficiency_mode": "merged", "speculate": "query+value"}),
    ("profocus-no-bdmcts", "two-call", {}),
    ("profocus-no-bdmcts", "two-call + speculate=query+value", {"speculate": "query+value"}),
    ("profocus-no-pp", "(passive)", {}),
    ("navgpt", "(no loop)", {}),
    ("mapgpt", "(no loop)", {}),
]
HEADER = (
    f"{'agent':<19} {'mode':<34} {'calls':>6} {'trips':>6} {'wall s':>7} {'model s':>8} {'overhead':>9} "
    f"{'%':>6} {'CPU s':>6} {'discarded':>9} {'disc.tok':>8}"
)


@contextlib.contextmanager
def fake_server_process(*args: str) -> Iterator[str]:
    """``profocus models fake-server`` in its own process (a provider is not in our interpreter: its
    work must not share our GIL), on a free loopback port; yields its base URL."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    cmd = [sys.executable, "-m", "profocus_graph.cli", "models", "fake-server", "--port", str(port), *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    url = f"http://127.0.0.1:{port}/v1"
    try:
        for _ in range(200):
            try:
                urllib.request.urlopen(url + "/models", timeout=1).read()
                break
            except OSError:
                time.sleep(0.05)
        else:
            raise SystemExit(f"the fake server did not start: {proc.stderr.read() if proc.poll() is not None else ''}")
        yield url
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def server_stats(url: str) -> dict:
    return json.loads(urllib.request.urlopen(url + "/stats", timeout=5).read())


async def measure(world, episodes, models, agent: str, settings: dict, steps: int, queries: int) -> dict:
    a = make_agent(agent, models=models, max_steps=steps, max_queries=queries, **settings)
    records = []
    c0 = time.process_time()
    for ep in episodes:
        records.append(await run_episode(world, a, ep))
    cpu = time.process_time() - c0
    errors = [r["error"] for r in records if r.get("error")]
    if errors:
        raise SystemExit(f"{agent} {settings}: {errors[0]}")
    p = profile(records)
    return {**p.__dict__, "cpu": cpu / max(1.0, p.steps * p.episodes)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--latency", type=float, default=0.3)
    ap.add_argument("--queries", type=int, nargs="+", default=[1, 2], help="queries per step (max_queries)")
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--only", default=None, help="run only the configurations whose agent or mode contains this")
    args = ap.parse_args(argv)
    world = make_world("synthetic")
    episodes = world.episodes("synthetic", "val")[: args.episodes]
    for scan in {e.scan for e in episodes}:  # render every panorama first: the world's rendering is not the graph's
        for vp in world.house(scan).viewpoints:
            world.rendered(scan, vp)
    fixes = ["--fix", "action=move", "--fix", "sufficient=false", "--fix", "query=Is there a doorway on this side?"]
    with tempfile.TemporaryDirectory() as tmp, fake_server_process("--latency", str(args.latency), *fixes) as url:
        models = fake_models(load_models_config(preset="local-vllm", overrides=[f"cache.path={tmp}/c.sqlite"]), url)
        for q in args.queries:
            print(
                f"\n{q} quer{'y' if q == 1 else 'ies'} a step, latency {args.latency * 1000:.0f} ms, "
                f"{args.episodes} episodes × {args.steps} steps (bundled world, 8 views of 512×512); per step:"
            )
            print(HEADER)
            for agent, mode, settings in CONFIGS:
                if args.only and args.only not in agent + " " + mode:
                    continue
                p = asyncio.run(measure(world, episodes, models, agent, settings, args.steps, q))
                model_s = p["round_trips"] * args.latency
                over = p["seconds"] - model_s
                print(
                    f"{agent:<19} {mode:<34} {p['calls']:>6.1f} {p['round_trips']:>6.2f} {p['seconds']:>7.3f} "
                    f"{model_s:>8.3f} {over:>9.3f} {100 * over / model_s if model_s else 0:>5.1f}% {p['cpu']:>6.3f} "
                    f"{p['discarded_calls']:>9.2f} {p['discarded_tokens']:>8.0f}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
