"""The goal of an object search (REVERIE style), on hand-written instructions, and how names match it."""

from __future__ import annotations

import pytest

from profocus_graph.roles.offline.goal import Phrase, name_match, parse_goal, singular
from profocus_graph.roles.offline.situation import situation


def _goal(text: str):
    g = parse_goal(text)
    t = g.target
    return (g.task, t.text if t else None, t.head if t else None, g.room, g.whole.head if g.whole else None)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("Go to the bathroom on level 2 and clean the sink", ("clean", "sink", "sink", "bathroom", None)),
        (
            "Bring me the picture that is laying flat on the dresser from the bedroom",
            ("bring", "picture", "picture", "bedroom", None),
        ),
        (
            "Please turn off the lamp at the bottom of the stairs on level 1 in the hallway",
            ("turn", "lamp", "lamp", "hallway", None),
        ),
        (
            "Go to the office and fix the castors on the chair on the left",
            ("fix", "castors", "castor", "office", "chair"),
        ),
        (
            "Go to the bathroom and open up the sink's stopper",
            ("open", "sink's stopper", "stopper", "bathroom", "sink"),
        ),
        (
            "Empty the clothes out of the dryer in the laundry room",
            ("empty", "clothes", "clothes", "laundry room", None),
        ),
        (
            "Go to the kitchen and pick up the blue wooden chair",
            ("pick", "blue wooden chair", "chair", "kitchen", None),
        ),
        (
            "Go to the closet and remove all of the shoes",
            ("remove", "shoes", "shoe", None, None),
        ),  # a closet is furniture
        ("Go to the lounge and sit on the armchair", ("sit", "armchair", "armchair", "lounge", None)),
        (
            "Go to the bathroom and turn on the toilet paper dispenser",
            ("turn", "toilet paper dispenser", "dispenser", "bathroom", None),
        ),
    ],
)
def test_task_verb_target_room_and_whole(text, expected):
    assert _goal(text) == expected


def test_attributes_and_modifiers_of_the_target():
    t = parse_goal("Go to the office and pull out the black leather office chair").target
    assert (t.colour, t.material, t.modifiers, t.head) == ("black", "leather", ("office",), "chair")


def test_no_task_verb_falls_back_to_the_last_object_noun():
    g = parse_goal("Go to the lounge with the blue chair")
    assert g.task is None and g.fallback and g.target.head == "chair" and g.room == "lounge"


def test_route_phrases_are_not_targets():
    assert parse_goal("Walk down the hall and make a sharp left.").target is None
    assert parse_goal("Make your way to the kitchen.").target is None
    assert parse_goal("Go to the bathroom and make sure the light is on").task is None


def test_going_upstairs_or_downstairs():
    assert parse_goal("Go upstairs to the bedroom and make the bed").vertical == "up"
    assert parse_goal("Go downstairs and water the plant").vertical == "down"
    assert parse_goal("Go to the den and water the plant").vertical is None


def test_singular_forms():
    assert [singular(w) for w in ("toiletries", "shelves", "boxes", "glasses", "clothes", "chairs", "bus")] == [
        "toiletry",
        "shelf",
        "box",
        "glass",
        "clothes",
        "chair",
        "bus",
    ]


@pytest.mark.parametrize(
    ("phrase", "name", "value"),
    [
        (Phrase(text="chair", head="chair"), "office chair", 1.0),
        (Phrase(text="dining chair", head="chair", modifiers=("dining",)), "office chair", 0.8),
        (Phrase(text="dining chair", head="chair", modifiers=("dining",)), "dining chair", 1.0),
        (Phrase(text="toilet", head="toilet"), "toilet paper", 0.0),  # the head of the name is paper
        (Phrase(text="couch", head="couch"), "sofa", 0.9),  # one canonical category
        (Phrase(text="lamp", head="lamp"), "light", 0.5),  # related categories
        (Phrase(text="toiletries", head="toiletry"), "toiletry", 1.0),
        (Phrase(text="cabinet", head="cabinet"), "bath#cabinet", 1.0),
        (Phrase(text="towel", head="towel"), "mirror", 0.0),
    ],
)
def test_name_match(phrase, name, value):
    assert name_match(phrase, name) == value


def test_search_or_route():
    search = "Go to the bathroom and clean the sink."
    route = "Walk past the sofa and turn left. Walk down the hall and stop at the sink."
    assert situation(search, (), (), (), 0).search
    assert not situation(route, (), (), (), 0).search
    assert not situation("Walk past the table and stop at the chair.", (), (), (), 0).search
    assert situation("Go to the lounge with the blue chair", (), (), (), 0).search  # one clause, an object
