"""Object search (REVERIE-style goals): where the target may be, and whether it is in sight.

**Is this the target?** (:func:`target_match`). An object is the goal's target by
:func:`~.goal.name_match` of its name against the target phrase; when the target names a part
(*the castors on the chair*) or a possessive (*the sink's stopper*), the object it belongs to counts
too, if it matches at least ``search_whole``. A named colour or material the object is known not
to have scales the match by ``match_wrong_attribute``.

**Sightings** (:func:`sightings`). The objects that may be the target, at least ``search_target``
good: those perception reported this step when it answered any query (proactive perception looks
at the map's candidates and answers from what is really there), else — agents without perception
— the map's own objects.

**In the goal's room?** (:func:`in_goal_room`). Yes when the room the agent is read to be in (the
environment's, else the caption room named in the most sectors, :func:`~.grounding.room_evidence`)
is the goal's; unknown (None) when either room is unknown, or when captions name another room most
but the goal's room in ``room_sectors`` sectors or more too: the agent stands where both show, in a
doorway or a room the captioner calls by its neighbour's name (a bathroom named all round an
office); no only when the goal's room is named in fewer. The answer gates a sighting's stop (see
:mod:`.decider`) and the pull towards a door or back into the room below.

**The value of a direction** (:func:`search_value`), from ``0.5`` up or down by (the
``w_search_*`` settings, cues within ``search_width`` degrees of the heading):

* the goal's room named that way by captions (``w_search_room`` · match), or furniture typical of it
  that way (``w_search_room_object``); with neither, a room the goal's room is usually entered from
  named that way (``w_search_next_room``, :data:`~.vocabulary.NEXT_ROOMS`: a bathroom off a bedroom
  or a hall);
* something that may be the target that way (``w_search_target`` · match, closer in angle better);
* another object the instruction names that way (``w_search_reference``);
* not known to be in the goal's room (in another, or in one no caption names,
  ``search_leave_unknown``): a door that way (``w_search_leave``); in it: ``−w_search_stay`` for a
  direction with none of its cues (leaving it);
* no heading is preferred for its own sake: a search has no route to keep to, and on REVERIE v2
  train (seed 3, 600 episodes, after step 0) an unvisited neighbour ahead (within 30°) led nearer a
  goal viewpoint 37 % of the time, one behind (over 120°) 50–53 %, every neighbour 41 % — going on
  ahead walks the agent away from goals it has passed. (``search_keep_heading`` restores
  ``w_search_ahead · (fit − 0.5)`` for going on ahead and ``−w_back`` behind, after step 0);
* *upstairs* / *downstairs*: ``±w_stairs`` for a waypoint climbing the right / wrong way; without
  such a cue ``−w_stairs/2`` for a steep waypoint (on REVERIE v2 train, 95 % of the goals named on
  no other floor are on the start's floor).
"""

from __future__ import annotations

from collections.abc import Iterable

from profocus_graph.contracts import ViewObject
from profocus_graph.perception.geometry import wrap_deg
from profocus_graph.roles.offline.goal import PART_WORDS, Goal, Phrase, name_match
from profocus_graph.roles.offline.grounding import direction_fit, room_sectors
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.situation import Situation
from profocus_graph.roles.offline.vocabulary import COLOURS, MATERIALS, NEXT_ROOMS, RELATED, ROOM_OBJECTS, canonical

__all__ = ["target_match", "sightings", "search_value", "room_matches", "in_goal_room"]


def _attributes_agree(phrase: Phrase, obj: ViewObject, s: OfflineSettings) -> float:
    words = {w for a in obj.attributes for w in a.lower().split()}
    colours = {COLOURS[w] for w in words if w in COLOURS}
    materials = {MATERIALS[w] for w in words if w in MATERIALS}
    f = 1.0
    if phrase.colour and colours and phrase.colour not in colours:
        f *= s.match_wrong_attribute
    if phrase.material and materials and phrase.material not in materials:
        f *= s.match_wrong_attribute
    return f


def target_match(goal: Goal, obj: ViewObject, settings: OfflineSettings = DEFAULT) -> float:
    """How well ``obj`` is the goal's target, in [0, 1] (see module doc)."""
    if goal.target is None:
        return 0.0
    m = name_match(goal.target, obj.name, settings)
    if goal.whole is not None and (goal.target.head in PART_WORDS or m == 0.0):
        w = name_match(goal.whole, obj.name, settings)
        if w >= settings.search_whole:
            m = max(m, w)
    return m * _attributes_agree(goal.target, obj, settings) if m > 0 else 0.0


def sightings(sit: Situation) -> list[tuple[float, ViewObject]]:
    """Objects in sight that may be the target, best first (see module doc)."""
    s = sit.settings
    pool = sit.answered if sit.asked else sit.evidence.objects
    found = [(target_match(sit.goal, o, s), o) for o in pool]
    found = [(m, o) for m, o in found if m >= s.search_target]
    found.sort(key=lambda mo: (-mo[0], mo[1].distance if mo[1].distance is not None else 99.0, mo[1].name))
    return found


def room_matches(room: str, name: str, settings: OfflineSettings = DEFAULT) -> float:
    """How well a room noun ``name`` (a caption's *restroom*) names ``room``."""
    cat = canonical(name)
    if cat == room:
        return 1.0
    return settings.match_related if cat in RELATED.get(room, ()) or room in RELATED.get(cat or "", ()) else 0.0


def in_goal_room(sit: Situation) -> bool | None:
    """The agent is in the goal's room (True / False), or None when either room is unknown or the
    goal's room is named all round as well as another (see module doc)."""
    if sit.goal.room is None or sit.evidence.room is None:
        return None
    if room_matches(sit.goal.room, sit.evidence.room, sit.settings) > 0:
        return True
    named = room_sectors(sit.evidence.objects).get(sit.goal.room, ())
    return None if len(named) >= sit.settings.room_sectors else False


def _that_way(objects: Iterable[ViewObject], heading: float, s: OfflineSettings) -> list[tuple[float, ViewObject]]:
    """Objects within ``search_width`` degrees of ``heading`` with their closeness in angle (1 ahead,
    ``1 − landmark_edge`` at the edge)."""
    out = []
    for o in objects:
        diff = abs(wrap_deg(o.heading - heading))
        if diff <= s.search_width:
            out.append((1.0 - s.landmark_edge * diff / s.search_width, o))
    return out


def _room_terms(sit: Situation, near: list[tuple[float, ViewObject]]) -> tuple[float, list[str]]:
    s, room = sit.settings, sit.goal.room
    if room is None:
        return 0.0, []
    named = max((c * room_matches(room, o.name, s) for c, o in near), default=0.0)
    furniture = any(room in ROOM_OBJECTS.get(canonical(o.name) or "", ()) for _, o in near)
    v, why = 0.0, []
    if named > 0:
        v += s.w_search_room * named
        why.append(f"{room} that way {named:.2f}")
    if furniture:
        v += s.w_search_room_object
        why.append(f"{room} furniture that way")
    bare = named == 0 and not furniture  # nothing of the goal's room that way
    if bare and s.w_search_next_room:
        nxt = [o.name for _, o in near if canonical(o.name) in NEXT_ROOMS.get(room, ())]
        if nxt:
            v += s.w_search_next_room
            why.append(f"{nxt[0]} that way, next to a {room}")
    inside = in_goal_room(sit)
    if inside and bare:
        v -= s.w_search_stay
        why.append(f"leaves the {room}")
    # not known to be in it: the agent's room is another, or no caption names it
    leaving = inside is False or (inside is None and s.search_leave_unknown)
    if leaving and any(canonical(o.name) in ("door", "arch") for _, o in near):
        v += s.w_search_leave
        why.append("a door out")
    return v, why


def _object_terms(sit: Situation, near: list[tuple[float, ViewObject]]) -> tuple[float, list[str]]:
    s, goal = sit.settings, sit.goal
    v, why = 0.0, []
    target = max((c * target_match(goal, o, s) for c, o in near), default=0.0)
    if target > 0:
        v += s.w_search_target * target
        why.append(f"{goal.target.text if goal.target else '?'} that way {target:.2f}")
    refs = {r.head for r in goal.references}
    if refs and any(canonical(o.name) in refs for _, o in near):
        v += s.w_search_reference
        why.append("a named object that way")
    return v, why


def search_value(sit: Situation, *, heading: float, elevation: float, step: int) -> tuple[float, str]:
    """``(V_sem, reason)`` of a waypoint for an object search (see module doc)."""
    s = sit.settings
    near = _that_way(sit.evidence.objects, heading, s)
    v, reasons = 0.0, []
    for dv, why in (_room_terms(sit, near), _object_terms(sit, near)):
        v += dv
        reasons += why
    if step > 0 and s.search_keep_heading:
        v += s.w_search_ahead * (direction_fit(heading, "straight", s) - 0.5)
        if abs(heading) > s.behind:
            v -= s.w_back
            reasons.append("behind")
    if sit.goal.vertical is not None:
        up = sit.goal.vertical == "up"
        if (elevation > s.climb) if up else (elevation < -s.climb):
            v += s.w_stairs
            reasons.append(f"stairs {sit.goal.vertical}")
        elif (elevation < -s.climb) if up else (elevation > s.climb):
            v -= s.w_stairs
    elif abs(elevation) > s.steep:
        v -= s.w_stairs / 2  # most goals are on the floor the agent starts on
        reasons.append("steep")
    value = min(s.value_ceiling, max(s.value_floor, 0.5 + v))
    return round(value, 4), "; ".join(reasons) or "nothing to go by"
