"""value: the orchestration agent's semantic value V_sem of every newly discovered waypoint (eq. 7).

This node is where a semantic value is made valid, once: names are resolved to this step's new
waypoints (:func:`~profocus_graph.contracts.resolve_waypoint`), values are brought into [0, 1]
(:func:`~profocus_graph.search.sanitise_value`), and a waypoint left without a value gets
``Context.default_value``; every repair is a recorded fallback.
"""

from __future__ import annotations

from typing import Any, TypedDict

from langgraph.runtime import Runtime

from profocus_graph.context import Context
from profocus_graph.contracts import CandidateInfo, SemanticValues, ValueInput, resolve_waypoint
from profocus_graph.hooks import notify
from profocus_graph.nodes._common import (
    RoleAnswer,
    answers_of,
    ask_role,
    candidates_of,
    fallback_item,
    history_of,
    objects_of,
    perception_of,
)
from profocus_graph.search import sanitise_value
from profocus_graph.state import ProFocusState

__all__ = ["value", "ValueUpdate", "new_waypoints", "value_input", "ask_values"]


class ValueUpdate(TypedDict):
    values: dict[str, float]
    """V_sem of this step's new waypoints, each in [0, 1]."""
    step_calls: list[dict[str, Any]]
    step_fallbacks: list[dict[str, Any]]


def new_waypoints(state: ProFocusState) -> list[CandidateInfo]:
    """A_new: this step's candidates that are neither in the search tree nor visited."""
    in_tree = {n["id"] for n in (state.get("tree") or {}).get("nodes", [])}
    visited = set(state.get("visited") or [])
    return [c for c in candidates_of(state) if c.waypoint not in in_tree and c.waypoint not in visited]


def _valid_values(
    result: SemanticValues, new: list[CandidateInfo], *, step: int, default: float
) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """The values of ``result`` for the waypoints of ``new``: resolved, in [0, 1], none missing."""
    known = [(c.label, c.waypoint) for c in new]
    values: dict[str, float] = {}
    fallbacks: list[dict[str, Any]] = []

    def fallback(reason: str, tag: str) -> None:
        fallbacks.append(fallback_item(step=step, role="orchestrator", call="value", reason=reason, tag=tag))

    for wv in result.values:
        vp = resolve_waypoint(wv.waypoint, known)
        if vp is None:
            fallback(f"unknown waypoint {wv.waypoint!r} ignored", f"u{wv.waypoint}")
            continue
        used, why = sanitise_value(wv.value, default=default)
        if why in ("above_1", "below_0"):
            fallback(f"value {wv.value} for {vp} clipped to {used}", f"c{vp}")
        elif why is not None:
            fallback(f"non-finite value for {vp} replaced by {used}", f"n{vp}")
        values[vp] = used
    for c in new:
        if c.waypoint not in values:
            values[c.waypoint] = default
            fallback(f"no value for {c.label}; used {default}", f"m{c.waypoint}")
    return values, fallbacks


def value_input(state: ProFocusState, ctx: Context) -> ValueInput | None:
    """The input of eq. 7 for this step (None when there is no new waypoint to score)."""
    new = new_waypoints(state)
    if not new:
        return None
    return ValueInput(
        instruction=state["instruction"],
        trajectory_caption=state.get("trajectory_caption") or "",
        semantic_map=tuple(state.get("semantic_map") or ()),
        answers=answers_of(state),
        new_waypoints=tuple(new),
        objects=objects_of(state),
        trajectory=history_of(state),
        step=state["step"],
        room=perception_of(ctx.require_env()).observation.room,
    )


async def ask_values(ctx: Context, inp: ValueInput, *, step: int, tag: str = "v") -> RoleAnswer[SemanticValues]:
    """The orchestrator's semantic values for ``inp`` (the one call of eq. 7)."""
    return await ask_role(
        ctx, "value", inp, output=SemanticValues, role="orchestrator", call="value", step=step, tag=tag
    )


def _answered(state: ProFocusState) -> RoleAnswer[SemanticValues] | None:
    """The values the orchestrator already asked for this step's final answers (``speculate``), if any."""
    ready = state.get("value_answer")
    if not ready or ready.get("step") != state["step"] or ready.get("answers") != len(state.get("query_history") or []):
        return None
    return RoleAnswer(
        output=SemanticValues.model_validate(ready["output"]), calls=ready["calls"], fallbacks=ready["fallbacks"]
    )


async def value(state: ProFocusState, runtime: Runtime[Context]) -> ValueUpdate:
    """Ask the orchestrator for V_sem of A_new with everything the loop gathered (S_t is stored by ``remember``).

    With ``Context.speculate="query+value"`` the orchestrator may have asked already, alongside its last
    sufficiency check, with the same input: that answer is used and no call is made here.
    """
    ctx = runtime.context
    step = state["step"]
    calls: list[dict[str, Any]] = []
    fallbacks: list[dict[str, Any]] = []
    values: dict[str, float] = {}
    inp = value_input(state, ctx)
    if inp is not None:
        asked = _answered(state) or await ask_values(ctx, inp, step=step)
        values, repaired = _valid_values(asked.output, list(inp.new_waypoints), step=step, default=ctx.default_value)
        calls, fallbacks = asked.calls, asked.fallbacks + repaired
    labels = dict(state.get("labels") or {})
    notify(ctx.observer, "values", instr_id=state["instr_id"], step=step, values=dict(values), labels=labels)
    return {"values": values, "step_calls": calls, "step_fallbacks": fallbacks}
