"""The offline decision agent (eq. 13) and its NavGPT-/MapGPT-style variants.

A decision is two questions, asked in this order: :func:`should_stop` (stop here, or make a last
step next to the target) and, if not, :func:`rank_candidates` (which candidate to move to). The
knobs are fields of :class:`~.settings.OfflineSettings`.

**Stop** (never at step 0 unless the instruction is empty). For an object search
(:attr:`~.situation.Situation.search`):

1. the target is in sight (:func:`~.search.sightings`) and the agent is in the goal's room, after
   ``search_early_moves`` moves; or not known to be in another room, after ``search_min_moves``;
   or wherever it is, once it has run as long as a route runs before it stops anyway (the expected
   moves plus ``overrun``; ``search_room_confirm`` a fixed count instead) — and, in every case,
   after ``min_fraction`` of the expected moves (:func:`expected_moves`), as for a route
   (``search_min_length``; on REVERIE train, 308 of 335 searches stopped by a sighting one to three
   moves from the start failed);
2. ``search_budget`` moves have been made, or the step cap is one move away.

For a route:

0. the stop target has attributes and an object with all of them (perceived) is within
   ``reached`` metres, once the agent is within a clause of the end or half-way through the
   expected moves — unless a neighbour is at least ``approach_gain`` m nearer that object, which
   the agent then steps to first (*stop next to the red chair* means the nearest spot);
1. the agent is in the last clause that moves, or past it, after ``min_fraction`` of the expected
   moves — and, when the route ends at the top (bottom) of the stairs, no neighbour climbs
   (descends) any more, else the agent steps on to the one most ahead — and the stop target is
   reached — an object matching it at least ``match_plausible``
   within ``reached`` metres, or the agent in the target room — and, when the instruction puts the
   target in a room (*go to the bathroom and clean the sink*), the agent in that room — when the
   environment names the room the agent is in; a room read from captions does not hold the stop
   back (``caption_room_veto``);
2. every clause is spent and no candidate is promising (best value below ``promising``; 0 by
   default, i.e. off), after ``min_fraction`` of the expected moves;
3. the route has run long: ``moves ≥ expected_moves + overrun`` (:func:`expected_moves`), or the
   step cap is one move away.

Neither a route nor a search stops fewer than ``stop_min_hops`` (4) edges from the start, counted
over the edges observed (``DecideInput.start_hops``), unless the step cap is one move away or a
route's target is confirmed with all its attributes (rule 0, which reads no length either): it walks
on instead. No R2R or REVERIE path is shorter than 4 edges but a handful (3 edges: R2R train 8 of
4,675, REVERIE v2 train 15 of 4,071). On R2R train (3 seeds), the routes stopped by a rule one or two
observed edges from the start succeeded 26 times in 273, three edges out 185 in 548, four out 286
in 534; REVERIE v2 searches that stopped at a sighting three edges out 127 in 461, four out 346 in 580
(evals/README, "After the fourth look: a stop at least three edges from the start" and "After the
fifth look: no stop nearer the start than the shortest path").

**Move**: each candidate gets a ranking value.

* An adjacent candidate discovered at this waypoint (its search-tree parent is not a waypoint of
  the history): its ``semantic_value`` — this step's V_sem — plus ``score_weight · score``.
* An adjacent candidate first seen from an earlier waypoint, or any adjacent candidate without a
  value (the NavGPT style sends bare neighbours): re-valued in the current context with
  :func:`~.semantic_value.waypoint_value` (its heading and elevation from here; a value from an
  earlier waypoint is stale), plus ``score_weight · score``, minus ``stale`` if it was seen (and
  passed over) before.
* A distant candidate (reached back along known edges; MapGPT style and w/o BD-MCTS offer these
  too): its ``semantic_value`` minus ``backtrack + backtrack_per_metre · distance`` (+ the score
  term); with no value, ``score − backtrack``, else ``unvalued − backtrack``. A route pays
  ``backtrack``, an object search the smaller ``search_backtrack``: jumping back abandons a route
  (measured on R2R train: 661 jumps in 6,285 moves at 0.1, SR 17.5 % in the episodes that jumped),
  while a search goes back to the branches it has not looked into — and so does a route that has
  lost its way: one with no neighbour in view that it has not stood on (``lost_below`` None, the
  default; a number makes a route lost when its best neighbour is worth less than that).
* A candidate the agent has already stood on loses ``revisit``.
* No walk steps to a candidate more than ``step_max_hops`` (6) observed edges from the start
  (``DecisionCandidate.start_hops``) while another is within: the longest R2R or REVERIE path but a
  handful, as ``stop_min_hops`` is the shortest (REVERIE v2 train: 51 of 4,071 paths have 7 edges or
  more; the nearest viewpoint that sees the target is within 6 of the start in 996 of 1,000
  episodes; R2R train paths have at most 6).

The BD-MCTS score thus orders what the tree offers, but the decision re-reads the neighbours in
the current context, as the paper's decision agent reads S_t: measured on R2R (train), ranking by
the score alone (it dilutes a leaf's own value among its ancestors') picked worse than this.
Ties: within ``margin`` of the best value an adjacent candidate beats a distant one, then the
higher ``semantic_value``, then the shorter distance, then the label.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

from langchain_core.runnables import RunnableConfig

from profocus_graph.contracts import CallRecord, DecideInput, Decision, DecisionCandidate
from profocus_graph.roles.base import Role
from profocus_graph.roles.offline.grounding import in_room, match, target_reached, target_room
from profocus_graph.roles.offline.instructions import ParsedInstruction
from profocus_graph.roles.offline.search import in_goal_room, sightings
from profocus_graph.roles.offline.semantic_value import waypoint_value
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.situation import Situation, current_room, situation

__all__ = ["OfflineDecider", "decide", "should_stop", "rank_candidates", "expected_moves", "STYLES"]

STYLES = ("profocus", "navgpt", "mapgpt")


def expected_moves(raw: float, settings: OfflineSettings = DEFAULT) -> float:
    """The route length to expect, in moves: the clause budgets' sum shrunk towards ``length_prior``.

    Clause budgets read the instruction's own length; people describe short and long routes with
    instructions of every length, so the estimate is pulled towards a prior route length.
    ``length_prior=None`` keeps the raw sum. Never below ``length_floor``.
    """
    s = settings
    est = raw if s.length_prior is None else s.length_prior + s.length_shrink * (raw - s.length_prior)
    return max(s.length_floor, est)


def _approach(target, sit: Situation, candidates: Sequence[DecisionCandidate]) -> DecisionCandidate | None:
    """An adjacent candidate at least ``approach_gain`` metres nearer the confirmed target object, if
    any (the distance after the move by the law of cosines from both headings and distances)."""
    s = sit.settings
    objs = [
        o
        for o in sit.evidence.objects
        if o.distance is not None and o.distance <= s.reached and match(target, o, s) >= s.match_confirmed
    ]
    if not objs:
        return None
    o = min(objs, key=lambda x: x.distance)
    best, best_d = None, o.distance - s.approach_gain
    for c in candidates:
        if not c.adjacent or c.heading is None:
            continue
        dh = math.radians(c.heading - o.heading)
        d = math.sqrt(max(0.0, o.distance**2 + c.distance**2 - 2 * o.distance * c.distance * math.cos(dh)))
        if d < best_d:
            best, best_d = c, d
    return best


def _far_enough(inp: DecideInput, settings: OfflineSettings) -> bool:
    """At least ``stop_min_hops`` observed edges from the start (or the count is not known)."""
    least = settings.stop_min_hops
    return not least or inp.start_hops is None or inp.start_hops >= least


def _search_stop(inp: DecideInput, sit: Situation) -> Decision | None:
    s = sit.settings
    seen = sightings(sit)
    expected = expected_moves(sit.parsed.expected_moves, s)
    long_enough = not s.search_min_length or inp.step >= s.min_fraction * expected
    late = expected + s.overrun if s.search_room_confirm is None else s.search_room_confirm
    far = _far_enough(inp, s)
    if seen and long_enough and far and inp.step >= s.search_early_moves:
        m, o = seen[0]
        room = in_goal_room(sit)
        # early, only in the goal's room; then anywhere but another room; late, anywhere
        if room or (room is None and inp.step >= s.search_min_moves) or inp.step >= late:
            where = f" in the {sit.evidence.room}" if sit.evidence.room else ""
            return Decision(action="stop", reason=f"the {o.name} is in sight{where} (match {m:.2f})")
    if (inp.step >= s.search_budget and far) or inp.step >= inp.max_steps - 1:
        return Decision(action="stop", reason=f"{inp.step} moves made searching; the target was not found")
    return None


def _stairs_goal(parsed: ParsedInstruction) -> str | None:
    """``up`` / ``down`` when the route ends on stairs (*walk up the stairs and stop at the top*)."""
    target = parsed.stop_target
    if parsed.empty or (target is not None and target.category != "stairs"):
        return None
    vertical = next((c.vertical for c in reversed(parsed.clauses) if c.vertical), None)
    end = parsed.clauses[-1].text
    if re.search(r"\btop\b", end) or (vertical == "up" and not re.search(r"\bbottom\b", end)):
        return "up"
    return "down" if vertical == "down" else None


def _stairs_left(sit: Situation, candidates: Sequence[DecisionCandidate]) -> DecisionCandidate | None:
    """The neighbour most ahead that still climbs (descends) when the route ends at the top (bottom)
    of the stairs: the stairs are not done while one goes on."""
    want, climb = _stairs_goal(sit.parsed), sit.settings.climb
    if want is None:
        return None
    on = [
        c
        for c in candidates
        if c.adjacent
        and c.heading is not None
        and c.elevation is not None
        and (c.elevation > climb if want == "up" else c.elevation < -climb)
    ]
    return min(on, key=lambda c: (abs(c.heading), c.label)) if on else None


def _route_stop(inp: DecideInput, sit: Situation, best: float) -> Decision | None:
    s, parsed, ev, progress = sit.settings, sit.parsed, sit.evidence, sit.progress
    target = parsed.stop_target
    expected = expected_moves(parsed.expected_moves, s)
    near_end = progress.clause >= progress.final_index - 1 or inp.step >= expected / 2
    if target is not None and target.attributes and near_end and target_reached(target, ev, s) >= s.match_confirmed:
        closer = _approach(target, sit, inp.candidates)
        if closer is not None:
            reason = f"the {target.text} is close; {closer.label} is closer to it"
            return Decision(action="move", waypoint=closer.label, reason=reason)
        return Decision(action="stop", reason=f"the {target.text} is here, attributes confirmed")
    far = _far_enough(inp, s)  # else too near the start for the end of a route
    if progress.in_final or progress.exhausted:
        more = _stairs_left(sit, inp.candidates) if inp.step < expected + s.overrun else None
        if more is not None:
            return Decision(action="move", waypoint=more.label, reason=f"the stairs go on {_stairs_goal(sit.parsed)}")
        if target is None and far and inp.step >= s.min_fraction * expected:
            return Decision(action="stop", reason="the last clause is reached and it names no landmark")
        reached = target_reached(target, ev, s) if target is not None else 0.0
        room = target_room(parsed)
        told = current_room(inp.room, inp.trajectory, inp.step) is not None or s.caption_room_veto
        if room is not None and told and not in_room(room, ev):
            reached = 0.0  # the right object in the wrong room (as the environment names rooms)
        if reached >= s.match_plausible and far and inp.step >= s.min_fraction * expected:
            return Decision(action="stop", reason=f"the {target.text} is here (match {reached:.2f})")
    if progress.exhausted and best < s.promising and far and inp.step >= s.min_fraction * expected:
        return Decision(action="stop", reason="every clause is done and no candidate is promising")
    if (inp.step >= expected + s.overrun and far) or inp.step >= inp.max_steps - 1:
        return Decision(action="stop", reason=f"{inp.step} moves made, {expected:.1f} expected")
    return None


def should_stop(inp: DecideInput, sit: Situation, ranked: Sequence[tuple[float, DecisionCandidate]]) -> Decision | None:
    """Stop (or a last step next to the target) for ``inp``, or None to move on (see module doc)."""
    if sit.parsed.empty:
        return Decision(action="stop", reason="the instruction is empty")
    if not inp.candidates:
        return Decision(action="stop", reason="no candidate to move to")
    if inp.step == 0:
        return None
    if sit.search:
        return _search_stop(inp, sit)
    sem = [c.semantic_value if c.semantic_value is not None else v for v, c in ranked]
    return _route_stop(inp, sit, max(sem, default=0.0))


def _stood_on(inp: DecideInput) -> tuple[set[str], set[str]]:
    """The waypoints the agent stood on before this step, and their labels."""
    past = [x for x in inp.trajectory if x.step < inp.step]
    return {x.waypoint for x in past}, {x.label for x in past}


def _rank_value(
    c: DecisionCandidate,
    inp: DecideInput,
    sit: Situation,
    style: str,
    back: float,
    visited: set[str],
    past_labels: set[str],
) -> float:
    s = sit.settings
    bonus = s.score_weight * c.score if c.score is not None and style == "profocus" else 0.0
    seen_before = len(c.path) >= 2 and c.path[-2] in past_labels
    if c.adjacent and c.semantic_value is not None and len(c.path) >= 2 and not seen_before:
        v = c.semantic_value + bonus  # discovered here: its value is this step's
    elif c.adjacent and c.heading is not None:
        # re-read in the current context; a neighbour first seen from an earlier waypoint was
        # passed over then, so it pays ``stale``
        v, _ = waypoint_value(sit, heading=c.heading, elevation=c.elevation or 0.0, step=inp.step)
        v += bonus - (s.stale if seen_before else 0.0)
    elif c.semantic_value is not None:
        v = c.semantic_value - back - s.backtrack_per_metre * c.distance + bonus
    elif c.score is not None:
        v = c.score - back
    else:
        v = s.unvalued - back
    return v - (s.revisit if c.waypoint in visited else 0.0)


def rank_candidates(inp: DecideInput, sit: Situation, style: str = "profocus") -> list[tuple[float, DecisionCandidate]]:
    """Every candidate with its ranking value, best first (see module doc; ties by label)."""
    s = sit.settings
    visited, labels = _stood_on(inp)
    # a neighbour in view is valued here and never pays the jump price: value it once
    near = {
        i: _rank_value(c, inp, sit, style, 0.0, visited, labels)
        for i, c in enumerate(inp.candidates)
        if c.adjacent and c.heading is not None
    }
    if s.lost_below is None:  # lost only with no neighbour in view left to stand on
        lost = all(inp.candidates[i].waypoint in visited for i in near)
    else:
        lost = max(near.values(), default=-math.inf) < s.lost_below
    back = s.search_backtrack if sit.search or lost else s.backtrack
    ranked = [
        (near[i] if i in near else _rank_value(c, inp, sit, style, back, visited, labels), c)
        for i, c in enumerate(inp.candidates)
    ]
    return sorted(ranked, key=lambda vc: (-vc[0], vc[1].label))


def _within_reach(
    ranked: Sequence[tuple[float, DecisionCandidate]], sit: Situation
) -> Sequence[tuple[float, DecisionCandidate]]:
    """The candidates within ``step_max_hops`` observed edges of the start, when there are any (a
    candidate whose count is not given is within); else all of them."""
    most = sit.settings.step_max_hops
    if not most:
        return ranked
    within = [(v, c) for v, c in ranked if c.start_hops is None or c.start_hops <= most]
    return within or ranked


def _choose(ranked: Sequence[tuple[float, DecisionCandidate]], margin: float) -> tuple[float, DecisionCandidate]:
    """The pick among the candidates within ``margin`` of the best (see module doc for the ties)."""
    best = ranked[0][0]
    near = [(v, c) for v, c in ranked if v >= best - margin]
    near.sort(
        key=lambda vc: (
            not vc[1].adjacent,
            -(vc[1].semantic_value if vc[1].semantic_value is not None else vc[0]),
            vc[1].distance,
            vc[1].label,
        )
    )
    return near[0]


def decide(inp: DecideInput, *, style: str = "profocus", settings: OfflineSettings = DEFAULT) -> Decision:
    """The decision for ``inp`` (see module doc)."""
    sit = situation(
        inp.instruction, inp.objects, inp.answers, inp.trajectory, inp.step, room=inp.room, settings=settings
    )
    ranked = rank_candidates(inp, sit, style) if inp.candidates and not sit.parsed.empty else []
    stop = should_stop(inp, sit, ranked)
    if stop is not None:
        return stop
    value, choice = _choose(_within_reach(ranked, sit), settings.margin)
    progress = sit.progress
    where = (
        "searching" if sit.search else f"clause {min(progress.clause, progress.n_clauses - 1) + 1}/{progress.n_clauses}"
    )
    return Decision(action="move", waypoint=choice.label, reason=f"{choice.label}: value {value:.3f}, {where}")


class OfflineDecider(Role[DecideInput, Decision]):
    """Deterministic focused decision (see module doc); ``style`` picks the variant's ranking."""

    role = "decider"
    call_name = "decide"

    def __init__(self, *, style: str = "profocus", settings: OfflineSettings = DEFAULT) -> None:
        if style not in STYLES:
            raise ValueError(f"OfflineDecider: style must be profocus, navgpt or mapgpt, got {style!r}")
        self.style, self.settings = style, settings

    async def acall(self, input: DecideInput, config: RunnableConfig | None = None) -> tuple[Decision, CallRecord]:
        d = decide(input, style=self.style, settings=self.settings)
        return d, CallRecord(role=self.role, call=self.call_name, model="offline")
