"""orchestrate: the orchestration agent's side of the proactive perception loop (eqs. 4 and 6).

Each visit either ends the loop (the evidence is sufficient, no query is left, or the cap is hit)
or leaves a ``pending_query`` that the sufficiency edge sends to ``perceive``.

With ``Context.speculate`` the calls of one visit that do not depend on each other run at once: the
sufficiency check (eq. 6), the next query (eq. 4, the same input) and the semantic values (eq. 7, the
same answers); what the loop's outcome does not need is recorded as discarded. Every model sees
exactly the prompts of the sequential loop.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable
from typing import Any, Literal, TypedDict

from langgraph.runtime import Runtime

from profocus_graph.context import Context
from profocus_graph.contracts import FULL_PANORAMA, OrchestratorInput, Sufficiency, VisualQuery
from profocus_graph.nodes._common import (
    RoleAnswer,
    answers_of,
    ask_role,
    candidates_of,
    history_of,
    objects_of,
    perception_of,
)
from profocus_graph.nodes.value import ask_values, value_input
from profocus_graph.state import ProFocusState

__all__ = ["orchestrate", "orchestrator_input", "OrchestrateUpdate", "LoopEnd"]

LoopEnd = Literal["sufficient", "no-query", "cap"]


class OrchestrateUpdate(TypedDict, total=False):
    pending_query: dict[str, Any] | None
    """The next query ``{query, region, reason}`` for ``perceive``, or None when the loop ends."""
    loop_end: LoopEnd | None
    """Why the loop ended (None while it goes on)."""
    step_calls: list[dict[str, Any]]
    step_fallbacks: list[dict[str, Any]]
    value_answer: dict[str, Any] | None
    """Semantic values asked alongside the check that ended the loop (``speculate="query+value"``)."""


def orchestrator_input(state: ProFocusState, ctx: Context) -> OrchestratorInput:
    """The context of eqs. 4 and 6: C_t, τ_t, I and H_query."""
    return OrchestratorInput(
        instruction=state["instruction"],
        trajectory_caption=state.get("trajectory_caption") or "",
        semantic_map=tuple(state.get("semantic_map") or ()),
        objects=objects_of(state),
        trajectory=history_of(state),
        candidates=tuple(candidates_of(state)),
        query_history=answers_of(state),
        step=state["step"],
        max_queries=ctx.max_queries,
        room=perception_of(ctx.require_env()).observation.room,
    )


def _query_key(ctx: Context) -> str:
    return (
        "query_or_sufficient" if ctx.sufficiency_mode == "merged" and ctx.has_role("query_or_sufficient") else "query"
    )


class _Visit:
    """One visit's calls: what they leave in state, and the speculative ones not used."""

    def __init__(self, step: int) -> None:
        self.step = step
        self.calls: list[dict[str, Any]] = []
        self.fallbacks: list[dict[str, Any]] = []

    def keep(self, answer: RoleAnswer[Any] | None) -> None:
        if answer is not None:
            self.calls += answer.calls
            self.fallbacks += answer.fallbacks

    def discard(self, answer: RoleAnswer[Any] | None) -> None:
        """A speculative answer the loop did not need: its record stays (the tokens were spent), marked
        discarded; its fallback is not one the run took."""
        if answer is not None:
            note = "speculative: asked alongside the sufficiency check, not used"
            self.calls += [{**c, "discarded": True, "notes": [*c.get("notes", []), note]} for c in answer.calls]

    def update(self, pending: dict[str, Any] | None, why: LoopEnd | None, values: Any = None) -> OrchestrateUpdate:
        out: OrchestrateUpdate = {
            "pending_query": pending,
            "loop_end": why,
            "step_calls": self.calls,
            "step_fallbacks": self.fallbacks,
        }
        if values is not None:
            out["value_answer"] = values
        return out


def _pending(query: VisualQuery) -> dict[str, Any]:
    region = query.region or FULL_PANORAMA
    return {"query": query.query, "region": region.model_dump(), "reason": query.reason}


async def _gather(*calls: Awaitable[Any] | None) -> list[Any]:
    """Run the given calls at once (None stays None); the first error cancels the others."""
    live = [c for c in calls if c is not None]
    async with asyncio.TaskGroup() as tg:
        tasks = [tg.create_task(c) for c in live]  # type: ignore[arg-type]
    results = iter(t.result() for t in tasks)
    return [None if c is None else next(results) for c in calls]


async def orchestrate(state: ProFocusState, runtime: Runtime[Context]) -> OrchestrateUpdate:
    """Judge the sufficiency of H_query (eq. 6) and, if more is needed, ask the next query (eq. 4).

    In ``merged`` sufficiency mode one call does both: a null query means sufficient.
    """
    ctx = runtime.context
    step = state["step"]
    asked = len(state.get("query_history") or [])
    inp = orchestrator_input(state, ctx)
    visit = _Visit(step)
    two_call = ctx.sufficiency_mode == "two-call"
    if asked > 0 and ctx.speculate != "off":
        return await _speculative(state, ctx, inp, visit, asked)
    if two_call and asked > 0:
        verdict = await _ask_sufficiency(ctx, inp, step=step, asked=asked)
        visit.keep(verdict)
        if verdict.output.sufficient:
            return visit.update(None, "sufficient")
    if asked >= ctx.max_queries:
        return visit.update(None, "cap")
    query = await _ask_query(ctx, inp, step=step, asked=asked)
    visit.keep(query)
    if not query.output.query:
        return visit.update(None, "sufficient" if asked else "no-query")
    return visit.update(_pending(query.output), None)


def _ask_sufficiency(
    ctx: Context, inp: OrchestratorInput, *, step: int, asked: int
) -> Awaitable[RoleAnswer[Sufficiency]]:
    """Eq. 6: is the evidence gathered so far enough (the two-call mode's check)?"""
    tag = f"q{asked}"
    return ask_role(
        ctx, "sufficiency", inp, output=Sufficiency, role="orchestrator", call="sufficiency", step=step, tag=tag
    )


def _ask_query(ctx: Context, inp: OrchestratorInput, *, step: int, asked: int) -> Awaitable[RoleAnswer[VisualQuery]]:
    """Eq. 4: the next visual query and its focus region (or none: sufficient)."""
    tag = f"q{asked}"
    return ask_role(
        ctx, _query_key(ctx), inp, output=VisualQuery, role="orchestrator", call="query", step=step, tag=tag
    )


async def _speculative(
    state: ProFocusState, ctx: Context, inp: OrchestratorInput, visit: _Visit, asked: int
) -> OrchestrateUpdate:
    """A visit after the first query with ``speculate`` on: the check, the next query and the values at once."""
    step = state["step"]
    two_call = ctx.sufficiency_mode == "two-call"
    more = asked < ctx.max_queries
    if not two_call and not more:
        return visit.update(None, "cap")  # merged mode at the cap: no call to make here
    check = _ask_sufficiency(ctx, inp, step=step, asked=asked) if two_call else None
    query = _ask_query(ctx, inp, step=step, asked=asked) if more else None
    vinp = value_input(state, ctx) if ctx.speculate == "query+value" else None
    values = ask_values(ctx, vinp, step=step, tag=f"v@q{asked}") if vinp is not None else None
    verdict, next_query, valued = await _gather(check, query, values)
    visit.keep(verdict)
    if verdict is not None and verdict.output.sufficient:
        why: LoopEnd | None = "sufficient"
        visit.discard(next_query)
    elif next_query is None:
        why = "cap"
    else:
        visit.keep(next_query)
        why = None if next_query.output.query else "sufficient"
    if why is None:
        visit.discard(valued)
        return visit.update(_pending(next_query.output), None)
    if valued is None:
        return visit.update(None, why)
    # the value node uses this answer, and leaves its record and fallbacks in state as its own
    ready = {
        "step": step,
        "answers": asked,
        "output": valued.output.model_dump(mode="json"),
        "calls": valued.calls,
        "fallbacks": valued.fallbacks,
    }
    return visit.update(None, why, ready)
