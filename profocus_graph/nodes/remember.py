"""remember: store this step's multimodal context S_t = {I, τ_t, C_t, {a_i}} in the memory bank M (eq. 8).

Every path of the graph runs it, right before the decision — ProFocus and its ablations after the
search, the NavGPT- and MapGPT-style baselines after their own observation — so the decision agent's
retrieval, the trajectory caption f_rec and the baselines' histories all read from M. C_t is kept
as the objects that matter (:func:`~profocus_graph.memory.objects_that_matter`: those the instruction
or one of the step's queries mentions first, then the nearest, ``Context.memory_objects`` of them);
the answers are kept whole. The layout of S_t is documented in :mod:`profocus_graph.memory`.
"""

from __future__ import annotations

import math
from typing import Any, TypedDict

from langgraph.runtime import Runtime

from profocus_graph.context import Context
from profocus_graph.memory import MemoryBank, objects_that_matter
from profocus_graph.nodes._common import answers_of, candidates_of, objects_of, perception_of
from profocus_graph.state import ProFocusState

__all__ = ["remember", "RememberUpdate", "step_context"]


class RememberUpdate(TypedDict):
    memory: dict[str, Any]
    """``{key, step, objects, answers}``: where S_t went and how much of C_t and {a_i} it holds."""


def step_context(state: ProFocusState, ctx: Context) -> dict[str, Any]:
    """S_t of the current step, as stored (see :mod:`profocus_graph.memory`)."""
    answers = answers_of(state)
    kept = objects_that_matter(
        objects_of(state), [state["instruction"], *(a.query for a in answers)], budget=ctx.memory_objects
    )
    vp = state["viewpoint"]
    return {
        "step": state["step"],
        "viewpoint": vp,
        "label": (state.get("labels") or {}).get(vp, vp),
        "room": perception_of(ctx.require_env()).observation.room,
        "heading": round(math.degrees(state["heading"]) % 360.0, 4),
        "at": len(state.get("trajectory") or [vp]) - 1,
        "instruction": state["instruction"],
        "trajectory_caption": state.get("trajectory_caption") or "",
        "objects": [o.model_dump(include={"name", "heading", "distance", "attributes"}) for o in kept],
        "answers": [{"query": a.query, "answer": a.answer} for a in answers],
        "candidates": [
            {"waypoint": c.waypoint, "label": c.label, "heading": c.heading, "distance": c.distance}
            for c in candidates_of(state)
        ],
        "summary": state.get("viewpoint_summary"),
        "directions": list(state.get("directions") or []),
        "arrival": state.get("arrival"),
    }


async def remember(state: ProFocusState, runtime: Runtime[Context]) -> RememberUpdate:
    """Write S_t to M under this step's key (a replayed step overwrites its own entry, nothing else)."""
    s_t = step_context(state, runtime.context)
    key = await MemoryBank(runtime.store, runtime.context.memory_namespace_key(state["instr_id"])).aput(s_t)
    return {"memory": {"key": key, "step": s_t["step"], "objects": len(s_t["objects"]), "answers": len(s_t["answers"])}}
