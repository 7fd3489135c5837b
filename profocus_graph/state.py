"""Graph state of the ProFocus graph: plain, JSON-serialisable data only.

Images and the environment are not here (they are reached through ``Runtime[Context]``), so
checkpoints stay small and an episode can resume after a crash. Lists that several nodes (or the K
parallel scan branches) append to use :func:`append_unique`, which de-duplicates by each item's
``id`` — so the graph stays correct when it is mounted as a subgraph whose parent replays updates.
"""

from __future__ import annotations

from typing import Annotated, Any

from typing_extensions import TypedDict  # not typing's: pydantic builds JSON schemas (LangGraph Server, Studio) from it

__all__ = [
    "ProFocusState",
    "InputState",
    "OutputState",
    "append_unique",
    "this_step",
    "latest_step",
    "merge_dict",
    "union_edges",
]


def append_unique(old: list[dict[str, Any]] | None, new: list[dict[str, Any]] | None) -> list[dict[str, Any]]:
    """Append items whose ``id`` is not already present (idempotent under replay)."""
    if not new:  # most updates add nothing (no fallback): no copy, no id set
        return old if old is not None else []
    out = list(old or [])
    seen = {item.get("id") for item in out}
    for item in new or []:
        if item.get("id") not in seen:
            out.append(item)
            seen.add(item.get("id"))
    return out


def this_step(old: list[dict[str, Any]] | None, new: list[dict[str, Any]] | None) -> list[dict[str, Any]]:
    """The items of the most recent ``step`` only, each ``id`` once: a step's records until ``act`` moves
    them to the episode's lists (so those are written once a step, not by every call)."""
    if not new:
        return old if old is not None else []
    last = max(i["step"] for i in new)
    kept = [i for i in old or [] if i["step"] >= last]
    return append_unique(kept, [i for i in new if i["step"] >= last])


def latest_step(old: list[dict[str, Any]] | None, new: list[dict[str, Any]] | None) -> list[dict[str, Any]]:
    """Keep only the items of the most recent ``step`` (the K scan results of the current step)."""
    items = {(i["step"], i["view_index"]): i for i in [*(old or []), *(new or [])]}
    if not items:
        return []
    last = max(step for step, _ in items)
    return [items[key] for key in sorted(items) if key[0] == last]


def merge_dict(old: dict[str, Any] | None, new: dict[str, Any] | None) -> dict[str, Any]:
    return {**(old or {}), **(new or {})}


def union_edges(old: list[list[Any]] | None, new: list[list[Any]] | None) -> list[list[Any]]:
    """Observed edges ``[a, b, metres]``, each undirected pair once, in discovery order."""
    out = list(old or [])
    seen = {tuple(sorted(e[:2])) for e in out}
    for e in new or []:
        key = tuple(sorted(e[:2]))
        if key not in seen:
            out.append(list(e))
            seen.add(key)
    return out


class InputState(TypedDict, total=False):
    """What a caller passes to start an episode (the task: never the goal)."""

    instr_id: str
    instruction: str
    scan: str
    start: str


class OutputState(TypedDict, total=False):
    """What an episode returns."""

    trajectory: list[str]
    """Every viewpoint the agent stood at, start first (passed-through viewpoints included)."""
    done: bool
    stop_reason: str
    """``decided`` (the decider stopped), ``step-cap``, ``no-candidates``."""
    calls: Annotated[list[dict[str, Any]], append_unique]
    """:class:`CallRecord` dumps, one per role call, each with an ``id``: the steps done (``act`` adds each
    step's at its end; the current step's are in ``step_calls``)."""
    fallbacks: Annotated[list[dict[str, Any]], append_unique]
    """Every fallback taken: ``{id, step, role, call, reason}`` (the current step's are in ``step_fallbacks``)."""
    steps_log: Annotated[list[dict[str, Any]], append_unique]
    """Per-step detail for results and recordings."""


class ProFocusState(InputState, OutputState, total=False):
    """Everything the nodes read and write, field by field."""

    # --- this step's records (moved to ``calls``/``fallbacks`` by ``act``: a growing list is checkpointed
    # whole each time it changes, so it changes once a step, not with every call)
    step_calls: Annotated[list[dict[str, Any]], this_step]
    """The current step's :class:`CallRecord` dumps, as each node adds them."""
    step_fallbacks: Annotated[list[dict[str, Any]], this_step]
    """The current step's fallbacks."""

    # --- where the agent is
    step: int
    """Moves made so far."""
    viewpoint: str
    heading: float
    """Absolute heading in radians (Matterport3D convention)."""
    candidates: list[dict[str, Any]]
    """This step's navigable candidates (:class:`CandidateInfo` dumps)."""
    labels: Annotated[dict[str, str], merge_dict]
    """Viewpoint id → short label shown to models (``W0`` is the start), stable for the episode."""
    known_edges: Annotated[list[list[Any]], union_edges]
    """Edges the agent has observed: ``[a, b, metres]``."""
    visited: list[str]

    # --- perception (reset every step)
    scans: Annotated[list[dict[str, Any]], latest_step]
    """The K scan results of this step: ``{step, view_index, detections}``."""
    objects: list[dict[str, Any]]
    """C_t as structured entries (:class:`ViewObject` dumps with panorama boxes)."""
    semantic_map: list[str]
    """C_t as text (eq. 3)."""
    query_history: list[dict[str, Any]]
    """H_query of this step (:class:`QueryAnswer` dumps)."""
    pending_query: dict[str, Any] | None
    loop_end: str | None
    """Why the perception loop ended: ``sufficient``, ``no-query``, ``cap``."""
    values: dict[str, float]
    """V_sem of this step's new waypoints (eq. 7)."""
    directions: list[str]
    """NavGPT-style: the 8 per-direction descriptions of this step, sector i centred on absolute 45·i."""
    viewpoint_summary: str | None
    """NavGPT-style: one sentence about the whole viewpoint, where the world has one."""
    value_answer: dict[str, Any] | None
    """V_sem the orchestrator asked alongside the sufficiency check that ended the loop
    (``Context.speculate="query+value"``): ``{step, answers, output, calls, fallbacks}``, for ``value`` to use."""

    # --- search
    tree: dict[str, Any] | None
    """The BD-MCTS tree (plain data)."""
    top_k: list[dict[str, Any]]
    search_log: dict[str, Any]

    # --- MapGPT-style places
    places: Annotated[dict[str, dict[str, Any]], merge_dict]
    """Viewpoint → ``{place, source, heading, elevation, text, image}``: its place number (0 = the
    start, then in order of first sight) and the view that stands for it, taken from the viewpoint
    where it was last a candidate (``image``: the store key of its pixels; ``text``: a text world's
    stand-in)."""

    # --- memory, history and decision
    memory: dict[str, Any]
    """What this step stored in the memory bank M (its key and how much of C_t and {a_i})."""
    history: list[dict[str, Any]]
    """:class:`StepSummary` dumps of the steps taken so far."""
    trajectory_caption: str
    """τ_t = f_rec(path, M)."""
    decision: dict[str, Any] | None
    """This step's :class:`Decision` dump (with the resolved ``target`` viewpoint)."""
    arrival: dict[str, Any] | None
    """How the agent reached the current waypoint: the previous decision (its reasoning, action,
    option text) and the headings before and after the move (degrees); None at the start."""
    plan: str
    """MapGPT-style: the multi-step plan the decider wrote last (read back as its previous plan)."""
