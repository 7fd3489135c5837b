"""Object search on hand-made contract inputs: where to look, what to ask, when the target is in sight."""

from __future__ import annotations

import math

import pytest

from profocus_graph.contracts import (
    CandidateInfo,
    DecideInput,
    DecisionCandidate,
    FocusRegion,
    OrchestratorInput,
    PerceiveInput,
    QueryAnswer,
    StepSummary,
    ValueInput,
    ViewObject,
)
from profocus_graph.roles.offline import DEFAULT, offline_roles
from profocus_graph.roles.offline.decider import expected_moves
from profocus_graph.roles.offline.instructions import parse_instruction
from profocus_graph.roles.offline.search import in_goal_room
from profocus_graph.roles.offline.situation import situation
from profocus_graph.roles.offline.vocabulary import NEXT_ROOMS, ROOMS

ROLES = offline_roles()
# the room tiers on their own, without the length rule (tested on its own below)
TIERS = offline_roles(search_min_length=False)
TASK = "Go to the bathroom and clean the sink."


def _traj(n: int) -> tuple[StepSummary, ...]:
    return tuple(StepSummary(step=i, waypoint=f"vp{i}", label=f"W{i}", turn=0.0) for i in range(n))


def _cands() -> tuple[DecisionCandidate, ...]:
    return (
        DecisionCandidate(waypoint="a", label="W7", heading=0.0, distance=2.0),
        DecisionCandidate(waypoint="b", label="W8", heading=90.0, distance=2.0),
    )


def _decide(step: int, *, objects=(), answers=(), room=None, candidates=None, roles=TIERS):
    inp = DecideInput(
        instruction=TASK,
        trajectory_caption="",
        current_context="",
        candidates=candidates or _cands(),
        step=step,
        trajectory=_traj(step),
        objects=tuple(objects),
        answers=tuple(answers),
        room=room,
    )
    return roles["decider"].invoke(inp)


SINK = ViewObject(name="sink", heading=30.0, distance=1.8)
SEEN = QueryAnswer(query="Is the sink at right 30° the sink?", region=None, answer="I see a sink.", objects=(SINK,))


def test_search_stops_where_perception_confirms_the_target():
    d = _decide(DEFAULT.search_min_moves + 1, objects=(SINK,), answers=(SEEN,))
    assert d.action == "stop" and "sink is in sight" in d.reason


def test_search_does_not_stop_for_a_sighting_too_early_or_without_it():
    assert _decide(DEFAULT.search_min_moves - 1, objects=(SINK,), answers=(SEEN,)).action == "move"
    # in the goal's room a sighting counts earlier
    early = DEFAULT.search_early_moves
    assert _decide(early, objects=(SINK,), answers=(SEEN,), room="bathroom").action == "stop"
    assert _decide(early - 1, objects=(SINK,), answers=(SEEN,), room="bathroom").action == "move"
    nothing = QueryAnswer(
        query="Is the sink at right 30° the sink?",
        region=None,
        answer="I see a towel.",
        objects=(ViewObject(name="towel", heading=30.0, distance=1.0),),
    )
    # the map (a caption) says sink, but perception looked and saw none: move on
    assert _decide(DEFAULT.search_min_moves + 1, objects=(SINK,), answers=(nothing,)).action == "move"


def test_a_sighting_in_the_wrong_room_stops_only_late():
    s = DEFAULT
    assert s.search_room_confirm is None  # late = when a route would stop anyway
    late = math.ceil(expected_moves(parse_instruction(TASK).expected_moves, s) + s.overrun)
    early = s.search_min_moves + 1
    assert early < late - 1
    assert _decide(early, objects=(SINK,), answers=(SEEN,), room="kitchen").action == "move"
    assert _decide(late - 1, objects=(SINK,), answers=(SEEN,), room="kitchen").action == "move"
    assert _decide(late, objects=(SINK,), answers=(SEEN,), room="kitchen").action == "stop"
    assert _decide(early, objects=(SINK,), answers=(SEEN,), room="bathroom").action == "stop"
    # a number is a fixed count instead
    fixed = offline_roles(search_min_length=False, search_room_confirm=late + 2)
    assert _decide(late, objects=(SINK,), answers=(SEEN,), room="kitchen", roles=fixed).action == "move"
    assert _decide(late + 2, objects=(SINK,), answers=(SEEN,), room="kitchen", roles=fixed).action == "stop"


def test_a_sighting_stops_a_search_only_once_it_has_come_as_far_as_a_route_would():
    s = DEFAULT
    assert s.search_min_length
    wait = s.min_fraction * expected_moves(parse_instruction(TASK).expected_moves, s)
    first = math.ceil(wait)
    assert first > max(s.search_early_moves, s.search_min_moves)  # the rule is what waits here
    for room in ("bathroom", None):
        assert _decide(first - 1, objects=(SINK,), answers=(SEEN,), room=room, roles=ROLES).action == "move"
        d = _decide(first, objects=(SINK,), answers=(SEEN,), room=room, roles=ROLES)
        assert d.action == "stop" and "sink is in sight" in d.reason
        # without the rule, the room tiers alone stop earlier
        assert _decide(first - 1, objects=(SINK,), answers=(SEEN,), room=room).action == "stop"
    # the budget still ends a search that has not found its target
    assert _decide(int(s.search_budget), roles=ROLES).action == "stop"


def test_search_stops_at_its_budget():
    d = _decide(int(DEFAULT.search_budget))
    assert d.action == "stop" and "not found" in d.reason


def _values(objects, headings=(-90.0, 0.0, 90.0), step=1, roles=ROLES, room=None):
    inp = ValueInput(
        instruction=TASK,
        trajectory_caption="",
        semantic_map=(),
        answers=(),
        new_waypoints=tuple(
            CandidateInfo(waypoint=f"n{i}", label=f"W{i}", heading=h, distance=2.0) for i, h in enumerate(headings)
        ),
        objects=tuple(objects),
        trajectory=_traj(step),
        step=step,
        room=room,
    )
    return {v.waypoint: v.value for v in roles["value"].invoke(inp).values}


def test_search_values_go_towards_the_goal_room_and_the_target():
    s = DEFAULT
    plain = _values(())
    assert plain["W1"] == plain["W0"] == plain["W2"] == 0.5  # nothing to go by: no heading preferred
    room = _values((ViewObject(name="bathroom", heading=-90.0),))
    assert room["W0"] - plain["W0"] == pytest.approx(s.w_search_room)  # the room named right that way
    toilet = _values((ViewObject(name="toilet", heading=90.0, distance=3.0),))
    assert toilet["W2"] - plain["W2"] == pytest.approx(s.w_search_room_object)  # its furniture
    sink = _values((ViewObject(name="bathroom sink", heading=90.0, distance=3.0),))
    assert sink["W2"] - plain["W2"] == pytest.approx(s.w_search_room_object + s.w_search_target)


def test_search_query_looks_at_each_possible_target_once():
    inp = OrchestratorInput(
        instruction=TASK,
        trajectory_caption="",
        semantic_map=(),
        objects=(SINK, ViewObject(name="towel", heading=-20.0, distance=1.0)),
        candidates=(),
        step=2,
    )
    q = ROLES["query"].invoke(inp)
    assert q.query == "Is the sink at right 30° the sink? What is next to it?"
    assert q.region == FocusRegion(heading_from=15.0, heading_to=45.0, elevation_from=-25.0, elevation_to=25.0)
    asked = QueryAnswer(query=q.query, region=q.region, answer="I see a sink.", objects=(SINK,))
    assert ROLES["query"].invoke(inp.model_copy(update={"query_history": (asked,)})).query is None


def test_search_query_asks_again_about_a_same_named_object_the_region_did_not_cover():
    """Two clocks at one heading: a caption's, placed on the horizon, and the annotated one 26° up.
    Both queries read the same; the first region (−25° to 25°) does not hold the second clock,
    so it is asked about in a region of its own rather than skipped as already asked."""
    caption = ViewObject(name="clock", heading=-121.5, elevation=0.0, distance=1.9)
    annotated = ViewObject(name="clock", heading=-122.0, elevation=26.0, distance=1.9)
    inp = OrchestratorInput(
        instruction="Go to the kitchen and clean the clock.",
        trajectory_caption="",
        semantic_map=(),
        objects=(caption, annotated),
        candidates=(),
        step=2,
    )
    first = ROLES["query"].invoke(inp)
    assert first.query == "Is the clock at left 122° the clock? What is next to it?"
    assert (first.region.elevation_from, first.region.elevation_to) == (-25.0, 25.0)
    miss = QueryAnswer(query=first.query, region=first.region, answer="Nothing like that is described here.")
    second = ROLES["query"].invoke(inp.model_copy(update={"query_history": (miss,)}))
    assert second.query == first.query
    assert second.region.elevation_from <= 26.0 <= second.region.elevation_to
    seen = QueryAnswer(query=second.query, region=second.region, answer="I see a clock.", objects=(annotated,))
    assert ROLES["query"].invoke(inp.model_copy(update={"query_history": (miss, seen)})).query is None


def test_text_perceiver_answers_object_queries_from_the_annotations_only():
    inp = PerceiveInput(
        query="Is the bath cabinet at right 30° the cabinet? What is next to it?",
        region=FocusRegion(heading_from=15.0, heading_to=45.0),
        annotations=(
            ViewObject(name="bath cabinet", heading=30.0, distance=1.5),
            ViewObject(name="towel", heading=40.0, distance=1.2),
        ),
        captions=("from 0 to 45 degrees: down: a white cabinet and a sink in a bathroom",),
    )
    out = ROLES["perceiver"].invoke(inp)
    assert [(o.name, o.attributes) for o in out.objects] == [("bath cabinet", ("white",)), ("towel", ())]
    none = inp.model_copy(update={"annotations": (), "query": "Is the sink at right 30° the sink?"})
    # the caption mentions a sink, but nothing is annotated there: no object is reported
    assert ROLES["perceiver"].invoke(none).objects == ()


def test_a_search_prefers_no_heading_after_step_0_unless_told_to_keep_it():
    headings = (0.0, 90.0, 180.0)
    for step in (0, 1, 5):
        v = _values((), headings=headings, step=step)
        assert v["W0"] == v["W1"] == v["W2"] == 0.5
    keep = offline_roles(DEFAULT.with_(search_keep_heading=True))
    v = _values((), headings=headings, step=1, roles=keep)
    assert v["W0"] > v["W1"] > v["W2"]  # ahead, then aside, then behind (−w_back)


def test_the_goal_room_named_all_round_is_not_known_to_be_another():
    """Captions name a bathroom in four sectors and the bedroom in three: the agent stands where
    both show, so it is not known to be out of the bedroom; named in two, the bedroom is another room."""
    bath = [ViewObject(name="bathroom", heading=h) for h in (-150.0, -100.0, -60.0, 10.0)]
    bed = [ViewObject(name="bedroom", heading=h) for h in (60.0, 110.0, 160.0)]

    def inside(goal: str, objects) -> bool | None:
        return in_goal_room(situation(f"Go to the {goal} and clean the mirror.", objects, (), (), 2))

    assert situation("Go to the bedroom and clean the mirror.", bath + bed, (), (), 2).evidence.room == "bathroom"
    assert inside("bathroom", bath + bed) is True
    assert inside("bedroom", bath + bed) is None
    assert inside("bedroom", bath + bed[:2]) is False


def test_a_search_heads_for_a_door_unless_it_knows_it_is_in_the_goal_room():
    s, door = DEFAULT, (ViewObject(name="door", heading=0.0, distance=2.0),)
    plain = _values(())
    for room in ("kitchen", None):  # another room, or one no caption names
        v = _values(door, room=room)
        assert v["W1"] - plain["W1"] == pytest.approx(s.w_search_leave) and v["W0"] == v["W2"] == 0.5
    inside = _values(door, room="bathroom")  # in the goal's room: a direction without its cues leaves it
    assert inside["W1"] == pytest.approx(0.5 - s.w_search_stay)
    known_only = offline_roles(DEFAULT.with_(search_leave_unknown=False))
    assert _values(door, roles=known_only)["W1"] == 0.5  # the old rule: only in a room known to be another
    assert _values(door, roles=known_only, room="kitchen")["W1"] - 0.5 == pytest.approx(s.w_search_leave)


def test_a_search_goes_towards_a_room_its_goal_room_is_entered_from():
    """No caption names the bathroom yet; one names a bedroom right: a bathroom is often off a
    bedroom, so that way is worth a little more; a room no bathroom is entered from is not."""
    s, plain = DEFAULT, _values(())
    bed = _values((ViewObject(name="bedroom", heading=90.0),))
    assert bed["W2"] - plain["W2"] == pytest.approx(s.w_search_next_room) and bed["W0"] == 0.5
    assert _values((ViewObject(name="garage", heading=90.0),))["W2"] == 0.5
    # the goal's room itself that way counts as the room, not as its neighbour
    both = _values((ViewObject(name="bedroom", heading=90.0), ViewObject(name="bathroom", heading=90.0)))
    assert both["W2"] - plain["W2"] == pytest.approx(s.w_search_room)
    # 0 turns the term off: the values of the roles before it
    off = offline_roles(DEFAULT.with_(w_search_next_room=0.0))
    assert _values((ViewObject(name="bedroom", heading=90.0),), roles=off)["W2"] == 0.5


def test_next_rooms_names_only_rooms_the_vocabulary_knows():
    """A misspelt room in the hand-written table would never match a caption: every key and every
    neighbour is a canonical room category, and no room is its own neighbour."""
    rooms = set(ROOMS.values())
    for room, nxt in NEXT_ROOMS.items():
        assert room in rooms, room
        assert set(nxt) <= rooms, (room, set(nxt) - rooms)
        assert room not in nxt, room


def test_a_walk_keeps_within_the_longest_path_of_the_start():
    """A search or a route steps beyond ``step_max_hops`` observed edges from the start only when
    nothing is within."""
    most = DEFAULT.step_max_hops
    assert most == 6

    def one(label, heading, value, hops):
        return DecisionCandidate(
            waypoint=label,
            label=label,
            heading=heading,
            distance=2.0,
            semantic_value=value,
            path=("W0", label),
            start_hops=hops,
        )

    def cands(far_hops, near_hops=3):  # the far one is the better valued
        return one("W7", 0.0, 0.9, far_hops), one("W8", 90.0, 0.5, near_hops)

    assert _decide(3, candidates=cands(most)).waypoint == "W7"  # within: the better one
    assert _decide(3, candidates=cands(most + 1)).waypoint == "W8"  # beyond: the one within
    assert _decide(3, candidates=cands(most + 1, most + 2)).waypoint == "W7"  # nothing within: as before
    assert _decide(3, candidates=cands(most + 1, None)).waypoint == "W8"  # a count not given is within
    unlimited = offline_roles(search_min_length=False, step_max_hops=None)
    assert _decide(3, candidates=cands(most + 1), roles=unlimited).waypoint == "W7"

    # a route the same
    def route(candidates, roles=ROLES):
        inp = DecideInput(
            instruction="Walk down the hall, turn left at the sofa and walk past the kitchen.",
            trajectory_caption="",
            current_context="",
            candidates=candidates,
            step=1,
            trajectory=_traj(1),
        )
        assert not situation(inp.instruction, (), (), inp.trajectory, 1).search
        return roles["decider"].invoke(inp).waypoint

    assert route(cands(most)) == "W7"
    assert route(cands(most + 1)) == "W8"
    assert route(cands(most + 1), roles=offline_roles(step_max_hops=None)) == "W7"
