"""The semantic value of a direction (eq. 7, offline): how well going that way follows the instruction.

:func:`waypoint_value` scores a waypoint at relative ``heading`` (degrees) and ``elevation``. For an
object search (a REVERIE-style goal, :attr:`~.situation.Situation.search`) it is :func:`~.search.search_value`;
for a route it starts from ``0.5`` (neutral) and moves up or down by these terms (the ``w_*`` and
angle fields of :class:`~.settings.OfflineSettings`), then clips to ``[value_floor, value_ceiling]``:

==========================  =====================================================================
term                        amount
==========================  =====================================================================
direction cue               ``w_turn · (fit − 0.5)`` for the current clause's turn cue (*turn
                            left*: fit 1 at −90°, Gaussian of width ``fit_width``), ``w_side``
                            for a landmark's side (*the door on your left*), ``w_ahead`` for the
                            implicit "keep going" of a motion clause without a cue (0 at step 0,
                            where the agent's heading is arbitrary) — at step 0, when the
                            instruction opens with the way the agent faces (*Facing the sink, go
                            left*; :class:`~.instructions.Anchor`) and that landmark is in view,
                            every cue is read from the way it sets, as after a first move
landmarks of the clause     ``+w_landmark · m`` with ``m`` the best match of a landmark of the
                            current clause seen within ``landmark_width`` of the heading
                            (attributes included, see :func:`~.grounding.match`); the next
                            clause's landmarks count half
stop target                 ``+w_stop · m`` once the agent is in the last clause that moves
exit / doors                leaving a room: ``+w_door`` towards a door, ``−w_door`` towards the
                            caption nouns of the room it leaves (the clause's first room; the
                            rooms after it, where it goes, count as landmarks)
stairs                      *go up/down the stairs*: ``±w_stairs`` for a waypoint climbing /
                            descending (|elevation| > ``climb``) the right / wrong way, and
                            ``+w_stairs_seen`` towards stairs seen above / below the horizon
                            that way; no stairs in the clause: ``−w_stairs/2`` for a steep
                            waypoint (|elevation| > ``steep``)
going back                  ``−w_back`` for a waypoint behind (|heading| > ``behind``) after
                            step 0, unless the clause says *turn around*
progress                    every term but "going back" is scaled by ``exhausted_scale`` once
                            every clause is spent (the instruction has nothing left to say)
==========================  =====================================================================
"""

from __future__ import annotations

from collections.abc import Sequence

from profocus_graph.contracts import ViewObject
from profocus_graph.perception.geometry import wrap_deg
from profocus_graph.roles.offline.grounding import Progress, direction_fit, landmark_in_direction, match
from profocus_graph.roles.offline.instructions import Clause, ParsedInstruction
from profocus_graph.roles.offline.search import search_value
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.situation import Situation
from profocus_graph.roles.offline.vocabulary import canonical

__all__ = ["waypoint_value", "route_value", "active_direction", "facing_frame"]

_STAIRS = ("stairs", "railing", "banister")


def active_direction(clause: Clause | None, step: int, settings: OfflineSettings = DEFAULT) -> tuple[str | None, float]:
    """The direction cue in force and its weight."""
    s = settings
    if clause is None:
        return ("straight", s.w_ahead * 0.5) if step > 0 else (None, 0.0)
    if clause.direction and clause.direction != "straight":
        return clause.direction, s.w_turn
    if clause.side:
        return clause.side, s.w_side
    if clause.direction == "straight":
        return "straight", s.w_turn * s.straight_turn_share if step > 0 else s.w_ahead
    if step == 0:
        return None, 0.0
    return "straight", s.w_ahead


def facing_frame(
    parsed: ParsedInstruction, objects: Sequence[ViewObject], settings: OfflineSettings = DEFAULT
) -> float | None:
    """The heading (degrees, relative) the instruction's opening says is *forward*, or None.

    The opening's landmark (:class:`~.instructions.Anchor`) must be in view, matched at least
    ``match_plausible``; among several, the best match, then the one nearest the way the agent
    looks (R2R's start heading carries a little: the reference's first move is within 30° ahead
    in 25 % of train episodes, against 20 % of candidates)."""
    a = parsed.anchor
    if a is None:
        return None
    seen = [(match(a.landmark, o, settings), o) for o in objects]
    seen = [(m, o) for m, o in seen if m >= settings.match_plausible]
    if not seen:
        return None
    _, o = min(seen, key=lambda mo: (-mo[0], abs(wrap_deg(mo[1].heading)), mo[1].name))
    return wrap_deg(o.heading + a.forward)


def _near(objects: Sequence[ViewObject], heading: float, width: float, names: Sequence[str]) -> list[ViewObject]:
    return [o for o in objects if canonical(o.name) in names and abs(wrap_deg(o.heading - heading)) <= width]


def _landmark_terms(
    current: Clause | None, nxt: Clause | None, heading: float, objects: Sequence[ViewObject], s: OfflineSettings
) -> tuple[float, list[str]]:
    v, reasons = 0.0, []
    if current is not None:
        for lm in current.landmarks:
            if lm is current.left_room:
                continue
            m = landmark_in_direction(lm, heading, objects, s)
            if m > 0:
                v += s.w_landmark * m
                reasons.append(f"{lm.text} {m:.2f}")
    if nxt is not None:
        for lm in nxt.landmarks:
            m = landmark_in_direction(lm, heading, objects, s)
            if m > 0:
                v += 0.5 * s.w_landmark * m
                reasons.append(f"next: {lm.text} {m:.2f}")
    return v, reasons


def _exit_terms(
    current: Clause, heading: float, objects: Sequence[ViewObject], s: OfflineSettings
) -> tuple[float, list[str]]:
    if not (current.relation == "exit" or any(lm.category == "door" for lm in current.landmarks)):
        return 0.0, []
    v, reasons = 0.0, []
    if _near(objects, heading, s.door_width, ("door", "arch")):
        v += s.w_door
        reasons.append("door that way")
    left = current.left_room
    if left is not None and _near(objects, heading, s.room_width, (left.category,)):
        v -= s.w_door
        reasons.append("back into the room it leaves")
    return v, reasons


def _stairs_terms(
    current: Clause | None, heading: float, elevation: float, objects: Sequence[ViewObject], s: OfflineSettings
) -> tuple[float, list[str]]:
    if current is not None and current.vertical:
        up = current.vertical == "up"
        climbing = elevation > s.climb if up else elevation < -s.climb
        wrong = elevation < -s.climb if up else elevation > s.climb
        v = s.w_stairs if climbing else -s.w_stairs if wrong else 0.0
        seen = [
            o
            for o in _near(objects, heading, s.landmark_width, _STAIRS)
            if (o.elevation > s.climb if up else o.elevation < -s.climb)
        ]
        if seen:
            v += s.w_stairs_seen
        return v, [f"stairs {current.vertical}" + (" seen that way" if seen else "")]
    takes_stairs = current is not None and any(lm.category == "stairs" for lm in current.landmarks)
    if abs(elevation) > s.steep and not takes_stairs:
        return -s.w_stairs / 2, ["steep"]
    return 0.0, []


def route_value(
    parsed: ParsedInstruction,
    progress: Progress,
    *,
    heading: float,
    elevation: float,
    objects: Sequence[ViewObject],
    step: int,
    settings: OfflineSettings = DEFAULT,
) -> tuple[float, str]:
    """``(V_sem, reason)`` of a waypoint for a route instruction (see module doc)."""
    s = settings
    clauses = parsed.clauses
    current = clauses[progress.clause] if not progress.exhausted else None
    nxt = clauses[progress.clause + 1] if progress.clause + 1 < len(clauses) else None
    v, reasons = 0.0, []
    frame = facing_frame(parsed, objects, s) if step == 0 else None
    # with the way the agent faces known, the first move reads its cues as any later one does
    direction, w = active_direction(current, step if frame is None else 1, s)
    if direction is not None and w > 0:
        fit = direction_fit(heading if frame is None else wrap_deg(heading - frame), direction, s)
        v += w * (fit - 0.5)
        reasons.append(f"{direction} fit {fit:.2f}" + ("" if frame is None else f" facing {frame:.0f}"))
    for dv, why in (
        _landmark_terms(current, nxt, heading, objects, s),
        _exit_terms(current, heading, objects, s) if current is not None else (0.0, []),
        _stairs_terms(current, heading, elevation, objects, s),
    ):
        v += dv
        reasons += why
    target = parsed.stop_target
    if target is not None and (progress.clause >= progress.final_index or progress.exhausted):
        m = landmark_in_direction(target, heading, objects, s)
        if m > 0:
            v += s.w_stop * m
            reasons.append(f"stop target {target.text} {m:.2f}")
    if progress.exhausted:
        v *= s.exhausted_scale
    if step > 0 and abs(heading) > s.behind and direction != "around":
        v -= s.w_back
        reasons.append("behind")
    value = min(s.value_ceiling, max(s.value_floor, 0.5 + v))
    return round(value, 4), "; ".join(reasons) or "nothing to go by"


def waypoint_value(situation: Situation, *, heading: float, elevation: float, step: int) -> tuple[float, str]:
    """``(V_sem, reason)`` for one waypoint in a :class:`~.situation.Situation`: search or route."""
    if situation.search:
        return search_value(situation, heading=heading, elevation=elevation, step=step)
    return route_value(
        situation.parsed,
        situation.progress,
        heading=heading,
        elevation=elevation,
        objects=situation.evidence.objects,
        step=step,
        settings=situation.settings,
    )
