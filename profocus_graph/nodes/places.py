"""places: the MapGPT-style observation — number the places and keep one view per place (no model call).

MapGPT numbers places as it first sees them (Place 0 = the start, then each new candidate in
candidate order, ascending absolute heading) and shows, for every place observed so far, the view
toward it from where it was last a candidate: the one of its 36 discrete 640×480 views (headings
every 30°, elevations −30°/0°/+30°) nearest to it. Here that view is

* in image worlds, the crop of the panorama with the same footprint (≈ 75° × 60°, centred on the
  discrete view MapGPT would pick), at the panorama's own resolution and never more than 640×480,
  kept in the memory bank's view store (:meth:`~profocus_graph.memory.MemoryBank.aput_view`);
* in text worlds, the full caption (down / middle / top) of the NavGPT sector that contains the
  candidate's heading, as the closest text to one image — the text that stands in for "Image n";
* otherwise nothing (the prompt says the place has no image).

The objects the world annotates here go to ``objects`` for deciders that cannot look at images (the
offline roles); the MapGPT prompt never shows them.
"""

from __future__ import annotations

import math
from typing import Any, TypedDict

from langgraph.runtime import Runtime

from profocus_graph.baselines.mapgpt import VIEW_HFOV, VIEW_SIZE, VIEW_VFOV, number_places, view_direction
from profocus_graph.baselines.navgpt import sector_of
from profocus_graph.context import Context
from profocus_graph.contracts import FocusRegion
from profocus_graph.envs.base import Candidate, Observation
from profocus_graph.memory import MemoryBank
from profocus_graph.nodes._common import StepPerception, perception_of
from profocus_graph.perception import crop_region, wrap_deg
from profocus_graph.perception.directional_views import scene_objects, to_view_object
from profocus_graph.state import ProFocusState

__all__ = ["places", "PlacesUpdate", "candidate_order"]


class PlacesUpdate(TypedDict):
    places: dict[str, dict[str, Any]]
    """Entries of the places seen now (new numbers, views replaced by this viewpoint's)."""
    objects: list[dict[str, Any]]
    """What the current views show, for non-LLM deciders (:class:`ViewObject` dumps)."""


def candidate_order(candidates: tuple[Candidate, ...]) -> list[Candidate]:
    """MapGPT's candidate order: ascending absolute heading (then id, for ties)."""
    return sorted(candidates, key=lambda c: (round(math.degrees(c.heading) % 360.0, 6), c.viewpoint))


def _sector_text(obs: Observation, heading: float) -> str | None:
    sectors = {s.index: s for s in obs.sectors}
    s = sectors.get(sector_of(heading))
    return s.caption if s is not None and s.caption else None


async def _view_entry(sp: StepPerception, c: Candidate, bank: MemoryBank, place: int) -> dict[str, Any]:
    obs = sp.observation
    heading, elevation = view_direction(math.degrees(c.heading) % 360.0, math.degrees(c.elevation))
    entry: dict[str, Any] = {
        "place": place,
        "source": obs.viewpoint,
        "heading": heading,
        "elevation": elevation,
        "text": None,
        "image": None,
    }
    if sp.panorama is not None:
        rel = heading - math.degrees(obs.heading)
        region = FocusRegion(
            heading_from=wrap_deg(rel - VIEW_HFOV / 2),
            heading_to=wrap_deg(rel + VIEW_HFOV / 2),
            elevation_from=elevation - VIEW_VFOV / 2,
            elevation_to=elevation + VIEW_VFOV / 2,
        )
        crop = crop_region(sp.panorama, region, max_pixels=VIEW_SIZE[0] * VIEW_SIZE[1])
        entry["image"] = await bank.aput_view(c.viewpoint, crop.image.pixels)
    else:
        entry["text"] = _sector_text(obs, math.degrees(c.heading))
    return entry


async def places(state: ProFocusState, runtime: Runtime[Context]) -> PlacesUpdate:
    """Give new places their numbers and refresh the view of every current candidate."""
    ctx = runtime.context
    sp = perception_of(ctx.require_env())
    obs = sp.observation
    known = {vp: p["place"] for vp, p in (state.get("places") or {}).items()}
    ordered = candidate_order(obs.candidates)
    numbers = number_places(state.get("start") or obs.viewpoint, [c.viewpoint for c in ordered], known)
    bank = MemoryBank(runtime.store, ctx.memory_namespace_key(state["instr_id"]))
    update: dict[str, dict[str, Any]] = {}
    if obs.viewpoint not in known:  # the start: a place with no view of its own
        update[obs.viewpoint] = dict.fromkeys(("source", "heading", "elevation", "text", "image")) | {
            "place": numbers[obs.viewpoint]
        }
    for c in ordered:
        update[c.viewpoint] = await _view_entry(sp, c, bank, numbers[c.viewpoint])
    objects = [to_view_object(o, obs, None).model_dump() for o in scene_objects(obs)]
    return {"places": update, "objects": objects}
