"""directions: the NavGPT-style observation — one description per direction, objects within 3 m.

NavGPT reads, per viewpoint, eight one-sentence descriptions (absolute sector i centred on 45·i) that
it computed offline (BLIP-2 captions summarised by GPT-3.5), the objects within 3 m from the
Matterport3D annotations, and one sentence about the whole viewpoint. This node gathers the same:

* **Where the world has NavGPT's text** (the Matterport3D text world; the pre-rendered views with
  annotations), the sectors' summaries — NavGPT's own input — and no model call.
* **Where it has only pixels** (the bundled houses; real images without annotations), one caption
  call per direction to the perceiver (:data:`CAPTION_QUERY` on the direction's crop of the
  panorama, :data:`CAPTION_REGION` wide), recorded as ``perceiver``/``caption`` calls: the runtime
  stand-in for NavGPT's offline captioner. Captions of a viewpoint are taken again from the memory
  bank on a revisit (the sectors are absolute, so they do not depend on where the agent faces).
* **Neither**: the directions say so.

The objects within ``Context.navgpt_object_range`` metres come from the world's annotations (the
NavGPT lists in the text world; the houses' objects elsewhere), as NavGPT's came from Matterport3D's.
Nothing here calls the ProFocus scanner.
"""

from __future__ import annotations

import asyncio
import math
from typing import Any, TypedDict

from langgraph.runtime import Runtime

from profocus_graph.context import Context
from profocus_graph.contracts import FocusRegion, Perception, QueryAnswer, ViewObject
from profocus_graph.envs.base import Observation, SceneObject
from profocus_graph.memory import MemoryBank
from profocus_graph.nodes._common import RoleAnswer, ask_role, perception_of
from profocus_graph.perception import perceive_input, wrap_deg
from profocus_graph.perception.directional_views import to_view_object
from profocus_graph.state import ProFocusState

__all__ = ["directions", "DirectionsUpdate", "CAPTION_QUERY", "CAPTION_WIDTH", "CAPTION_ELEVATION", "world_objects"]

CAPTION_QUERY = "Describe this view in one sentence: what kind of room or space it shows and its main objects."
CAPTION_WIDTH = 75.0
"""Degrees of heading a direction's caption crop covers: one 640×480 Matterport3D view (≈ 75° wide)."""
CAPTION_ELEVATION = (-60.0, 60.0)
"""The elevations it covers: NavGPT captioned three stacked views (−30°, 0°, +30°, each 60° tall)."""


class DirectionsUpdate(TypedDict):
    directions: list[str]
    """The 8 descriptions, sector i centred on absolute heading 45·i."""
    viewpoint_summary: str | None
    objects: list[dict[str, Any]]
    """C_t in NavGPT's sense: the objects within range (:class:`ViewObject` dumps, relative headings)."""
    query_history: list[dict[str, Any]]
    """The caption answers, where captions were asked (so non-LLM deciders can read their objects)."""
    step_calls: list[dict[str, Any]]
    step_fallbacks: list[dict[str, Any]]


def _navgpt_text(obs: Observation) -> list[str] | None:
    """The world's own 8 sector texts (NavGPT's one-sentence summaries, else the captions), or None."""
    sectors = sorted(obs.sectors, key=lambda s: s.index)
    if len(sectors) != 8 or not any(s.summary or s.caption for s in sectors):
        return None
    return [s.summary or s.caption for s in sectors]


def world_objects(obs: Observation, within: float) -> tuple[SceneObject, ...]:
    """The objects NavGPT would list: the sectors' own lists when the world has NavGPT's data, else the
    observation's annotated objects at a known distance of at most ``within`` metres."""
    if any(s.summary is not None or s.objects for s in obs.sectors):
        listed = [o for s in obs.sectors for o in s.objects]
    else:
        listed = list(obs.objects)
    return tuple(o for o in listed if o.distance is not None and o.distance <= within)


def _caption_region(sector: int, heading: float) -> FocusRegion:
    centre = 45.0 * sector - math.degrees(heading)
    return FocusRegion(
        heading_from=wrap_deg(centre - CAPTION_WIDTH / 2),
        heading_to=wrap_deg(centre + CAPTION_WIDTH / 2),
        elevation_from=CAPTION_ELEVATION[0],
        elevation_to=CAPTION_ELEVATION[1],
    )


async def _captions(state: ProFocusState, ctx: Context) -> tuple[list[str], list[QueryAnswer], list[RoleAnswer]]:
    sp = perception_of(ctx.require_env())
    step = state["step"]
    inputs = [
        perceive_input(
            sp.observation,
            sp.panorama,
            _caption_region(i, sp.observation.heading),
            CAPTION_QUERY,
            max_pixels=ctx.max_crop_pixels,
        )
        for i in range(8)
    ]
    asked = await asyncio.gather(
        *(
            ask_role(ctx, "perceiver", inp, output=Perception, role="perceiver", call="caption", step=step, tag=f"c{i}")
            for i, inp in enumerate(inputs)
        )
    )
    answers = [
        QueryAnswer(query=inp.query, region=inp.region, answer=a.output.answer, objects=a.output.objects)
        for inp, a in zip(inputs, asked)
    ]
    for a in asked:  # the perceiver's answer prompt, asked for a caption: recorded as what it was for
        for c in a.calls:
            c["call"] = "caption"
    return [a.answer for a in answers], answers, list(asked)


async def directions(state: ProFocusState, runtime: Runtime[Context]) -> DirectionsUpdate:
    """Read or caption the 8 directions of the current viewpoint; list the objects within range."""
    ctx = runtime.context
    sp = perception_of(ctx.require_env())
    obs = sp.observation
    texts = _navgpt_text(obs)
    answers: list[QueryAnswer] = []
    asked: list[RoleAnswer] = []
    if texts is None and sp.panorama is not None:
        earlier = await MemoryBank(runtime.store, ctx.memory_namespace_key(state["instr_id"])).aget(obs.viewpoint)
        if earlier is not None and len(earlier.get("directions") or ()) == 8:
            texts = list(earlier["directions"])
        else:
            texts, answers, asked = await _captions(state, ctx)
    objects: list[ViewObject] = [to_view_object(o, obs, None) for o in world_objects(obs, ctx.navgpt_object_range)]
    return {
        "directions": texts or [""] * 8,
        "viewpoint_summary": obs.summary,
        "objects": [o.model_dump() for o in objects],
        "query_history": [a.model_dump() for a in answers],
        "step_calls": [c for a in asked for c in a.calls],
        "step_fallbacks": [f for a in asked for f in a.fallbacks],
    }
