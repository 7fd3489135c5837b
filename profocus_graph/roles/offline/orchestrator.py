"""The offline orchestration agent: visual query (eq. 4), sufficiency (eq. 6), semantic values (eq. 7).

All three read the same :class:`~.situation.Situation` (the instruction, the evidence, the current
clause). Knobs are fields of :class:`~.settings.OfflineSettings`.

**Query, route instructions.** The pending landmarks are those of the current clause, then the
stop target once the agent is within one clause of it (or, at any point, when an object of its
category is within ``near_target`` metres), then the next clause's. Only landmarks the instruction
gives an attribute for (colour, material) need asking — the scanner reports categories only — and
only until an answer has found one with all the named attributes. For the first such landmark
whose category is in the semantic map on an object whose attributes no answer has told yet
(nearest first, then most ahead), the query is ``What colour and material is the <name> at
<right 40°>?`` with a focus region of ±``focus_half_width`` degrees around it.

**Query, object searches.** Every object of the map that may be the goal's target
(:func:`~.search.target_match` at least ``match_related``), nearest first, is looked at once:
``Is the <name> at <right 40°> the <target>? What is next to it?`` around it. The perceiver answers
from what is really inside the region, so a caption's passing mention of a sink is checked against
the view before the agent stops for it.

An object a query of this step already covered — its name in the query, its heading on the region's
arc and its elevation in the region's range — is not asked about again; with nothing left,
``query=None``. The same words are asked again for an object the region missed: two objects of one
name at one heading but different heights read the same (a clock on the horizon and one 26° up; the
first one's region ends at 25°; on REVERIE v2 train, 1 of 3,000 searches won, none lost;
evals/README, "After the third look: a query looks at the object it names").

**Sufficiency** is the same test: sufficient when no query is left to ask or the cap
``max_queries`` is reached.

**Values** are :func:`~.semantic_value.waypoint_value` of every new waypoint over the map with the
answers' attributes merged in; waypoints are named by their label.
"""

from __future__ import annotations

from langchain_core.runnables import RunnableConfig

from profocus_graph.contracts import (
    CallRecord,
    FocusRegion,
    OrchestratorInput,
    QueryAnswer,
    SemanticValues,
    Sufficiency,
    ValueInput,
    ViewObject,
    VisualQuery,
    WaypointValue,
)
from profocus_graph.perception.geometry import in_arc, wrap_deg
from profocus_graph.roles.base import Role
from profocus_graph.roles.offline.grounding import match
from profocus_graph.roles.offline.instructions import Landmark
from profocus_graph.roles.offline.search import target_match
from profocus_graph.roles.offline.semantic_value import waypoint_value
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.situation import Situation, situation

__all__ = ["OfflineQuery", "OfflineSufficiency", "OfflineValue", "plan_query", "where"]


def where(heading: float) -> str:
    """``right 40°`` / ``left 15°`` / ``ahead`` / ``behind``."""
    h = round(wrap_deg(heading))
    if abs(h) <= 5:
        return "ahead"
    if abs(h) >= 175:
        return "behind"
    return f"{'right' if h > 0 else 'left'} {abs(h)}°"


def _pending(sit: Situation, objects: tuple[ViewObject, ...]) -> list[Landmark]:
    s, parsed, progress = sit.settings, sit.parsed, sit.progress
    out: list[Landmark] = []
    clauses = parsed.clauses
    if not progress.exhausted:
        out.extend(clauses[progress.clause].landmarks)
    target = parsed.stop_target
    near = target is not None and any(
        o.distance is not None
        and o.distance <= s.near_target
        and match(Landmark(target.category, target.category), o, s) >= 1.0
        for o in objects
    )
    if target is not None and (progress.clause >= progress.final_index - 1 or near):
        out.append(target)
    if progress.clause + 1 < len(clauses):
        out.extend(clauses[progress.clause + 1].landmarks)
    seen, unique = set(), []
    for lm in out:
        if not lm.room and lm.attributes and lm not in seen:
            seen.add(lm)
            unique.append(lm)
    return unique


def _region(o: ViewObject, s: OfflineSettings) -> FocusRegion:
    lo = max(-90.0, min(o.elevation - s.focus_below, 90.0 - s.focus_height))
    left = wrap_deg(o.heading - s.focus_half_width)
    return FocusRegion(
        heading_from=-180.0 if left == 180.0 else left,  # a left edge reads −180, not +180
        heading_to=wrap_deg(o.heading + s.focus_half_width),
        elevation_from=lo,
        elevation_to=min(90.0, lo + s.focus_height),
    )


def _covered(o: ViewObject, query: str, history: tuple[QueryAnswer, ...]) -> bool:
    """A query of ``history`` looked at ``o`` already (the same words, where it has no region)."""
    for qa in history:
        if qa.region is None and qa.query == query:
            return True
        if (
            qa.region is not None
            and o.name.lower() in qa.query.lower()
            and in_arc(o.heading, qa.region.heading_from, qa.region.width)
            and qa.region.elevation_from <= o.elevation <= qa.region.elevation_to
        ):
            return True
    return False


def _nearest_first(o: ViewObject) -> tuple:
    return (o.distance if o.distance is not None else 99.0, abs(o.heading), o.name, o.heading)


def _route_query(inp: OrchestratorInput, sit: Situation) -> VisualQuery:
    s = sit.settings
    for lm in _pending(sit, inp.objects):
        if any(match(lm, o, s) >= s.match_confirmed for o in sit.evidence.objects):
            continue  # resolved: an answer already found it with the named attributes
        plain = Landmark(lm.category, lm.category)
        found = sorted((o for o in inp.objects if match(plain, o, s) >= 1.0 and not o.attributes), key=_nearest_first)
        for o in found:
            q = f"What colour and material is the {o.name} at {where(o.heading)}?"
            if _covered(o, q, inp.query_history):
                continue
            reason = f"the instruction names the {lm.text}; is this it?"
            return VisualQuery(query=q, region=_region(o, s), reason=reason)
    return VisualQuery(query=None, reason="no pending landmark with unknown attributes is in view")


def _search_query(inp: OrchestratorInput, sit: Situation) -> VisualQuery:
    s, target = sit.settings, sit.goal.target
    assert target is not None
    found = sorted((o for o in inp.objects if target_match(sit.goal, o, s) >= s.match_related), key=_nearest_first)
    for o in found:
        q = f"Is the {o.name} at {where(o.heading)} the {target.text}? What is next to it?"
        if _covered(o, q, inp.query_history):
            continue
        return VisualQuery(query=q, region=_region(o, s), reason=f"looking for the {target.text}; is this it?")
    return VisualQuery(query=None, reason=f"nothing in view may be the {target.text}")


def plan_query(inp: OrchestratorInput, settings: OfflineSettings = DEFAULT) -> VisualQuery:
    """The next query for ``inp`` or ``query=None`` (see module doc)."""
    sit = situation(
        inp.instruction, inp.objects, inp.query_history, inp.trajectory, inp.step, room=inp.room, settings=settings
    )
    if sit.parsed.empty:
        return VisualQuery(query=None, reason="empty instruction")
    if len(inp.query_history) >= inp.max_queries:
        return VisualQuery(query=None, reason=f"query cap {inp.max_queries} reached")
    return _search_query(inp, sit) if sit.search else _route_query(inp, sit)


class _Offline:
    """What the three orchestrator calls share: their settings and their call record."""

    role: str
    call_name: str

    def __init__(self, *, settings: OfflineSettings = DEFAULT) -> None:
        self.settings = settings

    def _record(self) -> CallRecord:
        return CallRecord(role=self.role, call=self.call_name, model="offline")


class OfflineQuery(_Offline, Role[OrchestratorInput, VisualQuery]):
    """Eq. 4: one focused visual query, or none."""

    role = "orchestrator"
    call_name = "query"

    async def acall(
        self, input: OrchestratorInput, config: RunnableConfig | None = None
    ) -> tuple[VisualQuery, CallRecord]:
        return plan_query(input, self.settings), self._record()


class OfflineSufficiency(_Offline, Role[OrchestratorInput, Sufficiency]):
    """Eq. 6: sufficient when nothing more can usefully be asked."""

    role = "orchestrator"
    call_name = "sufficiency"

    async def acall(
        self, input: OrchestratorInput, config: RunnableConfig | None = None
    ) -> tuple[Sufficiency, CallRecord]:
        q = plan_query(input, self.settings)
        if q.query is None:
            return Sufficiency(sufficient=True, reason=q.reason), self._record()
        return Sufficiency(sufficient=False, reason=f"still to ask: {q.query}"), self._record()


class OfflineValue(_Offline, Role[ValueInput, SemanticValues]):
    """Eq. 7: V_sem in [0, 1] for every new waypoint (see :mod:`.semantic_value`)."""

    role = "orchestrator"
    call_name = "value"

    async def acall(self, input: ValueInput, config: RunnableConfig | None = None) -> tuple[SemanticValues, CallRecord]:
        sit = situation(
            input.instruction,
            input.objects,
            input.answers,
            input.trajectory,
            input.step,
            room=input.room,
            settings=self.settings,
        )
        values = []
        for wp in input.new_waypoints:
            v, why = waypoint_value(sit, heading=wp.heading, elevation=wp.elevation, step=input.step)
            values.append(WaypointValue(waypoint=wp.label, value=v, reason=why))
        return SemanticValues(values=tuple(values)), self._record()
