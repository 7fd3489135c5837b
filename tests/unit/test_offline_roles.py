"""The offline roles on hand-made contract inputs: exact outputs, records, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from profocus_graph.contracts import (
    CandidateInfo,
    DecideInput,
    DecisionCandidate,
    FocusRegion,
    OrchestratorInput,
    PerceiveInput,
    QueryAnswer,
    ScanInput,
    StepSummary,
    ValueInput,
    ViewImage,
    ViewObject,
)
from profocus_graph.roles.base import Role
from profocus_graph.roles.offline import ROLE_KEYS, offline_roles

ROLES = offline_roles()


def _step(i: int, turn: float | None = 0.0, objects=()) -> StepSummary:
    return StepSummary(step=i, waypoint=f"vp{i}", label=f"W{i}", turn=turn, objects=tuple(objects))


def _cands(*headings: float) -> tuple[CandidateInfo, ...]:
    return tuple(
        CandidateInfo(waypoint=f"n{i}", label=f"W{i + 1}", heading=h, distance=2.0) for i, h in enumerate(headings)
    )


# --------------------------------------------------------------------------- factory
def test_factory_gives_every_key_as_a_role():
    assert tuple(ROLES) == ROLE_KEYS
    assert all(isinstance(r, Role) for r in ROLES.values())
    assert ROLES["navgpt_decider"].style == "navgpt" and ROLES["mapgpt_decider"].style == "mapgpt"
    with pytest.raises(ValueError):
        offline_roles(describe_max_pixels=0)


# --------------------------------------------------------------------------- scanner
def test_scanner_reports_categories_and_boxes_but_no_attributes():
    inp = ScanInput(
        view_index=2,
        heading_from=-45,
        heading_to=45,
        image=ViewImage(pixels=np.zeros((64, 48, 3), np.uint8)),
        annotations=(
            ViewObject(name="chair", box=(10, 20, 30, 40), heading=-10, distance=2.0, attributes=("blue", "wooden")),
        ),
    )
    out, rec = ROLES["scanner"].call(inp)
    assert out.view_index == 2
    assert [(d.label, d.box, d.attributes) for d in out.detections] == [("chair", (10, 20, 30, 40), ())]
    assert (rec.role, rec.call, rec.model, rec.images, rec.pixels) == ("scanner", "detect", "offline", 1, 64 * 48)


def test_scanner_in_text_worlds_reports_annotations_and_caption_nouns():
    inp = ScanInput(
        view_index=3,
        heading_from=0,
        heading_to=90,
        annotations=(ViewObject(name="sofa", heading=30.0, distance=2.2),),
        captions=(
            "from 0 to 45 degrees: down: a wooden chair next to a couch\nmiddle: a kitchen with a white fridge",
            "from 0 to 45 degrees, summary: A kitchen with a fridge.",
        ),
    )
    out, rec = ROLES["scanner"].call(inp)
    assert [(d.label, d.heading, d.distance) for d in out.detections] == [
        ("sofa", 30.0, 2.2),
        ("chair", 22.5, 2.5),  # down: caption → near the floor in front, ~2.5 m
        ("sofa", 22.5, 2.5),
        ("kitchen", 22.5, None),
        ("refrigerator", 22.5, None),
    ]
    # a caption noun sits at its view's pitch: down −30°, middle level; an annotation keeps its own
    assert [d.elevation for d in out.detections] == [0.0, -30.0, -30.0, 0.0, 0.0]
    assert rec.images == 0 and rec.pixels == 0
    top = inp.model_copy(update={"annotations": (), "captions": ("from 0 to 45 degrees: top: stairs going up",)})
    assert [(d.label, d.elevation) for d in ROLES["scanner"].call(top)[0].detections] == [("stairs", 30.0)]
    # stairs named by the level and the upward view of one sector are two sightings, not one on the horizon
    both = inp.model_copy(
        update={
            "annotations": (),
            "captions": ("from 0 to 45 degrees: middle: a hall with stairs\ntop: stairs going up",),
        }
    )
    got = [(d.label, d.elevation) for d in ROLES["scanner"].call(both)[0].detections]
    assert got == [("hallway", 0.0), ("stairs", 0.0), ("stairs", 30.0)]


# --------------------------------------------------------------------------- orchestrator
def _orch(**kw) -> OrchestratorInput:
    base = dict(
        instruction="Walk past the sofa and stop next to the blue chair.",
        trajectory_caption="",
        semantic_map=(),
        objects=(
            ViewObject(name="sofa", heading=-60.0, distance=3.0),
            ViewObject(name="chair", heading=40.0, elevation=-10.0, distance=2.0),
            ViewObject(name="chair", heading=-150.0, distance=4.0),
        ),
        trajectory=(_step(0),),
        candidates=_cands(-60.0, 40.0),
        step=1,
    )
    base.update(kw)
    return OrchestratorInput(**base)


def test_query_aims_at_the_pending_landmark_with_an_attribute():
    q, rec = ROLES["query"].call(_orch())
    assert q.query == "What colour and material is the chair at right 40°?"
    assert q.region == FocusRegion(heading_from=25.0, heading_to=55.0, elevation_from=-35.0, elevation_to=15.0)
    assert (rec.role, rec.call, rec.model) == ("orchestrator", "query", "offline")


def test_query_is_never_repeated_and_moves_to_the_next_candidate_object():
    first, _ = ROLES["query"].call(_orch())
    asked = QueryAnswer(query=first.query, region=first.region, answer="I see a red wooden chair at right 40°.")
    second, _ = ROLES["query"].call(_orch(query_history=(asked,)))
    assert second.query == "What colour and material is the chair at left 150°?"
    asked2 = QueryAnswer(query=second.query, region=second.region, answer="I see a blue chair.")
    third, _ = ROLES["query"].call(_orch(query_history=(asked, asked2)))
    assert third.query is None


def test_no_query_without_attributes_to_resolve_or_at_the_cap():
    assert ROLES["query"].call(_orch(instruction="Walk past the sofa and stop next to the chair."))[0].query is None
    full = tuple(QueryAnswer(query=f"q{i}", region=None, answer="") for i in range(3))
    assert ROLES["query"].call(_orch(query_history=full))[0].query is None


def test_sufficiency_follows_whether_a_query_is_left():
    s, rec = ROLES["sufficiency"].call(_orch())
    assert not s.sufficient and "chair at right 40°" in s.reason and rec.call == "sufficiency"
    q, _ = ROLES["query"].call(_orch())
    done = QueryAnswer(
        query=q.query,
        region=q.region,
        answer="a blue chair",
        objects=(ViewObject(name="chair", heading=40.0, distance=2.0, attributes=("blue", "fabric")),),
    )
    assert ROLES["sufficiency"].call(_orch(query_history=(done,)))[0].sufficient


def _value(instruction: str, headings, *, step=0, objects=(), answers=(), trajectory=(), elevations=None):
    wps = _cands(*headings)
    if elevations is not None:
        wps = tuple(w.model_copy(update={"elevation": e}) for w, e in zip(wps, elevations))
    inp = ValueInput(
        instruction=instruction,
        trajectory_caption="",
        semantic_map=(),
        answers=tuple(answers),
        new_waypoints=wps,
        objects=tuple(objects),
        trajectory=tuple(trajectory),
        step=step,
    )
    out, rec = ROLES["value"].call(inp)
    assert rec.call == "value"
    return {v.waypoint: v.value for v in out.values}


def test_values_cover_every_new_waypoint_and_follow_the_turn_cue():
    v = _value("Turn left and walk down the hallway.", (-90.0, 0.0, 90.0))
    assert set(v) == {"W1", "W2", "W3"} and all(0.0 <= x <= 1.0 for x in v.values())
    assert v == {"W1": 0.85, "W2": 0.1774, "W3": 0.15}


def test_a_first_move_reads_its_turn_from_the_way_the_opening_says_the_agent_faces():
    # "facing the sink" with the sink on the right: its left is straight ahead of the agent
    sink = (ViewObject(name="sink", heading=90.0, distance=4.0),)
    v = _value("Facing the sink, go left and walk to the door.", (-90.0, 0.0, 90.0), objects=sink)
    assert max(v, key=v.get) == "W2"
    # the sink out of view: the turn is read from the agent's own heading, as without the opening
    v = _value("Facing the sink, go left and walk to the door.", (-90.0, 0.0, 90.0))
    assert max(v, key=v.get) == "W1"
    # "with the sofa behind you, walk forward": forward is away from the sofa
    sofa = (ViewObject(name="sofa", heading=-90.0, distance=2.0),)
    v = _value("With the sofa behind you, walk forward to the door.", (-90.0, 0.0, 90.0), objects=sofa)
    assert max(v, key=v.get) == "W3"
    # "walk away from the sofa": the same, and the sofa draws the first move no more
    v = _value("Walk away from the sofa and go to the door.", (-90.0, 0.0, 90.0), objects=sofa)
    assert max(v, key=v.get) == "W3"


def test_values_follow_landmarks_and_their_perceived_attributes():
    objects = (
        ViewObject(name="chair", heading=-45.0, distance=3.0),
        ViewObject(name="chair", heading=45.0, distance=3.0),
    )
    plain = _value("Walk to the blue chair.", (-45.0, 45.0), objects=objects)
    assert plain["W1"] == plain["W2"] > 0.5  # either chair may be the blue one
    seen = QueryAnswer(
        query="q",
        region=None,
        answer="",
        objects=(ViewObject(name="chair", heading=45.0, distance=3.0, attributes=("red",)),),
    )
    told = _value("Walk to the blue chair.", (-45.0, 45.0), objects=objects, answers=(seen,))
    assert told["W1"] > told["W2"]  # the right one is red, so the left one is the blue chair


def test_values_for_stairs_and_going_back():
    up = _value("Go up the stairs.", (0.0, 10.0), elevations=(0.0, 20.0), step=1, trajectory=(_step(0),))
    assert up["W2"] > up["W1"]
    back = _value("Walk forward.", (0.0, 180.0), step=1, trajectory=(_step(0),))
    assert back["W1"] > back["W2"]


# --------------------------------------------------------------------------- perceiver
def _crop(colour, box=(20, 15, 50, 45), size=(60, 80), extra=()):
    img = np.full((*size, 3), (200, 190, 170), np.uint8)
    for c, (x1, y1, x2, y2) in ((colour, box), *extra):
        img[y1:y2, x1:x2] = c
    return ViewImage(pixels=img)


def test_perceiver_measures_colour_from_the_crop_not_the_annotation():
    inp = PerceiveInput(
        query="What colour and material is the chair at right 40°?",
        region=FocusRegion(heading_from=25, heading_to=55),
        crop=_crop((35, 75, 205), extra=(((240, 205, 30), (0, 0, 10, 10)),)),
        annotations=(
            ViewObject(name="lamp", box=(0, 0, 10, 10), heading=30.0, distance=4.0, attributes=("yellow", "metal")),
            ViewObject(name="chair", box=(20, 15, 50, 45), heading=40.0, distance=2.0, attributes=("red", "wooden")),
        ),
    )
    out, rec = ROLES["perceiver"].call(inp)
    assert [(o.name, o.attributes) for o in out.objects] == [
        ("chair", ("blue", "wooden")),
        ("lamp", ("yellow", "metal")),
    ]
    assert (
        out.answer
        == "I see a blue wooden chair at right 40°, 2.0 m away; a yellow metal lamp at right 30°, 4.0 m away."
    )
    assert (rec.role, rec.call, rec.images, rec.pixels) == ("perceiver", "answer", 1, 80 * 60)


def test_perceiver_in_text_worlds_reads_attributes_from_captions():
    inp = PerceiveInput(
        query="What colour and material is the sofa at left 30°?",
        region=FocusRegion(heading_from=-45, heading_to=-15),
        annotations=(ViewObject(name="sofa", heading=-30.0, distance=2.4),),
        captions=("from -45 to 0 degrees: down: a black leather couch in a living room\nmiddle: a window",),
    )
    out, rec = ROLES["perceiver"].call(inp)
    assert [(o.name, o.attributes) for o in out.objects] == [("sofa", ("black", "leather"))]
    assert out.answer.startswith("I see a black leather sofa at left 30°, 2.4 m away.")
    assert "a black leather couch in a living room" in out.answer
    assert rec.images == 0


def test_describer_measures_on_a_downscaled_panorama_so_small_objects_lose_colour():
    pano = np.full((1024, 2048, 3), (200, 190, 170), np.uint8)
    pano[400:700, 300:700] = (35, 75, 205)  # a big blue sofa
    pano[500:503, 1500:1503] = (200, 35, 35)  # a tiny red vase, 3×3 pixels
    annotations = (
        ViewObject(name="sofa", box=(300, 400, 700, 700), heading=-100.0, distance=2.0, attributes=("blue", "fabric")),
        ViewObject(name="vase", box=(1500, 500, 1503, 503), heading=85.0, distance=7.0, attributes=("red", "ceramic")),
    )
    inp = PerceiveInput(
        query="Describe everything.",
        region=FocusRegion(heading_from=-180, heading_to=180),
        crop=ViewImage(pixels=pano),
        annotations=annotations,
    )
    out, rec = ROLES["describe"].call(inp)
    assert [(o.name, o.attributes) for o in out.objects] == [("sofa", ("blue", "fabric")), ("vase", ())]
    assert rec.call == "describe" and rec.images == 1 and rec.pixels <= 250_000
    # the focused perceiver, at full resolution, does see the vase's colour
    crop = ViewImage(pixels=np.ascontiguousarray(pano[480:520, 1480:1520]))
    focused = PerceiveInput(
        query="What colour is the vase?",
        region=FocusRegion(heading_from=80, heading_to=90),
        crop=crop,
        annotations=(annotations[1].model_copy(update={"box": (20, 20, 23, 23)}),),
    )
    assert ROLES["perceiver"].call(focused)[0].objects[0].attributes == ("red", "ceramic")


# --------------------------------------------------------------------------- decider
def _decide(
    instruction,
    candidates,
    *,
    step=2,
    objects=(),
    trajectory=None,
    key="decider",
    max_steps=15,
    start_hops=None,
    room=None,
    roles=ROLES,
):
    traj = trajectory if trajectory is not None else tuple(_step(i) for i in range(step))
    inp = DecideInput(
        room=room,
        start_hops=start_hops,
        instruction=instruction,
        trajectory_caption="",
        current_context="",
        candidates=tuple(candidates),
        step=step,
        max_steps=max_steps,
        trajectory=traj,
        objects=tuple(objects),
    )
    out, rec = roles[key].call(inp)
    assert (rec.role, rec.call, rec.model) == ("decider", "decide", "offline")
    return out


def _dc(label, heading, score=None, sem=None, adjacent=True, distance=2.0, waypoint=None):
    return DecisionCandidate(
        waypoint=waypoint or f"vp-{label}",
        label=label,
        heading=heading,
        distance=distance,
        semantic_value=sem,
        score=score,
        adjacent=adjacent,
    )


def test_decider_stops_when_the_stop_target_is_close_in_the_last_clause():
    # expected moves: length_prior 6 + length_shrink 0.4 · (1 − 6) = 4; stopping needs 0.8 · 4 = 3.2 moves
    sofa = (ViewObject(name="sofa", heading=20.0, distance=1.5),)
    d = _decide("Walk forward and stop at the sofa.", [_dc("W5", 0.0, 0.6, 0.6)], step=4, objects=sofa)
    assert d.action == "stop" and "sofa" in d.reason
    early = _decide("Walk forward and stop at the sofa.", [_dc("W5", 0.0, 0.6, 0.6)], step=3, objects=sofa)
    assert early.action == "move"


def test_decider_moves_on_while_the_target_is_far():
    d = _decide(
        "Walk forward and stop at the sofa.",
        [_dc("W5", 0.0, 0.6, 0.6), _dc("W6", 90.0, 0.4, 0.4)],
        step=3,
        objects=(ViewObject(name="sofa", heading=20.0, distance=6.0),),
    )
    assert (d.action, d.waypoint) == ("move", "W5")


def test_decider_never_stops_at_step_zero_but_stops_on_an_empty_instruction():
    near = (ViewObject(name="sofa", heading=0.0, distance=1.0),)
    assert _decide("Stop at the sofa.", [_dc("W1", 0.0, 0.5, 0.5)], step=0, objects=near).action == "move"
    assert _decide("", [_dc("W1", 0.0, 0.5, 0.5)], step=0).action == "stop"


def test_a_last_clause_without_a_landmark_stops_only_after_most_of_the_route():
    # "turn right and stop there" names nothing to stop at; expected moves 4, so it waits for 0.8 · 4
    text = "Walk forward past the door. Turn right and stop there."
    cands = [_dc("W5", 0.0, 0.6, 0.6)]
    late, early = _decide(text, cands, step=4), _decide(text, cands, step=1)
    assert late.action == "stop" and "names no landmark" in late.reason
    assert early.action == "move"


def test_decider_stops_when_the_route_has_run_long():
    d = _decide("Walk forward to the sofa.", [_dc("W9", 0.0, 0.9, 0.9)], step=6)
    assert d.action == "stop" and "expected" in d.reason


def test_no_stop_nearer_the_start_than_a_path_is_long_but_at_the_step_cap():
    # R2R / REVERIE paths are at least 4 edges: three observed edges from the start is not the goal yet
    sofa = (ViewObject(name="sofa", heading=20.0, distance=1.5),)
    text, cands = "Walk forward and stop at the sofa.", [_dc("W5", 0.0, 0.6, 0.6)]
    assert _decide(text, cands, step=4, objects=sofa, start_hops=4).action == "stop"
    held = _decide(text, cands, step=4, objects=sofa, start_hops=3)
    assert (held.action, held.waypoint) == ("move", "W5")
    # a route that has run long (no target in sight) walks on too
    long = _decide("Walk forward to the sofa.", [_dc("W9", 0.0, 0.9, 0.9)], step=6, start_hops=3)
    assert (long.action, long.waypoint) == ("move", "W9")
    assert "expected" in _decide("Walk forward to the sofa.", [_dc("W9", 0.0, 0.9, 0.9)], step=6, start_hops=4).reason
    assert _decide(text, cands, step=4, objects=sofa, start_hops=None).action == "stop"  # not known: no rule
    assert _decide(text, cands, step=14, objects=sofa, start_hops=1).action == "stop"  # the step cap
    # a target confirmed with all its attributes is not a guess from the route's length: it stops anyway
    red = (ViewObject(name="sofa", heading=20.0, distance=1.5, attributes=("red",)),)
    confirmed = _decide("Walk forward and stop at the red sofa.", cands, step=4, objects=red, start_hops=1)
    assert confirmed.action == "stop" and "attributes confirmed" in confirmed.reason
    off = offline_roles(stop_min_hops=None)["decider"]
    inp = DecideInput(
        instruction=text,
        trajectory_caption="",
        current_context="",
        candidates=tuple(cands),
        step=4,
        trajectory=tuple(_step(i) for i in range(4)),
        objects=sofa,
        start_hops=1,
    )
    assert off.call(inp)[0].action == "stop"


def test_decider_prefers_going_on_from_here_over_backtracking():
    cands = [_dc("W2", None, 0.62, 0.7, adjacent=False, distance=6.0), _dc("W7", 0.0, 0.55, 0.6)]
    d = _decide("Walk down the hallway and walk into the kitchen. Stop by the sink.", cands, step=1)
    assert (d.action, d.waypoint) == ("move", "W7")


def test_a_route_jumps_back_only_when_it_has_lost_its_way():
    text = "Walk down the hallway and walk into the kitchen. Stop by the sink."
    far = _dc("W2", None, sem=0.7, adjacent=False, distance=6.0)  # 0.7 − backtrack − 0.02 · 6

    def here(value):  # discovered at this waypoint: ranked by its own value
        return DecisionCandidate(
            waypoint="vp-W7", label="W7", heading=0.0, distance=2.0, semantic_value=value, path=("W9", "W7")
        )

    assert _decide(text, [far, here(0.4)], step=1).waypoint == "W7"  # 0.4 against 0.7 − 0.5 − 0.12
    # a poorly valued new neighbour is still followed: the route is not lost while one is in view
    assert _decide(text, [far, here(0.2)], step=1).waypoint == "W7"  # 0.2 against 0.08
    # lost: every neighbour in view has been stood on, so the jump pays the search's price
    stood = DecisionCandidate(waypoint="vp0", label="W0", heading=180.0, distance=2.0, semantic_value=0.4)
    assert _decide(text, [far, stood], step=1).waypoint == "W2"  # 0.7 − 0.1 − 0.12 against a stood-on value − revisit
    assert _decide(text, [far, stood], step=1, key="navgpt_decider").waypoint == "W2"
    # the rule before, by value: lost when the best neighbour is worth under lost_below
    old = offline_roles(lost_below=0.3)["decider"]
    inp = DecideInput(
        instruction=text,
        trajectory_caption="",
        current_context="",
        candidates=(far, here(0.2)),
        step=1,
        trajectory=(_step(0),),
    )
    assert old.invoke(inp).waypoint == "W2"  # lost (< 0.3): 0.2 against 0.7 − 0.1 − 0.12
    # an object search always pays the smaller price
    search = "Go to the kitchen and clean the sink."
    assert _decide(search, [far, here(0.4)], step=1).waypoint == "W2"


def test_navgpt_style_decider_ranks_bare_neighbours_itself():
    cands = [_dc("W1", -90.0), _dc("W2", 0.0), _dc("W3", 90.0)]
    d = _decide("Walk forward. Turn right and walk to the door.", cands, step=1, key="navgpt_decider")
    assert (d.action, d.waypoint) == ("move", "W3")


def test_navgpt_style_decider_avoids_where_it_has_been():
    cands = [_dc("W1", 70.0), _dc("W2", 90.0)]
    instruction = "Walk forward. Turn right and walk to the door."
    assert _decide(instruction, cands, step=1, key="navgpt_decider").waypoint == "W2"
    cands[1] = _dc("W2", 90.0, waypoint="vp0")  # the start, already visited
    assert _decide(instruction, cands, step=1, key="navgpt_decider").waypoint == "W1"


def test_mapgpt_style_decider_handles_candidates_out_of_view():
    cands = [
        _dc("W4", None, sem=0.8, adjacent=False, distance=5.0),
        _dc("W5", None, sem=None, adjacent=False, distance=3.0),
    ]
    d = _decide("Walk into the kitchen.", cands, step=1, key="mapgpt_decider")
    assert (d.action, d.waypoint) == ("move", "W4")


# --------------------------------------------------------------------------- determinism
def test_every_role_gives_the_same_output_twice():
    inputs = {
        "query": _orch(),
        "sufficiency": _orch(),
        "value": ValueInput(
            instruction="Turn left.",
            trajectory_caption="",
            semantic_map=(),
            answers=(),
            new_waypoints=_cands(-80.0, 10.0),
            step=0,
        ),
        "decider": DecideInput(
            instruction="Walk forward and stop at the sofa.",
            trajectory_caption="",
            current_context="",
            candidates=(_dc("W5", 0.0, 0.6, 0.6), _dc("W6", 30.0, 0.6, 0.6)),
            step=1,
            trajectory=(_step(0),),
        ),
        "perceiver": PerceiveInput(
            query="colour of the chair?",
            region=FocusRegion(heading_from=0, heading_to=20),
            crop=_crop((40, 150, 60)),
            annotations=(ViewObject(name="chair", box=(20, 15, 50, 45), heading=10.0),),
        ),
    }
    for key, inp in inputs.items():
        a, b = ROLES[key].call(inp), ROLES[key].call(inp)
        assert a == b, key
    assert ROLES["decider"].invoke(inputs["decider"]) == offline_roles()["decider"].invoke(inputs["decider"])


def _rooms(name: str, *headings: float) -> tuple[ViewObject, ...]:
    return tuple(ViewObject(name=name, heading=h) for h in headings)


def test_decider_wants_the_target_in_the_room_the_instruction_names():
    sink = (ViewObject(name="sink", heading=10.0, distance=1.5),)
    instruction = "Go to the bathroom and clean the sink."
    in_kitchen = _decide(
        instruction, [_dc("W5", 0.0, 0.5, 0.5)], step=4, objects=sink + _rooms("kitchen", -135, -45, 45)
    )
    assert in_kitchen.action == "move"
    in_bathroom = _decide(
        instruction, [_dc("W5", 0.0, 0.5, 0.5)], step=4, objects=sink + _rooms("bathroom", -135, -45, 45)
    )
    assert in_bathroom.action == "stop"


def test_a_route_waits_for_the_target_room_only_when_the_environment_names_rooms():
    """A caption room does not hold back a route's stop at its target; the environment's room does."""
    from profocus_graph.roles.offline.situation import situation

    sink = (ViewObject(name="sink", heading=10.0, distance=1.5),)
    route = "Walk down the hall and turn left. Enter the bathroom and stop at the sink."
    kitchen = sink + _rooms("kitchen", -135, -45, 45)  # captions read the room as a kitchen
    go = [_dc("W5", 0.0, 0.5, 0.5)]
    assert situation(route, kitchen, (), (), 5).search is False  # a route, not an object search
    assert situation(route, kitchen, (), (), 5).evidence.room == "kitchen"
    d = _decide(route, go, step=5, objects=kitchen)
    assert d.action == "stop" and "the sink is here" in d.reason
    assert _decide(route, go, step=5, objects=kitchen, room="kitchen").action == "move"
    assert _decide(route, go, step=5, objects=kitchen, room="bathroom").action == "stop"
    # caption_room_veto: the captions' room holds the stop back too (the roles before 2026-12-22)
    veto = offline_roles(caption_room_veto=True)
    assert _decide(route, go, step=5, objects=kitchen, roles=veto).action == "move"
    assert _decide(route, go, step=5, objects=sink + _rooms("bathroom", -135, -45, 45), roles=veto).action == "stop"


def test_decider_discounts_a_neighbour_it_already_passed_over():
    old = DecisionCandidate(
        waypoint="vp-a", label="W2", heading=5.0, distance=2.0, semantic_value=0.7, score=0.5, path=("W0", "W2")
    )  # a child of the start, seen from there already
    new = DecisionCandidate(
        waypoint="vp-b", label="W4", heading=40.0, distance=2.0, semantic_value=0.75, score=0.5, path=("W0", "W1", "W4")
    )  # discovered here, at W1
    traj = (StepSummary(step=0, waypoint="vp0", label="W0", turn=0.0),)
    assert _decide("Walk forward to the sofa.", [old], step=1, trajectory=traj).waypoint == "W2"
    d = _decide("Walk forward to the sofa.", [old, new], step=1, trajectory=traj)
    assert (d.action, d.waypoint) == ("move", "W4")  # W2 re-valued: 0.74 − 0.15 stale; W4: this step's 0.75


def test_decider_steps_next_to_a_confirmed_target_before_stopping():
    seen = QueryAnswer(
        query="q",
        region=None,
        answer="",
        objects=(ViewObject(name="chair", heading=0.0, distance=2.4, attributes=("red", "fabric")),),
    )
    objects = (ViewObject(name="chair", heading=0.0, distance=2.4),)
    inp = DecideInput(
        instruction="Turn left. Stop next to the red fabric chair.",
        trajectory_caption="",
        current_context="",
        candidates=(_dc("W3", 5.0, 0.5, 0.5), _dc("W4", 120.0, 0.5, 0.5)),
        step=2,
        trajectory=(_step(0), _step(1)),
        objects=objects,
        answers=(seen,),
    )
    d = ROLES["decider"].invoke(inp)
    assert (d.action, d.waypoint) == ("move", "W3")  # 2 m towards the chair leaves it ~0.4 m away
    far = inp.model_copy(update={"candidates": (_dc("W4", 120.0, 0.5, 0.5),)})
    assert ROLES["decider"].invoke(far).action == "stop"


# --------------------------------------------------------------------------- rooms and stairs
def test_an_object_within_reach_ends_its_clause_with_the_next_move_a_room_at_once():
    from profocus_graph.roles.offline.situation import situation

    text = "Walk down the hallway and up the stairs to the sofa. Turn left and walk into the kitchen. Stop by the sink."
    sofa = (ViewObject(name="sofa", heading=10.0, distance=2.0),)
    # the sofa 2 m ahead at step 1: still walking to it, so the turn left is not yet in force
    assert situation(text, sofa, (), (_step(0),), 1).progress.clause == 0
    # the move from there reached it: the turn clause is in force at step 2
    assert situation(text, (), (), (_step(0), _step(1, objects=sofa)), 2).progress.clause == 1
    # the last clause that moves still ends where its object is seen (the stop reads it there)
    last = "Turn left and walk to the sofa. Stop."
    assert situation(last, sofa, (), (_step(0, turn=-90.0),), 1).progress.in_final
    # a room the environment says the agent is in ends the clause at once
    room = "Walk into the kitchen. Turn left and stop by the sink."
    assert situation(room, (), (), (_step(0),), 1, room="kitchen").progress.clause == 1


def test_entering_a_room_is_confirmed_on_arrival_when_the_environment_names_it():
    from profocus_graph.roles.offline.situation import situation

    text = "Walk down the hallway into the kitchen. Turn left and stop by the sink."
    blind = situation(text, (), (), (_step(0),), 1)
    told = situation(text, (), (), (_step(0),), 1, room="kitchen")
    assert blind.progress.clause == 0  # without the room the clause is still "walk into the kitchen"
    assert told.progress.clause == 1  # with it, "enter the kitchen" is done on entering


def test_no_clause_that_moves_is_done_where_the_episode_starts():
    from profocus_graph.roles.offline.situation import situation

    text = "Walk down the stairs. Turn left and stop by the sofa."
    stairs = (ViewObject(name="stairs", heading=0.0, distance=1.0),)
    assert situation(text, stairs, (), (), 0).progress.clause == 0  # at the start: not yet walked down
    # one move later, stairs within reach are ahead: the clause ends with the move that leaves here
    assert situation(text, stairs, (), (_step(0),), 1).progress.clause == 0
    assert situation(text, (), (), (_step(0),), 1).progress.clause == 0
    assert situation(text, (), (), (_step(0), _step(1, objects=stairs)), 2).progress.clause == 1
    assert situation(text, (), (), (_step(0, objects=stairs),), 1).progress.clause > 0
    # a clause that only turns is still read at the start
    assert situation("Turn left. Walk to the sofa.", (), (), (), 0).progress.clause == 0


def test_leaving_a_room_for_another_is_done_in_the_other():
    from profocus_graph.roles.offline.situation import situation

    text = "Leave the kitchen for the hallway. Turn left and stop by the sink."
    traj = (StepSummary(step=0, waypoint="vp0", label="W0", turn=0.0, room="kitchen"),)
    assert situation(text, (), (), traj, 1, room="kitchen").progress.clause == 0
    assert situation(text, (), (), traj, 1, room="hallway").progress.clause == 1


def test_at_the_top_of_the_stairs_means_no_neighbour_climbs_any_more():
    text = "Walk up the stairs and stop at the top of the stairs."
    stairs = (ViewObject(name="stairs", heading=0.0, distance=1.0),)
    climbing = DecisionCandidate(waypoint="up", label="W5", heading=10.0, elevation=25.0, distance=1.5)
    level = DecisionCandidate(waypoint="flat", label="W6", heading=-90.0, elevation=0.0, distance=2.0)
    d = _decide(text, [level, climbing], step=4, objects=stairs)
    assert (d.action, d.waypoint) == ("move", "W5") and "stairs go on up" in d.reason
    assert _decide(text, [level], step=4, objects=stairs).action == "stop"
