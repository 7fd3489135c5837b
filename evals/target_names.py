"""How often the offline goal parser names a REVERIE episode's target as its annotations do, and the misses.

An object search can only stop at its target if the phrase :func:`~profocus_graph.roles.offline.goal.parse_goal`
reads from the instruction (or the whole it belongs to) matches the annotated object's name
(:func:`~profocus_graph.roles.offline.goal.name_match`, at least ``--threshold``). This script reads
the name of each episode's target object — ground truth the roles never see — *after the fact*, on a
stable sample of a training split (the N episodes with the smallest ``sha256("<seed>:<instr_id>")``,
as suites sample), and prints how many match and the commonest misses, each with one instruction.
It is how the parser's reading rules of issue 28 were found (``evals/README.md``, "After the held-out
look"); validation splits are refused, so they stay a held-out report.

    .venv/bin/python evals/target_names.py --data ../shared/data                     # REVERIE v2 train, 1,000, seed 1
    .venv/bin/python evals/target_names.py --data ../shared/data --seed 2 --top 40   # another sample, more misses

Not a test: it measures and prints. No agent runs, so it takes seconds.
"""

from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from profocus_graph.datasets.episode import Episode
from profocus_graph.roles.offline.goal import name_match, parse_goal

NO_TARGET = "<no target>"
"""The phrase column of an episode whose instruction gives the parser no target at all."""


@dataclass(frozen=True, slots=True)
class Row:
    """One episode: the phrase read, the annotated name, how well they match."""

    instr_id: str
    phrase: str
    name: str
    match: float
    instruction: str


def rows(episodes: Iterable[Episode]) -> list[Row]:
    """One :class:`Row` per episode that names its target object (``object_name``); the others are skipped."""
    out = []
    for e in episodes:
        if not e.object_name:
            continue
        goal = parse_goal(e.instruction)
        if goal.target is None:
            out.append(Row(e.instr_id, NO_TARGET, e.object_name, 0.0, e.instruction))
            continue
        m = name_match(goal.target, e.object_name)
        if goal.whole is not None:
            m = max(m, name_match(goal.whole, e.object_name))
        out.append(Row(e.instr_id, goal.target.text, e.object_name, m, e.instruction))
    return out


def misses(table: Sequence[Row], threshold: float) -> list[tuple[tuple[str, str], int, str]]:
    """``((phrase, name), count, first instruction)`` of the rows below ``threshold``, commonest first
    (ties by phrase and name, so the order never depends on the sample's order)."""
    count: Counter[tuple[str, str]] = Counter()
    first: dict[tuple[str, str], str] = {}
    for r in table:
        if r.match < threshold:
            key = (r.phrase, r.name)
            count[key] += 1
            first.setdefault(key, r.instruction)
    return [(k, n, first[k]) for k, n in sorted(count.items(), key=lambda kv: (-kv[1], kv[0]))]


def _training_split(name: str) -> str:
    if name.startswith(("val", "test")):
        raise argparse.ArgumentTypeError(f"{name!r} is held out: read a training split (train)")
    return name


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None, help="data folder (default $PROFOCUS_DATA)")
    ap.add_argument("--dataset", default="reverie-v2", choices=("reverie", "reverie-v2"))
    ap.add_argument("--split", default="train", type=_training_split, help="a training split (default train)")
    ap.add_argument("--episodes", type=int, default=1000, help="stable sample size (default 1,000)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threshold", type=float, default=0.5, help="a match at least this counts (default 0.5)")
    ap.add_argument("--top", type=int, default=25, help="misses to list (default 25)")
    args = ap.parse_args(argv)

    from profocus_graph.envs.mp3d_text import Mp3dTextWorld
    from profocus_graph.evaluation.suites import sample_episodes

    world = Mp3dTextWorld.from_root(args.data)
    episodes = sample_episodes(world.episodes(args.dataset, args.split), args.episodes, args.seed)
    table = rows(episodes)
    matched = sum(r.match >= args.threshold for r in table)
    no_target = sum(r.phrase == NO_TARGET for r in table)
    print(
        f"{args.dataset} {args.split}, {len(table)} episodes with a named target (seed {args.seed}): "
        f"{matched} matched at >= {args.threshold} ({100.0 * matched / max(1, len(table)):.1f} %), "
        f"{no_target} with no target read"
    )
    for (phrase, name), n, instruction in misses(table, args.threshold)[: args.top]:
        print(f"{n:4d}  {phrase!r} -> {name!r}   e.g. {instruction.strip()[:110]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
