"""perceive: the perception agent answers the pending query on the focus crop only (eq. 5)."""

from __future__ import annotations

from typing import Any, TypedDict

from langgraph.runtime import Runtime

from profocus_graph.context import Context
from profocus_graph.contracts import FocusRegion, Perception, QueryAnswer, VisualQuery
from profocus_graph.hooks import notify
from profocus_graph.nodes._common import ask_role, perception_of
from profocus_graph.perception import perceive_input
from profocus_graph.state import ProFocusState

__all__ = ["perceive", "PerceiveUpdate"]


class PerceiveUpdate(TypedDict):
    query_history: list[dict[str, Any]]
    """H_query with this (q, a) appended."""
    pending_query: None
    step_calls: list[dict[str, Any]]
    step_fallbacks: list[dict[str, Any]]


async def perceive(state: ProFocusState, runtime: Runtime[Context]) -> PerceiveUpdate:
    """Crop O_t to R_focus, ask the perceiver, append (q, a) to H_query."""
    ctx = runtime.context
    sp = perception_of(ctx.require_env())
    step = state["step"]
    pending = state["pending_query"] or {}
    region = FocusRegion(**pending["region"])
    inp = perceive_input(sp.observation, sp.panorama, region, pending["query"], max_pixels=ctx.max_crop_pixels)
    n = len(state.get("query_history") or [])
    asked = await ask_role(
        ctx, "perceiver", inp, output=Perception, role="perceiver", call="answer", step=step, tag=f"q{n}"
    )
    answer = asked.output
    qa = QueryAnswer(query=pending["query"], region=region, answer=answer.answer, objects=answer.objects)
    notify(
        ctx.observer,
        "query",
        instr_id=state["instr_id"],
        step=step,
        query=VisualQuery(query=pending["query"], region=region, reason=pending.get("reason", "")),
        perceive_input=inp,
        answer=answer,
    )
    return {
        "query_history": [*(state.get("query_history") or []), qa.model_dump()],
        "pending_query": None,
        "step_calls": asked.calls,
        "step_fallbacks": asked.fallbacks,
    }
