"""Benchmark (not a test): the ProFocus graph's own cost, against LangGraph's floor for its shape.

1. Per-step time of the ProFocus graph in the Matterport3D text world with *instant* roles (each
   returns a fixed, valid answer at once: no model time, no offline heuristics), against a no-op
   twin: a LangGraph graph with the same nodes, edges, routers and ``Send`` fan-out whose nodes only
   write the control fields the routers read (the step counter, the pending query). Both run the same
   episodes for the same number of steps in one process, interleaved, so machine load hits both;
   the ratio is the graph's own cost over LangGraph's (goal ≤ 2×).
2. Checkpoint size with a checkpointer on: the serialised state after steps 5, 15 and 30, and bytes
   per step of trajectory (state must not grow faster than the trajectory); and what the checkpointer
   stored in all (every channel is stored whole at each version it reaches, so a list written by every
   node is stored again and again).

Per-step time is wall time (the machine's load shows in it) and the process's CPU time (less so).

    PROFOCUS_DATA=../shared/data .venv/bin/python evals/perf/bench_graph_cost.py [--episodes 6] [--steps 30]

Needs the real data (the text world); prints a message and exits 0 without it.
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import sys
import time
from typing import Any

from langgraph.checkpoint.memory import InMemorySaver
from langgraph.graph import StateGraph
from langgraph.store.memory import InMemoryStore

from profocus_graph.agents.graph_agent import initial_state
from profocus_graph.context import ROLE_KEYS, Context
from profocus_graph.contracts import (
    CallRecord,
    Decision,
    Detection,
    FocusRegion,
    Perception,
    ScanResult,
    SemanticValues,
    Sufficiency,
    VisualQuery,
    WaypointValue,
)
from profocus_graph.errors import DataError
from profocus_graph.graph import build_graph
from profocus_graph.roles.base import Role
from profocus_graph.state import ProFocusState

LOOP_TURNS = 2
"""Queries per step, in both graphs: orchestrate → perceive twice, then sufficient."""


def instant_roles() -> dict[str, Any]:
    """Every role as a function that answers at once with a valid output."""

    def scan(inp: Any) -> ScanResult:
        dets = tuple(Detection(label=a.name, heading=a.heading, distance=a.distance) for a in inp.annotations)
        return ScanResult(view_index=inp.view_index, detections=dets)

    def query(inp: Any) -> VisualQuery:
        if len(inp.query_history) >= LOOP_TURNS:
            return VisualQuery(query=None)
        return VisualQuery(query="what is there?", region=FocusRegion(heading_from=-30, heading_to=30))

    def values(inp: Any) -> SemanticValues:
        return SemanticValues(values=tuple(WaypointValue(waypoint=c.label, value=0.5) for c in inp.new_waypoints))

    def decide(inp: Any) -> Decision:
        return Decision(action="move", waypoint=inp.candidates[0].label)  # never stops: the step cap ends it

    table = {
        "scanner": scan,
        "query": query,
        "query_or_sufficient": query,
        "sufficiency": lambda i: Sufficiency(sufficient=len(i.query_history) >= LOOP_TURNS),
        "value": values,
        "perceiver": lambda i: Perception(answer="a door"),
        "describe": lambda i: Perception(answer="a room"),
        "decider": decide,
        "all_candidates_decider": decide,
        "navgpt_decider": decide,
        "mapgpt_decider": decide,
    }
    assert set(table) == set(ROLE_KEYS)
    return {k: _Instant(f, k) for k, f in table.items()}


class _Instant(Role[Any, Any]):
    """A role that answers at once, on the event loop (no thread hop), with an empty record."""

    def __init__(self, answer: Any, key: str) -> None:
        self.answer, self.role, self.call_name = answer, key, key

    async def acall(self, input: Any, config: Any = None) -> tuple[Any, CallRecord]:
        return self.answer(input), CallRecord(role=self.role, call=self.call_name)


# ------------------------------------------------------------------ the no-op twin
def _noop(name: str, max_steps: int) -> Any:
    """A node of the twin: it writes only what the routers read, so both graphs take the same path."""

    async def observe(state: ProFocusState) -> dict[str, Any]:
        return {"query_history": [], "pending_query": None}

    async def orchestrate(state: ProFocusState) -> dict[str, Any]:
        asked = len(state.get("query_history") or [])
        return {"pending_query": {"query": "q"} if asked < LOOP_TURNS else None}

    async def perceive(state: ProFocusState) -> dict[str, Any]:
        return {"query_history": [*(state.get("query_history") or []), {"q": 1}], "pending_query": None}

    async def act(state: ProFocusState) -> dict[str, Any]:
        step = state["step"] + 1
        return {"step": step, "done": step >= max_steps}

    async def nothing(state: Any) -> dict[str, Any]:
        return {}

    return {"observe": observe, "orchestrate": orchestrate, "perceive": perceive, "act": act}.get(name, nothing)


def noop_twin(max_steps: int) -> Any:
    """The ProFocus graph's shape (nodes, edges, routers, the Send fan-out) with no-op nodes."""
    real = build_graph()
    twin = StateGraph(ProFocusState, context_schema=Context)
    for name, spec in real.nodes.items():
        twin.add_node(name, _noop(name, max_steps), defer=spec.defer)
    for a, b in real.edges:
        twin.add_edge(a, b)
    for source, branches in real.branches.items():
        for spec in branches.values():
            twin.add_conditional_edges(source, spec.path, spec.ends)
    return twin.compile()


# ------------------------------------------------------------------ measuring
async def _timed(graph: Any, inp: dict[str, Any], context: Context, steps: int) -> float:
    return (await _timed_cpu(graph, inp, context, steps))[0]


async def _timed_cpu(graph: Any, inp: dict[str, Any], context: Context, steps: int) -> tuple[float, float]:
    """(wall, CPU) seconds per step."""
    config = {"recursion_limit": 40 + steps * 20, "configurable": {"thread_id": inp["instr_id"]}}
    t0, c0 = time.perf_counter(), time.process_time()
    await graph.ainvoke(inp, config, context=context)
    return (time.perf_counter() - t0) / steps, (time.process_time() - c0) / steps


async def overhead(world: Any, episodes: list[Any], steps: int, rounds: int) -> tuple[list[tuple], list[tuple]]:
    """(wall, CPU) per step of each episode run, for the graph and its twin."""
    real = build_graph().compile(store=InMemoryStore())
    twin = noop_twin(steps)
    roles = instant_roles()
    real_t, twin_t = [], []
    for _ in range(rounds):
        for ep in episodes:
            env = world.env()
            env.reset(ep.task())
            ctx = Context(env=env, roles=roles, max_steps=steps)
            real_t.append(await _timed_cpu(real, initial_state(ep.task()), ctx, steps))
            twin_in = {**initial_state(ep.task()), "step": 0}
            twin_t.append(await _timed_cpu(twin, twin_in, Context(env=env, roles=roles, max_steps=steps), steps))
    return real_t, twin_t


async def checkpoint_sizes(world: Any, episode: Any, steps: int, at: tuple[int, ...]) -> tuple[dict[int, int], int]:
    """Serialised bytes of the checkpointed state when ``act`` has made ``n`` moves, and the bytes the
    checkpointer stored over the episode (every channel version it wrote)."""
    saver = InMemorySaver()
    graph = build_graph().compile(store=InMemoryStore(), checkpointer=saver)
    env = world.env()
    env.reset(episode.task())
    config = {"recursion_limit": 40 + steps * 20, "configurable": {"thread_id": "size"}}
    await graph.ainvoke(
        initial_state(episode.task()), config, context=Context(env=env, roles=instant_roles(), max_steps=steps)
    )
    sizes: dict[int, int] = {}
    async for snap in graph.aget_state_history(config):
        step = snap.values.get("step")
        if step in at and step not in sizes and snap.next in (("observe",), ()):
            sizes[step] = len(saver.serde.dumps_typed(snap.values)[1])
    stored = sum(len(blob[1]) for blob in saver.blobs.values())
    return dict(sorted(sizes.items())), stored


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=6)
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    from profocus_graph.envs import make_world

    try:
        world = make_world("mp3d")
    except DataError as e:
        print(f"skipped: the text world needs the real data ({e})")
        return 0
    episodes = world.episodes("r2r", "val_seen")[: args.episodes]
    real_t, twin_t = asyncio.run(overhead(world, episodes, args.steps, args.rounds))
    print(f"per step, median over {len(real_t)} episode runs of {args.steps} steps (text world, instant roles):")
    for i, what in enumerate(("wall", "CPU")):
        r, t = statistics.median(x[i] for x in real_t), statistics.median(x[i] for x in twin_t)
        print(
            f"  {what:<4} ProFocus graph {1000 * r:7.2f} ms   no-op twin {1000 * t:7.2f} ms   ratio {r / t:.2f}× (goal ≤ 2×)"
        )
    at = (5, 15, 30)
    sizes, stored = asyncio.run(checkpoint_sizes(world, episodes[0], max(at), at))
    print("checkpointed state (serialised bytes) after n moves:")
    for n, b in sizes.items():
        print(f"  step {n:>2}: {b:>8,} bytes  ({b / n:,.0f} bytes per move)")
    print(f"stored by the checkpointer over the {max(at)} moves: {stored:,} bytes ({stored / max(at):,.0f} per move)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
