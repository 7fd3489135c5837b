"""Every tuning knob of the offline roles, in one frozen, documented settings object.

The offline roles are logic plus these numbers. Each field says what it does where it is declared;
:data:`DEFAULT` is the tuned default every role uses unless given another :class:`OfflineSettings`
(``offline_roles(settings=...)`` or ``offline_roles(margin=0.1)``). Defaults were chosen on the
**training** splits only — R2R train and REVERIE v2 train, stable samples — by
``evals/tune_offline.py``; the validation splits are the held-out report.

Groups: how landmarks match (``match_*``), how far the route goes (``budget_*``, ``length_*``),
how progress through the clauses is read (``turn_match``, ``reached`` …), the semantic value of a
direction (``w_*`` and the angles after them), the object search of REVERIE-style instructions
(``search_*``), the decision (``margin`` … ``stale``), the visual queries (``focus_*``) and the
scanner and perceivers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

__all__ = ["OfflineSettings", "DEFAULT"]


@dataclass(frozen=True, slots=True, kw_only=True)
class OfflineSettings:
    """The offline roles' knobs (see module doc). Frozen and hashable; change with :meth:`with_`."""

    # --- landmark matching (grounding.match, goal.name_match)
    match_related: float = 0.5
    """Match of an object of a related category (*armchair* for *chair*)."""
    match_wrong_attribute: float = 0.15
    """Factor when the object is known to have another value of a named attribute (a red chair for *the blue chair*)."""
    match_unknown_attribute: float = 0.6
    """Factor when a named attribute of the object is not known yet."""
    match_same_category: float = 0.9
    """:func:`~.goal.name_match` of a name of the target's canonical category but another head word (*couch* / ``sofa``)."""
    match_modifier_miss: float = 0.8
    """:func:`~.goal.name_match` of the target's head word whose modifiers all miss (*dining chair* / ``office chair``)."""
    match_confirmed: float = 0.99
    """A match at least this good has the category and every named attribute perceived."""
    match_plausible: float = 0.6
    """A match at least this good is the category, its attributes not contradicted (or one unknown)."""
    attribute_heading: float = 15.0
    """Degrees within which an answer's object lends its attributes to a map object of the same name."""
    qualifier_heading: float = 45.0
    """Degrees within which a room noun qualifies an object (*the bathroom door*)."""
    qualifier_missing: float = 0.5
    """Factor on a match whose qualifying room is nowhere near."""

    # --- route length (instructions.clause_budget, decider.expected_moves)
    budget_turn: float = 0.5
    """Moves of a turn-only clause (its turn applies to the next move)."""
    budget_idle: float = 0.3
    """Moves of a clause with neither motion nor turn."""
    budget_motion: float = 1.0
    """Moves of a motion clause."""
    budget_past: float = 0.5
    """Moves of a *walk past …* clause."""
    budget_length: float = 1.0
    """Extra moves for a hallway or a *down / along / the end of* clause."""
    budget_stairs: float = 2.0
    """Extra moves for stairs."""
    budget_stop_cap: float = 1.0
    """A motion clause that also stops takes at most this many moves (and half a move less)."""
    length_prior: float | None = 6.0
    """Prior route length in moves the clause budgets are shrunk towards (None: the raw sum)."""
    length_shrink: float = 0.4
    """Weight of the raw clause-budget sum against :attr:`length_prior`."""
    length_floor: float = 2.0
    """Never expect fewer moves than this."""
    facing_frame: bool = True
    """An opening that says which way the agent faces (*Facing the sink, go left*; *Walk away from
    the bed and …*) is read as the frame of the first move's directions (:class:`~.instructions.Anchor`);
    False: as a clause (a landmark walked away from is not one to go to either way)."""

    # --- progress through the clauses (grounding.track_progress)
    turn_match: float = 50.0
    """A turn clause is done by a move turning its way within this many degrees."""
    reached: float = 2.5
    """Metres within which a landmark counts as reached (R2R success is 3 m)."""
    room_sectors: int = 3
    """Caption room nouns in at least this many of the 8 sectors around the agent name its room."""
    room_objects: int = 2
    """Objects typical of one room (a toilet and a bathtub) seen within ``reached`` m name the room,
    when captions do not."""
    turn_share: float = 0.5
    """Share of a move a done turn clause takes; the rest walks on in the next clause."""

    # --- semantic value of a direction (semantic_value.waypoint_value)
    w_turn: float = 0.7
    """Weight of the current clause's turn cue (``fit − 0.5``)."""
    w_side: float = 0.3
    """Weight of a landmark's side (*the door on your left*)."""
    w_ahead: float = 0.35
    """Weight of the implicit "keep going" of a motion clause without a cue."""
    w_landmark: float = 0.3
    """Weight of a landmark of the current clause seen that way (the next clause's count half)."""
    w_stop: float = 0.25
    """Weight of the stop target seen that way once in the last clause that moves."""
    w_door: float = 0.12
    """Towards a door when leaving a room (and against the room's own nouns)."""
    w_stairs: float = 0.25
    """Towards a waypoint climbing / descending the way the clause says."""
    w_stairs_seen: float = 0.15
    """Towards stairs seen above (*up*) or below (*down*) the horizon when the clause takes stairs."""
    w_back: float = 0.12
    """Against a waypoint behind the agent after step 0, unless the clause turns around."""
    straight_turn_share: float = 0.7
    """An explicit *go straight* weighs this share of :attr:`w_turn` after step 0."""
    exhausted_scale: float = 0.6
    """Every term but "going back" is scaled by this once every clause is spent."""
    fit_width: float = 50.0
    """Gaussian width (degrees) of a left/right/around cue."""
    fit_width_narrow: float = 35.0
    """Gaussian width (degrees) of a straight / slight cue."""
    landmark_width: float = 40.0
    """Degrees either side of a direction within which a landmark is "that way"."""
    landmark_near: float = 4.0
    """A landmark within this many metres counts ``landmark_near_gain`` more."""
    landmark_near_gain: float = 1.1
    """Factor for a near landmark."""
    landmark_edge: float = 0.5
    """Share of a landmark's match lost at the edge of ``landmark_width`` (and of an object's at the edge of ``search_width``)."""
    door_width: float = 35.0
    """Degrees within which a door is "that way" when leaving a room."""
    room_width: float = 25.0
    """Degrees within which the room being left is "that way"."""
    behind: float = 150.0
    """A waypoint more than this many degrees off the heading is behind."""
    climb: float = 5.0
    """A waypoint more than this many degrees up or down climbs / descends."""
    steep: float = 10.0
    """A waypoint more than this many degrees up or down is steep (avoided without stairs in the clause)."""
    value_floor: float = 0.02
    """Lowest semantic value."""
    value_ceiling: float = 0.98
    """Highest semantic value."""

    # --- object search (REVERIE-style goals)
    search_max_cues: int = 1
    """An instruction naming an object to find with at most this many turn cues may be a search (−1: never)."""
    search_max_clauses: int = 2
    """A search has one clause, or at most this many with a task verb (*go to the bathroom and clean the sink*)."""
    search_early_moves: int = 1
    """A sighting of the target in the goal's room stops from this many moves on."""
    search_min_moves: int = 2
    """A sighting of the target where the room is unknown stops from this many moves on."""
    search_min_length: bool = True
    """A sighting stops a search only once it has made :attr:`min_fraction` of its expected moves
    (:func:`~.decider.expected_moves`), as a route's stop waits; False: from :attr:`search_early_moves`
    on, whatever the length. On REVERIE v2 train (3 × 1,000 searches) sightings stopped 335 searches
    at moves 1–3 and 27 of those succeeded (99.6 % of the split's reference paths have 4 edges or
    more); the rule waits 3–5 moves there, 3.0–3.5 for 919 of 1,000 searches (evals/README, "After
    the held-out look: a search stops no earlier than a route")."""
    search_budget: float = 14.0
    """Moves after which a search that has not seen its target stops anyway."""
    search_target: float = 0.8
    """:func:`~.goal.name_match` at least this good makes an annotated object the target."""
    search_whole: float = 0.9
    """Match the object the target is part of needs (*the chair* of *the castors on the chair*)."""
    w_search_room: float = 0.25
    """Towards a direction whose captions name the goal's room."""
    w_search_room_object: float = 0.12
    """Towards objects typical of the goal's room (a toilet for a bathroom)."""
    w_search_next_room: float = 0.06
    """Towards a room the goal's room is usually entered from (:data:`~.vocabulary.NEXT_ROOMS`),
    when neither the goal's room nor its furniture is that way; 0: off. Chosen on REVERIE v2 train
    (five seeds: 102 searches won, 70 lost); at issue 28's fourth held-out look it lost on REVERIE v1
    val seen (14 won, 27 lost; evals/README, "Issue 28's fourth held-out look")."""
    w_search_target: float = 0.3
    """Towards an object that may be the target (annotations or caption nouns)."""
    w_search_reference: float = 0.1
    """Towards another object the instruction names."""
    w_search_ahead: float = 0.15
    """Towards going on ahead rather than turning (after step 0), with :attr:`search_keep_heading` only."""
    w_search_leave: float = 0.1
    """Towards a door while not known to be in the goal's room (the instruction names a room)."""
    search_leave_unknown: bool = True
    """:attr:`w_search_leave` also counts while no caption says which room the agent is in; False:
    only in a room known to be another."""
    w_search_stay: float = 0.15
    """Against leaving the goal's room once in it (a direction without its cues)."""
    search_width: float = 50.0
    """Degrees either side of a direction within which a cue is "that way"."""
    search_room_confirm: int | None = None
    """When a sighting of the target in a room other than the goal's also stops. None (the default):
    once the search has run as long as a route runs before it stops anyway (its expected moves plus
    :attr:`overrun`, 5–6 moves for most REVERIE searches); a number: after that many moves (8 before). On REVERIE v2
    train (five 1,000-episode seeds) None won more searches than it lost and raised SPL on every seed
    (evals/README, "After the held-out look: a search stops no earlier than a route")."""
    search_backtrack: float = 0.1
    """:attr:`backtrack` in an object search, where going back to a branch not yet looked into is
    part of searching (a route that jumps back has lost its way: it pays the larger :attr:`backtrack`)."""
    search_keep_heading: bool = False
    """A search prefers going on ahead after step 0 (``w_search_ahead``, ``−w_back`` behind); off (default): no heading is preferred."""

    # --- the decision (decider)
    margin: float = 0.05
    """Candidates within this of the best value are tied; adjacent ones then win."""
    overrun: float = 1.0
    """Moves allowed past the expected route length before stopping."""
    promising: float = 0.0
    """With every clause spent, stop when no candidate's value reaches this (0: off)."""
    revisit: float = 0.3
    """Penalty on a candidate the agent has already stood on."""
    backtrack: float = 0.5
    """Penalty on a distant candidate (reached back along known edges) when following a route
    (:attr:`search_backtrack` in an object search)."""
    lost_below: float | None = None
    """When a route has lost its way, so that its distant candidates pay :attr:`search_backtrack`
    instead of :attr:`backtrack`. None (the default): only when no neighbour in view is one it has
    not stood on. A number: when its best neighbour in view is worth less than that. That was the
    rule before, at 0.3. On R2R train (3 × 1,000 routes) it jumped back from on the reference 73
    times, and 4 of those 73 routes succeeded; with None, it does so 21 times (evals/README, "After
    the held-out look: a route is lost only when nothing new is in view")."""
    backtrack_per_metre: float = 0.02
    """Further penalty per metre to a distant candidate."""
    score_weight: float = 0.2
    """Weight of the BD-MCTS score added to a candidate's value (ProFocus style)."""
    caption_room_veto: bool = False
    """A route's stop at a reached target waits for the agent to be in the room the instruction puts
    the target in (:func:`~.grounding.target_room`) only when the environment names the room the
    agent is in; True: a room read from captions (:func:`~.grounding.room_evidence`) holds the stop
    back too (the sixth look's roles). The room test came with the first roles and was never
    measured; on R2R train (stable 1,000, seeds 3 / 1 / 2) the caption room held back 66–69 stops a
    seed at a target within reach, and without it SR went 38.7 / 36.9 / 38.8 → 39.1 / 37.5 / 39.4
    (22 won, 6 lost; evals/README, "After the sixth look: a caption room does not hold back a
    route's stop")."""
    step_max_hops: int | None = 6
    """No step (of a route or a search) to a candidate more than this many edges from the start over
    the edges observed (:attr:`~profocus_graph.contracts.DecisionCandidate.start_hops`) while another
    candidate is within: the longest R2R or REVERIE path but a handful, as :attr:`stop_min_hops` is
    the shortest (R2R train paths are 3–6 edges; REVERIE v2 train 51 of 4,071 are 7 or more, and the
    nearest viewpoint that sees the target is at most 6 edges from the start in 996 of 1,000
    episodes, seed 3). On train (1,000, seeds 3 / 1 / 2) searches first: REVERIE v2 SR 30.7 / 32.0 /
    32.6 → 31.1 / 33.6 / 34.0 (65 won, 31 lost); then routes too: R2R 39.1 / 37.4 / 39.4 → 39.6 /
    38.3 / 40.4 (41 won, 17 lost) (evals/README, "After the sixth look: a search keeps within the
    longest path of the start" and "… and so does a route"). The bundled world's paths run to 7
    edges: its routes lose there (SR 66.0 → 65.5, SPL 58.3 → 56.7). Held out (the seventh look, with
    :attr:`caption_room_veto` off) REVERIE gained 4.2 points of SR and R2R lost 0.1. None: no limit
    (the sixth look's roles)."""
    stop_min_hops: int | None = 4
    """No stop (of a route or a search) fewer than this many edges from the start over the edges
    observed (:attr:`~profocus_graph.contracts.DecideInput.start_hops`), but at the step cap or at a
    target confirmed with all its attributes: no R2R or REVERIE path is shorter than 4 edges but a
    handful (R2R train 8 of 4,675 are 3 edges, the rest 4–6; REVERIE v2 train 15 of 4,071 are 3).
    3 (one edge short of the shortest path, within 3 m of its goal) was kept first, but on train
    stops three observed edges out succeeded far less often than four out (R2R by a stop rule 34 %
    against 54 %, by running long 13 % against 29 %; REVERIE v2 at a sighting 28 % against 60 %), and
    walking on from three did better: 4 replaced it (evals/README, "After the fifth look: no stop
    nearer the start than the shortest path"). Held out (the sixth look) it gained R2R 3.3 points of
    SR and cost REVERIE 2.0; 3 gives the fifth look's roles. None or 0: no such rule."""
    min_fraction: float = 0.8
    """Stop at a reached target only after this share of the expected moves (a search at a
    sighting too, with :attr:`search_min_length`)."""
    unvalued: float = 0.3
    """Ranking value of a distant candidate with neither a semantic value nor a score (before ``backtrack``)."""
    stale: float = 0.15
    """Penalty on a neighbour first seen (and passed over) from an earlier waypoint."""
    approach_gain: float = 0.75
    """Step to a neighbour this many metres nearer a confirmed target before stopping."""

    # --- visual queries (orchestrator)
    focus_half_width: float = 15.0
    """Half width in degrees of a query's focus region around an object."""
    focus_below: float = 25.0
    """The focus region starts this many degrees below the object."""
    focus_height: float = 50.0
    """Height in degrees of a focus region."""
    near_target: float = 3.5
    """An object of the stop target's category this close is worth a look at any point of the route."""

    # --- scanner and perceivers
    captions: bool = True
    """The scanner also reports caption nouns in text worlds."""
    down_distance: float = 2.5
    """Metres given to a noun of a ``down:`` caption (a view pitched 30° down meets the floor there)."""
    describe_max_pixels: int = 250_000
    """Pixel budget of the passive (w/o PP) describer."""
    material_min_pixels: int = 400
    """The describer reports a material only for objects at least this many pixels large."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"OfflineSettings.{f.name} must be finite, got {v}")
        checks = {
            "margin": self.margin >= 0,
            "overrun": self.overrun >= 0,
            "stop_min_hops": self.stop_min_hops is None or self.stop_min_hops >= 0,
            "describe_max_pixels": self.describe_max_pixels >= 1,
            "reached": self.reached > 0,
            "value_ceiling": 0.0 <= self.value_floor < self.value_ceiling <= 1.0,
            "search_min_moves": 0
            <= self.search_early_moves
            <= self.search_min_moves
            <= (math.inf if self.search_room_confirm is None else self.search_room_confirm),
            "room_sectors": self.room_sectors >= 1,
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"OfflineSettings.{name} has a bad value: {getattr(self, name)!r}")

    def with_(self, **changes: Any) -> OfflineSettings:
        """A copy with ``changes`` (field names); an unknown name raises ``ValueError``."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise ValueError(f"unknown OfflineSettings field(s): {', '.join(sorted(unknown))}")
        return replace(self, **changes)


DEFAULT = OfflineSettings()
"""The tuned defaults."""
