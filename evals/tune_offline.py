"""Re-run the sweep that chose the offline roles' defaults, on the training splits only, and print it.

The offline roles' knobs are the fields of ``profocus_graph.roles.offline.OfflineSettings``. Their
defaults were chosen with this script on stable samples of **R2R train** and **REVERIE v2 train**
(the N episodes with the smallest ``sha256("<seed>:<instr_id>")``, as suites sample); the
validation splits are never read here, so they stay a held-out report.

    .venv/bin/python evals/tune_offline.py --data ../shared/data                    # the whole table
    .venv/bin/python evals/tune_offline.py --data ../shared/data --only r2r         # one dataset's sweeps
    .venv/bin/python evals/tune_offline.py --data ../shared/data --dataset reverie-v2 \\
        --sweep search_budget=7,9,11 --sweep search_min_moves=1,2,3                  # a grid of your own
    .venv/bin/python evals/tune_offline.py --data ../shared/data --dataset r2r --set overrun=2 --episodes 300

Each row is one setting of one knob with every other knob at its default (one-at-a-time sweeps
around the defaults, the first row). Metrics as ``profocus eval`` prints them (REVERIE's
NE is the distance to the reference path's end). Not a test: it measures and prints.
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import time
from collections.abc import Sequence
from dataclasses import fields
from typing import Any

from profocus_graph.agents.graph_agent import make_graph_agent
from profocus_graph.envs.mp3d_text import Mp3dTextWorld
from profocus_graph.evaluation.metrics import aggregate
from profocus_graph.evaluation.runner import run_episode
from profocus_graph.evaluation.suites import sample_episodes
from profocus_graph.roles.offline import DEFAULT, OfflineSettings, offline_roles

SAMPLE = {"r2r": 300, "reverie-v2": 300}
"""Episodes per dataset in the stable sample of the train split."""

SWEEPS: dict[str, list[tuple[str, Sequence[Any]]]] = {
    "r2r": [
        ("length_prior", (5.0, 6.0, 7.0)),
        ("length_shrink", (0.2, 0.4, 0.6)),
        ("overrun", (0.5, 1.0, 1.5)),
        ("backtrack", (0.1, 0.5, 1.0)),
        ("lost_below", (None, 0.3, 0.5)),  # None: lost only with nothing new in view (evals/README)
        ("facing_frame", (True, False)),  # False: an opening "Facing the sink, ..." is a clause (evals/README)
        ("min_fraction", (0.6, 0.8, 1.0)),
        ("reached", (2.0, 2.5, 3.0)),
        ("room_sectors", (2, 3, 4)),
        ("room_objects", (0, 2, 3)),
        ("w_turn", (0.5, 0.7, 0.9)),
        ("w_landmark", (0.2, 0.3, 0.4)),
        ("w_stairs_seen", (0.0, 0.15, 0.3)),
        ("stale", (0.05, 0.15, 0.25)),
    ],
    "reverie-v2": [
        ("search_budget", (9.0, 11.0, 14.0)),
        ("search_room_confirm", (None, 6, 8, 10)),  # None: the route's run-long length (evals/README)
        ("search_min_moves", (2, 3, 4)),
        ("search_min_length", (True, False)),  # False: sightings stop from search_early_moves on (evals/README)
        ("search_leave_unknown", (True, False)),  # False: the door bonus only in a room known to be another
        ("search_target", (0.5, 0.8, 0.9)),
        ("w_search_room", (0.15, 0.25, 0.35)),
        ("w_search_target", (0.2, 0.3, 0.4)),
        ("w_search_ahead", (0.05, 0.15, 0.25)),  # acts only with search_keep_heading=True (off by default)
        ("w_search_stay", (0.0, 0.15, 0.3)),
        ("w_search_leave", (0.0, 0.1, 0.2)),
        ("search_backtrack", (0.1, 0.5)),
    ],
}
"""The sweeps behind the defaults: knob and the values tried, per dataset."""

COLUMNS = ("NE", "SR", "OSR", "SPL", "nDTW")


def _value(text: str) -> Any:
    if text in ("None", "none"):
        return None
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def _training_split(name: str) -> str:
    """The split to tune on: never a validation or test split, which stay the held-out report."""
    if name.startswith(("val", "test")):
        raise argparse.ArgumentTypeError(
            f"{name!r} is held out: tune on a training split (train); report {name} with profocus eval"
        )
    return name


def _pair(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    known = {f.name for f in fields(OfflineSettings)}
    if not sep or name not in known:
        raise SystemExit(f"expected FIELD=VALUE with FIELD an OfflineSettings field, got {text!r}")
    return name, value


async def evaluate(world, episodes, settings: OfflineSettings, *, agent: str, concurrency: int) -> dict[str, float]:
    """Aggregate metrics of ``agent`` with the offline roles at ``settings`` on ``episodes``."""
    graph_agent = make_graph_agent(agent, roles=offline_roles(settings))
    sem = asyncio.Semaphore(concurrency)

    async def one(ep):
        async with sem:
            return await run_episode(world, graph_agent, ep)

    records = await asyncio.gather(*(one(e) for e in episodes))
    errors = [r["error"] for r in records if r.get("error")]
    if errors:
        raise SystemExit(f"{len(errors)} episode(s) failed, first: {errors[0]}")
    return aggregate([r["metrics"] for r in records])


def _row(label: str, metrics: dict[str, float], mark: str = "") -> str:
    return f"| {label}{mark} | " + " | ".join(f"{metrics.get(c, float('nan')):.1f}" for c in COLUMNS) + " |"


def _grid(settings: OfflineSettings, sweeps: Sequence[tuple[str, Sequence[Any]]]) -> list[tuple[str, OfflineSettings]]:
    names = [n for n, _ in sweeps]
    out = []
    for combo in itertools.product(*(vals for _, vals in sweeps)):
        change = dict(zip(names, combo))
        out.append((", ".join(f"{k}={v}" for k, v in change.items()), settings.with_(**change)))
    return out


def run_table(world, dataset: str, split: str, n: int, seed: int, rows, *, agent: str, concurrency: int) -> None:
    episodes = sample_episodes(world.episodes(dataset, split), n, seed)
    print(f"\n{dataset} {split}, stable sample of {len(episodes)} (seed {seed}), agent {agent}")
    print("| setting | " + " | ".join(COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 1) + "|")
    for label, settings, mark in rows:
        t0 = time.perf_counter()
        metrics = asyncio.run(evaluate(world, episodes, settings, agent=agent, concurrency=concurrency))
        print(_row(label, metrics, mark) + f"  <!-- {time.perf_counter() - t0:.0f} s -->", flush=True)


def sweep_rows(dataset: str) -> list[tuple[str, OfflineSettings, str]]:
    rows = [("defaults", DEFAULT, "")]
    for name, values in SWEEPS[dataset]:
        for v in values:
            if getattr(DEFAULT, name) == v:
                continue  # the defaults row stands for it
            rows.append((f"{name}={v}", DEFAULT.with_(**{name: v}), ""))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None, help="data folder (default $PROFOCUS_DATA)")
    ap.add_argument("--only", choices=sorted(SWEEPS), help="the table of one dataset only")
    ap.add_argument("--dataset", choices=sorted(SWEEPS), help="with --set/--sweep: the dataset to run on")
    ap.add_argument("--split", default="train", type=_training_split, help="a training split (default train)")
    ap.add_argument("--episodes", type=int, default=None, help="stable sample size (default: the table's)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--agent", default="profocus")
    ap.add_argument("--concurrency", type=int, default=8)
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="change a default")
    ap.add_argument("--sweep", action="append", default=[], metavar="FIELD=V1,V2", help="grid over values")
    args = ap.parse_args()
    world = Mp3dTextWorld.from_root(args.data)
    base = DEFAULT.with_(**{k: _value(v) for k, v in map(_pair, args.set)})
    if args.set or args.sweep:
        dataset = args.dataset or "r2r"
        sweeps = [(k, [_value(x) for x in v.split(",")]) for k, v in map(_pair, args.sweep)]
        rows = [(label, s, "") for label, s in _grid(base, sweeps)] if sweeps else [("settings", base, "")]
        n = args.episodes or SAMPLE[dataset]
        run_table(world, dataset, args.split, n, args.seed, rows, agent=args.agent, concurrency=args.concurrency)
        return
    for dataset in [args.only] if args.only else list(SWEEPS):
        n = args.episodes or SAMPLE[dataset]
        rows = sweep_rows(dataset)
        run_table(world, dataset, args.split, n, args.seed, rows, agent=args.agent, concurrency=args.concurrency)


if __name__ == "__main__":
    main()
