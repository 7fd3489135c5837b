"""observe: read the environment at the current waypoint and reset the step's perception."""

from __future__ import annotations

import math
from typing import Any, TypedDict

from langgraph.runtime import Runtime

from profocus_graph.context import Context
from profocus_graph.contracts import CandidateInfo
from profocus_graph.hooks import notify
from profocus_graph.memory import MemoryBank
from profocus_graph.nodes._common import perception_of
from profocus_graph.state import ProFocusState

__all__ = ["observe", "ObserveUpdate"]


class ObserveUpdate(TypedDict):
    step: int
    start: str
    viewpoint: str
    heading: float
    candidates: list[dict[str, Any]]
    labels: dict[str, str]
    """Labels of viewpoints seen for the first time (merged into the episode's labels)."""
    known_edges: list[list[Any]]
    visited: list[str]
    trajectory: list[str]
    query_history: list[dict[str, Any]]
    pending_query: dict[str, Any] | None
    loop_end: str | None
    values: dict[str, float]
    objects: list[dict[str, Any]]
    semantic_map: list[str]
    directions: list[str]
    viewpoint_summary: str | None
    value_answer: dict[str, Any] | None
    decision: dict[str, Any] | None


async def observe(state: ProFocusState, runtime: Runtime[Context]) -> ObserveUpdate:
    """Reads the environment; writes the pose, this step's candidates (with stable labels), the
    newly observed edges, and clears the step's perception fields. At an episode's first step the
    memory bank of its id is emptied, so running an episode again never reads the last run's M."""
    ctx = runtime.context
    env = ctx.require_env()
    if state.get("step") is None:
        await MemoryBank(runtime.store, ctx.memory_namespace_key(state["instr_id"])).aclear()
    sp = perception_of(env)
    obs = sp.observation
    notify(
        ctx.observer,
        "observation",
        instr_id=state["instr_id"],
        step=obs.step,
        observation=obs,
        panorama=sp.panorama,
        depth=sp.depth,
    )
    # label new candidates in a fixed order (left to right) so prompts are reproducible
    ordered = sorted(obs.candidates, key=lambda c: (c.rel_heading, c.viewpoint))
    labels = dict(state.get("labels") or {})
    new_labels: dict[str, str] = {}
    for vp in (obs.viewpoint, *(c.viewpoint for c in ordered)):
        if vp not in labels:
            new_labels[vp] = labels[vp] = f"W{len(labels)}"
    candidates = [
        CandidateInfo(
            waypoint=c.viewpoint,
            label=labels[c.viewpoint],
            heading=round(math.degrees(c.rel_heading), 2),
            distance=round(c.distance, 3),
            elevation=round(math.degrees(c.elevation), 2),
        ).model_dump()
        for c in ordered
    ]
    visited = list(state.get("visited") or [])
    if obs.viewpoint not in visited:
        visited.append(obs.viewpoint)
    return {
        "step": obs.step if state.get("step") is None else state["step"],
        "start": state.get("start") or obs.viewpoint,
        "viewpoint": obs.viewpoint,
        "heading": obs.heading,
        "candidates": candidates,
        "labels": new_labels,
        "known_edges": [[obs.viewpoint, c.viewpoint, round(c.distance, 4)] for c in obs.candidates],
        "visited": visited,
        "trajectory": state.get("trajectory") or [obs.viewpoint],
        "query_history": [],
        "pending_query": None,
        "loop_end": None,
        "values": {},
        "objects": [],
        "semantic_map": [],
        "directions": [],
        "viewpoint_summary": None,
        "value_answer": None,
        "decision": None,
    }
