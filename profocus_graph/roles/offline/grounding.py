"""Grounding an instruction in what the agent has seen: landmark matches, rooms, progress, direction values.

Everything here is a pure function of role-contract inputs (instruction text, structured semantic
map, structured trajectory, perception answers), shared by the offline orchestrator and decider so
they agree on where the agent is in the instruction.

**Progress** (:func:`track_progress`). The agent walks through the clauses in order. Each move
spends one unit of the current clause's :func:`~.instructions.clause_budget` (a done turn clause
takes ``turn_share`` of a move, so the rest of that move goes to the next clause), and evidence
ends a clause early: a turn clause ends with a move that turns its way (within ``turn_match``
degrees); a clause that goes *to* or *into* a landmark ends when the landmark is reached (an object
within ``reached`` metres, or the agent in that room — the room it is in *now* counts, so *enter the
kitchen* is done on entering it); an object seen within reach is *ahead*, not underfoot, so a
clause ended by one ends with the move that leaves this waypoint — that move still goes to the object
and the next clause (*… to the sofa, turn left*) starts at the waypoint after it — unless no clause
that moves follows (the stop reads the same object where it is seen). Measured on R2R train, 1,000
episodes on each of seeds 3 / 1 / 2: SR 31.0 → 32.0, 31.3 → 31.7, 31.6 → 32.4, SPL 26.5 → 27.4,
26.8 → 27.3, 26.9 → 27.6 (a room read from captions ending its clause a move later too gave 31.3 on
seed 3). An *exit* clause ends when the agent is out of the room it leaves
(its first room) or in the room it goes to (*leave the kitchen for the hallway*). No clause
that moves is done before the first move: *walk down the stairs* is not done by the stairs in front
of the start, only once the agent has stepped on (measured on R2R train, 1,000 episodes: SR
30.6 → 31.2 and NE 7.51 → 7.25 m once the first clause waits for a move). The
pointer never moves back. (Knobs: :class:`~.settings.OfflineSettings`.)

**Landmark matches** (:func:`match`). Same canonical category 1.0, a related one
``match_related`` (:data:`~.vocabulary.RELATED`); then each attribute the instruction gives
multiplies by 1.0 when the object is known to have it, ``match_wrong_attribute`` when the object is
known to have another value of that kind, ``match_unknown_attribute`` when unknown — so an
unperceived chair is a fair match for "the blue chair", a perceived red one a poor match. Two
thresholds read these numbers: ``match_confirmed`` (every named attribute perceived) and
``match_plausible`` (the category, attributes not contradicted).

**Rooms** (:func:`room_evidence`). A room is where the agent is when the environment says so (the
role input's ``room``, else ``StepSummary.room``), or when room nouns of captions name it in at
least ``room_sectors`` of the eight 45° sectors around the agent, or — failing both — when at least
``room_objects`` objects typical of it (:data:`~.vocabulary.ROOM_OBJECTS`) are within ``reached`` m.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from profocus_graph.contracts import QueryAnswer, StepSummary, ViewObject
from profocus_graph.perception.geometry import wrap_deg
from profocus_graph.roles.offline.instructions import DIRECTION_HEADINGS, Clause, Landmark, ParsedInstruction
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.vocabulary import COLOURS, MATERIALS, RELATED, ROOM_OBJECTS, canonical, is_room

__all__ = [
    "Progress",
    "Evidence",
    "match",
    "evidence_of",
    "room_evidence",
    "room_sectors",
    "sector_of",
    "track_progress",
    "direction_fit",
    "landmark_in_direction",
    "target_reached",
    "in_room",
    "target_room",
    "room_match",
]


@dataclass(frozen=True, slots=True)
class Evidence:
    """What one step saw, in matchable form."""

    objects: tuple[ViewObject, ...]
    room: str | None
    """Canonical room category the agent is in, if known."""


def _attr_values(obj: ViewObject) -> tuple[set[str], set[str]]:
    colours, materials = set(), set()
    for a in obj.attributes:
        for w in a.lower().split():
            if w in COLOURS:
                colours.add(COLOURS[w])
            if w in MATERIALS:
                materials.add(MATERIALS[w])
    return colours, materials


def _attribute_factor(wanted: str | None, known: set[str], s: OfflineSettings) -> float:
    if not wanted:
        return 1.0
    if wanted in known:
        return 1.0
    return s.match_wrong_attribute if known else s.match_unknown_attribute


def match(landmark: Landmark, obj: ViewObject, settings: OfflineSettings = DEFAULT) -> float:
    """How well ``obj`` is ``landmark``, in [0, 1] (see module doc)."""
    cat = canonical(obj.name)
    if cat is None:
        return 0.0
    if cat == landmark.category:
        m = 1.0
    elif cat in RELATED.get(landmark.category, ()):
        m = settings.match_related
    else:
        return 0.0
    colours, materials = _attr_values(obj)
    return (
        m
        * _attribute_factor(landmark.colour, colours, settings)
        * _attribute_factor(landmark.material, materials, settings)
    )


def _with_answers(
    objects: Iterable[ViewObject], answers: Iterable[QueryAnswer], s: OfflineSettings = DEFAULT
) -> tuple[ViewObject, ...]:
    """The map's objects, with attributes perceived in answers merged onto them (same name, within
    ``attribute_heading`` degrees), and the answers' other objects added."""
    answered = [o for a in answers for o in a.objects]
    out = []
    for o in objects:
        extra = [
            a
            for a in answered
            if a.name == o.name and abs(wrap_deg(a.heading - o.heading)) <= s.attribute_heading and a.attributes
        ]
        if extra and not o.attributes:
            o = o.model_copy(
                update={
                    "attributes": extra[0].attributes,
                    "distance": o.distance if o.distance is not None else extra[0].distance,
                }
            )
        out.append(o)
    known = {(o.name, round(o.heading)) for o in out}
    out.extend(a for a in answered if (a.name, round(a.heading)) not in known)
    return tuple(out)


def sector_of(heading: float) -> int:
    """The one of the 8 sectors of 45° around the agent that ``heading`` (degrees, relative) falls in: 0 from −180° to −135°."""
    return int(((heading + 180.0) % 360.0) // 45.0)


def room_sectors(objects: Iterable[ViewObject]) -> dict[str, set[int]]:
    """The sectors (:func:`sector_of`) in which captions name each room (canonical)."""
    sectors: dict[str, set[int]] = {}
    for o in objects:
        cat = canonical(o.name)
        if cat is not None and is_room(cat):
            sectors.setdefault(cat, set()).add(sector_of(o.heading))
    return sectors


def room_evidence(
    objects: Iterable[ViewObject], room: str | None = None, settings: OfflineSettings = DEFAULT
) -> str | None:
    """The room the agent is in (canonical): the environment's label, the caption rooms, or its furniture."""
    if room:
        return canonical(room) or room.lower()
    objects = tuple(objects)
    sectors = room_sectors(objects)
    best = sorted(((len(v), c) for c, v in sectors.items() if len(v) >= settings.room_sectors), reverse=True)
    if best:
        return best[0][1]
    return _room_from_furniture(objects, settings)


def _room_from_furniture(objects: tuple[ViewObject, ...], s: OfflineSettings) -> str | None:
    """The room at least ``room_objects`` distinct nearby object categories are typical of (0: off)."""
    if s.room_objects <= 0:
        return None
    votes: dict[str, set[str]] = {}
    for o in objects:
        cat = canonical(o.name)
        if cat is None or o.distance is None or o.distance > s.reached:
            continue
        for r in ROOM_OBJECTS.get(cat, ()):
            votes.setdefault(r, set()).add(cat)
    best = sorted(((len(v), r) for r, v in votes.items() if len(v) >= s.room_objects), key=lambda x: (-x[0], x[1]))
    return best[0][1] if best else None


def evidence_of(
    objects: Iterable[ViewObject],
    answers: Iterable[QueryAnswer] = (),
    room: str | None = None,
    settings: OfflineSettings = DEFAULT,
) -> Evidence:
    objs = _with_answers(objects, answers, settings)
    return Evidence(objects=objs, room=room_evidence(objs, room, settings))


def in_room(lm: Landmark, ev: Evidence) -> bool:
    """The agent is in the room ``lm`` names (or a related one)."""
    return _in_room(lm, ev)


def _in_room(lm: Landmark, ev: Evidence) -> bool:
    return ev.room is not None and (ev.room == lm.category or ev.room in RELATED.get(lm.category, ()))


def target_room(parsed: ParsedInstruction) -> Landmark | None:
    """The room the stop target is in, when the instruction says so: a room entered or gone to in
    the stop target's clause or the clause before it (*go to the bathroom and clean the sink*)."""
    target = parsed.stop_target
    if target is None or target.room:
        return None
    at = next((c.index for c in reversed(parsed.clauses) if target in c.landmarks), None)
    if at is None:
        return None
    for c in parsed.clauses[max(0, at - 1) : at + 1]:
        if c.relation == "exit":
            continue
        rooms = [lm for lm in c.targets if lm.room]
        if rooms:
            return rooms[-1]
    return None


def target_reached(lm: Landmark, ev: Evidence, settings: OfflineSettings = DEFAULT) -> float:
    """How surely the agent stands at ``lm`` now: best match among objects within ``reached`` m, or 1 in its room.

    A room word qualifying the landmark (*the bathroom door*) must be seen too — the agent is in
    that room, or the room is named within ``qualifier_heading`` of the object — else the match
    is scaled by ``qualifier_missing``.
    """
    s = settings
    if lm.room:
        return 1.0 if _in_room(lm, ev) else 0.0
    best = 0.0
    for o in ev.objects:
        if o.distance is not None and o.distance <= s.reached:
            m = match(lm, o, s)
            if m > best and lm.qualifiers and not _qualified(lm, o, ev, s):
                m *= s.qualifier_missing
            best = max(best, m)
    return best


def _qualified(lm: Landmark, obj: ViewObject, ev: Evidence, s: OfflineSettings) -> bool:
    for q in lm.qualifiers:
        if ev.room == q:
            return True
        if any(
            canonical(o.name) == q and abs(wrap_deg(o.heading - obj.heading)) <= s.qualifier_heading for o in ev.objects
        ):
            return True
    return False


def _clause_end(
    clause: Clause, ev: Evidence, turn: float | None, entered_room: str | None, s: OfflineSettings
) -> str | None:
    """What ends ``clause`` here: ``turn``, ``exit``, ``room`` (in the room it goes to), ``object``
    (an object it goes to within reach), or None."""
    if clause.direction and not clause.motion and turn is not None:
        want = DIRECTION_HEADINGS[clause.direction]
        if abs(wrap_deg(turn - want)) <= s.turn_match:
            return "turn"
    left = clause.left_room
    if left is not None and entered_room is not None:
        goes_to = [lm for lm in clause.landmarks if lm.room and lm is not left]
        if not _in_room(left, ev) or any(_in_room(lm, ev) for lm in goes_to):
            return "exit"
    if clause.relation in ("enter", "at", "towards") and clause.motion:
        for lm in clause.targets:
            if target_reached(lm, ev, s) >= s.match_plausible:
                return "room" if lm.room else "object"
    return None


def _clause_done(
    clause: Clause, ev: Evidence, turn: float | None, entered_room: str | None, s: OfflineSettings
) -> bool:
    return _clause_end(clause, ev, turn, entered_room, s) is not None


def _arrives(why: str | None, ptr: int, final: int) -> bool:
    """The clause at ``ptr`` ends with the move that leaves here rather than here: it was ended by an
    object it goes to, seen within reach, and a clause that moves comes after it (see module doc)."""
    return why == "object" and ptr < final


@dataclass(frozen=True, slots=True)
class Progress:
    """Where the agent is in the instruction."""

    clause: int
    """Index of the current clause; ``len(clauses)`` once every clause is spent."""
    spent: float
    """Moves spent in the current clause."""
    moves: int
    n_clauses: int
    final_index: int
    """Index of the last clause that needs moving (the stop clause follows it)."""

    @property
    def exhausted(self) -> bool:
        return self.clause >= self.n_clauses

    @property
    def in_final(self) -> bool:
        """In the stop clause, or past the last clause that needs moving."""
        return self.clause > self.final_index


def _skip_zero(clauses: Sequence[Clause], p: int) -> int:
    """The first clause from ``p`` on that takes moves or stops."""
    while p < len(clauses) and clauses[p].budget <= 0 and not clauses[p].stop:
        p += 1
    return p


def _spend(clauses: Sequence[Clause], ptr: int, spent: float, remaining: float) -> tuple[int, float]:
    """Spend ``remaining`` of a move on the clauses from ``ptr`` (the stop clause takes none)."""
    while remaining > 1e-9 and ptr < len(clauses):
        c = clauses[ptr]
        if c.budget <= 0:
            break  # the stop clause: stay in it
        take = min(remaining, c.budget - spent)
        spent += take
        remaining -= take
        if spent >= c.budget - 1e-9:
            ptr, spent = _skip_zero(clauses, ptr + 1), 0.0
    return ptr, spent


def track_progress(
    parsed: ParsedInstruction,
    trajectory: Sequence[StepSummary],
    step: int,
    current: Evidence,
    settings: OfflineSettings = DEFAULT,
) -> Progress:
    """The current clause after ``step`` moves (see module doc)."""
    s = settings
    clauses = parsed.clauses
    n = len(clauses)
    final = max((c.index for c in clauses if c.budget > 0), default=-1)
    ptr, spent = _skip_zero(clauses, 0), 0.0
    past = sorted((x for x in trajectory if x.step < step), key=lambda x: x.step)
    first_room: str | None = None
    for i, summary in enumerate(past):
        ev = evidence_of(summary.objects, (), summary.room, s)
        first_room = first_room or ev.room
        why = _clause_end(clauses[ptr], ev, None, first_room, s) if ptr < n and (i or not clauses[ptr].motion) else None
        if _arrives(why, ptr, final):
            ptr, spent = _skip_zero(clauses, ptr + 1), 0.0  # the move from here arrives at it
            if ptr >= n:
                break
            continue
        if why is not None:
            ptr, spent = _skip_zero(clauses, ptr + 1), 0.0
        remaining = 1.0  # the move leaving this waypoint
        if ptr < n and _clause_done(clauses[ptr], ev, summary.turn, first_room, s):
            ptr, spent = _skip_zero(clauses, ptr + 1), 0.0
            remaining = 1.0 - s.turn_share  # the turn took part of this move; the rest walks on
        ptr, spent = _spend(clauses, ptr, spent, remaining)
        if ptr >= n:
            break
    started = bool(past) or not (ptr < n and clauses[ptr].motion)
    why = _clause_end(clauses[ptr], current, None, first_room or current.room, s) if started and ptr < n else None
    if why is not None and not _arrives(why, ptr, final):
        ptr, spent = _skip_zero(clauses, ptr + 1), 0.0
    return Progress(clause=ptr, spent=spent, moves=step, n_clauses=n, final_index=final)


def direction_fit(heading: float, direction: str | None, settings: OfflineSettings = DEFAULT) -> float:
    """How well a relative heading (degrees) fits a direction cue, in [0, 1] (1 = exactly that way)."""
    if direction is None:
        return 0.5
    want = DIRECTION_HEADINGS[direction]
    diff = abs(wrap_deg(heading - want))
    narrow = direction in ("straight", "slight left", "slight right")
    width = settings.fit_width_narrow if narrow else settings.fit_width
    return math.exp(-((diff / width) ** 2))


def room_match(lm: Landmark, obj: ViewObject, settings: OfflineSettings = DEFAULT) -> float:
    """How well a room noun of the map (a caption's *kitchen*) names the room ``lm``."""
    cat = canonical(obj.name)
    if cat == lm.category:
        return 1.0
    return settings.match_related if cat in RELATED.get(lm.category, ()) else 0.0


def landmark_in_direction(
    lm: Landmark, heading: float, objects: Iterable[ViewObject], settings: OfflineSettings = DEFAULT
) -> float:
    """Best match of ``lm`` among objects seen within ``landmark_width`` degrees of ``heading``,
    weighted by closeness in angle (and a little more for a near one)."""
    s = settings
    best = 0.0
    for o in objects:
        diff = abs(wrap_deg(o.heading - heading))
        if diff > s.landmark_width:
            continue
        m = room_match(lm, o, s) if lm.room else match(lm, o, s)
        if m <= 0:
            continue
        closeness = 1.0 - s.landmark_edge * diff / s.landmark_width
        if o.distance is not None and o.distance <= s.landmark_near:
            closeness *= s.landmark_near_gain
        best = max(best, min(1.0, m * closeness))
    return best
