"""Instruction parsing of the offline roles, on hand-written R2R-style sentences."""

from __future__ import annotations

from profocus_graph.roles.offline.instructions import parse_instruction


def _summary(text: str):
    return [(c.text, c.direction, c.vertical, c.relation, c.stop) for c in parse_instruction(text).clauses]


def test_clauses_split_at_sentences_commas_and_then():
    p = parse_instruction("Leave the office and turn right. Walk along the corridor, then stop at the glass door.")
    assert [c.text for c in p.clauses] == [
        "leave the office",
        "turn right",
        "walk along the corridor",
        "stop at the glass door",
    ]


def test_direction_cues():
    assert _summary("Turn left. Make a right. Bear left. Veer slightly right. Go straight ahead. Turn around.") == [
        ("turn left", "left", None, None, False),
        ("make a right", "right", None, None, False),
        ("bear left", "slight left", None, None, False),
        ("veer slightly right", "slight right", None, None, False),
        ("go straight ahead", "straight", None, None, False),
        ("turn around", "around", None, None, False),
    ]


def test_a_landmarks_side_is_a_side_cue_not_a_turn():
    (c,) = parse_instruction("Walk to the door on your left.").clauses
    assert c.direction is None and c.side == "left"
    assert c.landmarks[0].category == "door" and c.landmarks[0].side == "left"


def test_stairs_up_and_down_but_not_down_the_hall():
    up, down, hall = parse_instruction("Climb up the stairs. Go downstairs. Walk down the hall.").clauses
    assert (up.vertical, down.vertical, hall.vertical) == ("up", "down", None)
    assert [lm.category for lm in hall.landmarks] == ["hallway"]


def test_landmarks_carry_colour_material_ordinal_and_room_qualifier():
    p = parse_instruction("Pass the second red leather couch, then wait by the bathroom door.")
    passed, stop = p.clauses
    (sofa,) = passed.landmarks
    assert (sofa.category, sofa.colour, sofa.material, sofa.ordinal, sofa.text) == (
        "sofa",
        "red",
        "leather",
        2,
        "second red leather couch",
    )
    assert passed.relation == "past"
    (door,) = stop.landmarks
    assert (door.category, door.qualifiers) == ("door", ("bathroom",))
    assert stop.stop and stop.relation == "at"


def test_rooms_and_relations():
    exit_, enter = parse_instruction("Exit the kitchen. Go through the doorway into the dining room.").clauses
    assert exit_.relation == "exit" and exit_.landmarks[0].room and exit_.landmarks[0].category == "kitchen"
    assert enter.relation == "enter"
    assert [lm.category for lm in enter.landmarks] == ["door", "dining room"]


def test_stop_target_is_the_stop_clause_landmark():
    p = parse_instruction("Turn left and walk past the piano. Stop next to the white wooden table.")
    t = p.stop_target
    assert (t.category, t.attributes) == ("table", ("white", "wooden"))


def test_stop_target_without_a_stop_landmark_is_the_last_one_not_passed_or_left():
    p = parse_instruction("Leave the bedroom, walk towards the fireplace and past the lamp. Wait there.")
    assert p.stop_target.category == "fireplace"


def test_budgets_give_the_expected_route_length():
    p = parse_instruction("Turn left. Walk down the hallway. Go up the stairs. Walk past the plant. Stop.")
    assert [c.budget for c in p.clauses] == [0.5, 2.0, 3.0, 0.5, 0.0]
    assert p.expected_moves == 6.0


def test_empty_and_nonsense_instructions():
    assert parse_instruction("").empty
    p = parse_instruction("Lorem ipsum.")
    assert not p.empty and p.stop_target is None and p.landmarks == ()


def test_parsing_is_deterministic():
    text = "Walk out of the bathroom, turn right and stop by the blue vase."
    assert parse_instruction(text) == parse_instruction(text)
    parse_instruction.cache_clear()
    assert parse_instruction(text).clauses == parse_instruction(text + "").clauses


def test_two_routes_joined_read_as_one_route_with_the_first_stop_a_waypoint():
    first, second = (
        "Walk down the hall and stop at the door. ",
        "Turn left and walk into the kitchen. Wait by the sink. ",
    )
    alone, joined = parse_instruction(first), parse_instruction(first + second)  # R4R joins them as written
    assert alone.clauses[-1].stop and alone.stop_target.category == "door"
    assert [c.stop for c in joined.clauses] == [False, False, False, False, True]
    assert joined.stop_target.category == "sink"
    # the first route's stop takes moves like any clause, so the route's progress passes it
    assert joined.clauses[1].budget > 0 and joined.clauses[1].relation == "at"
    assert joined.expected_moves > alone.expected_moves + 1


def test_a_route_ending_with_stop_clauses_keeps_them():
    p = parse_instruction("Go up the stairs. Stop at the top. Wait there.")
    assert [c.stop for c in p.clauses] == [False, True, True]


def test_a_stop_before_a_last_clause_that_both_moves_and_stops_is_a_waypoint():
    p = parse_instruction("Exit the room. Stay there. Walk straight to the stop sign.")  # the last moves and stops
    assert [(c.stop, c.budget > 0) for c in p.clauses] == [(False, True), (False, True), (True, True)]


def test_an_opening_that_says_which_way_the_agent_faces_is_a_frame_not_a_clause():
    cases = {
        "Facing the sink, go left. Stop at the door.": ("sink", 0.0, "go left"),
        "While facing the sofa turn left and walk past the statue.": ("sofa", 0.0, "turn left"),
        "With the windows on your left, walk through the room.": ("windows", 90.0, "walk through the room"),
        "With the table to your right walk forward.": ("table", -90.0, "walk forward"),
        "With the window behind you and a wall to your right, move forward.": ("window", 180.0, "move forward"),
        "With your back to the bed, walk out of the room.": ("bed", 180.0, "walk out of the room"),
        "Stand so the patio is behind you and walk past the table.": ("patio", 180.0, "walk past the table"),
        "Turn so the stairs are to your right, then go through the doorway.": (
            "stairs",
            -90.0,
            "go through the doorway",
        ),
        "Stand with the door behind you and go up the stairs.": ("door", 180.0, "go up the stairs"),
    }
    for text, (landmark, forward, first) in cases.items():
        p = parse_instruction(text)
        assert p.anchor is not None, text
        assert (p.anchor.landmark.text, p.anchor.forward, p.clauses[0].text) == (landmark, forward, first), text
    # walking away from a landmark keeps its clause, with the landmark behind and not a landmark to go to
    p = parse_instruction("Walk away from the bookshelf and straight past the stairs. Stop at the door.")
    assert (p.anchor.landmark.category, p.anchor.forward) == ("bookshelf", 180.0)
    assert [lm.category for lm in p.clauses[0].landmarks] == ["stairs"]
    later = parse_instruction("Walk to the sofa, then walk away from the sofa to the door.")
    assert later.anchor is None and [lm.category for c in later.clauses for lm in c.landmarks] == ["sofa", "door"]
    # no frame: a landmark placed mid-route, an opening with no landmark, or the reading turned off
    from profocus_graph.roles.offline.settings import DEFAULT

    for text in ("Walk past the sofa on your left.", "With care, walk to the door.", "Turn left and face the stairs."):
        assert parse_instruction(text).anchor is None, text
    off = parse_instruction("Facing the sink, go left.", DEFAULT.with_(facing_frame=False))
    assert off.anchor is None and off.clauses[0].text == "facing the sink"
