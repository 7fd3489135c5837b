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


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        # a position superlative is not part of the name
        ("Bring me the rightmost cushion on the sofa", ("bring", "cushion", "cushion", None, None)),
        ("Bring me the right-most furthest towel in the room", ("bring", "towel", "towel", None, None)),
        # atop / towards / wait end the phrase
        ("Pick up the round picture atop the dresser", ("pick", "picture", "picture", None, None)),
        ("Fold the towel towards the bottom rack", ("fold", "towel", "towel", None, None)),
        ("Flush the toilet wait 2 minutes and flush again", ("flush", "toilet", "toilet", None, None)),
        # the water or the tap of a sink: the sink is the whole to look for
        ("Turn on the water in the sink", ("turn", "water", "water", None, "sink")),
        ("Turn on the faucet of the sink", ("turn", "faucet", "faucet", None, "sink")),
        # press, scour, rehang act on their object; cut only with on / off
        ("Press the switch by the door", ("press", "switch", "switch", None, None)),
        ("Cut on the lamp in the bedroom", ("cut", "lamp", "lamp", "bedroom", None)),
        ("Cut through the kitchen and dust the lamp", ("dust", "lamp", "lamp", "kitchen", None)),
        # an adverb or *forward* ends the phrase; a roll of paper is looked for as the paper
        ("Wipe the coffee table completely", ("wipe", "coffee table", "table", None, None)),
        ("Move the tv stand forward", ("move", "tv stand", "stand", None, None)),
        ("Replace the roll of paper towel", ("replace", "roll", "roll", None, "towel")),
    ],
)
def test_target_phrase_boundaries_parts_and_verbs(text, expected):
    assert _goal(text) == expected


def test_attributes_and_modifiers_of_the_target():
    t = parse_goal("Go to the office and pull out the black leather office chair").target
    assert (t.colour, t.material, t.modifiers, t.head) == ("black", "leather", ("office",), "chair")


def test_two_colours_joined_by_and_describe_one_object_of_no_one_colour():
    t = parse_goal("Go to the bedroom closet and pick up the grey and white box").target
    assert (t.head, t.colour) == ("box", None)
    t = parse_goal("Go to the family room and pick up the blue and cream colored pillow on the couch").target
    assert (t.head, t.colour) == ("pillow", None)
    t = parse_goal("Go to the kitchen and wipe the wooden and white table").target
    assert (t.head, t.colour, t.material) == ("table", "white", "wooden")


def test_a_corner_position_is_not_the_object_and_a_frame_belongs_to_its_picture():
    # *top left* / *far right* say where the object is: neither the object nor a turn
    assert parse_goal("Go to the hallway and take the top right painting down").target.head == "painting"
    assert parse_goal("Go to the lounge and look at the bottom left picture on the wall").target.head == "picture"
    assert parse_goal("Go to the bathroom and clean the far left sink").target.head == "sink"
    # a frame is a part: the picture it frames is looked for too
    assert parse_goal("Go to the bathroom and remove the lower picture frame").whole.head == "picture"
    # a position modifier is not the whole; the phrase after *of* / *to* is, when it names an object
    assert parse_goal("Go to the bedroom and open the top drawer of the dresser").whole.head == "dresser"
    assert parse_goal("Go to the bathroom on the first floor and open the lid to the toilet").whole.head == "toilet"
    assert parse_goal("Go to the bathroom and clean the shelf in the bathroom").whole is None  # a room is no whole
    assert parse_goal("Take a right at the top left of the stairs").task is None


def test_there_is_introduces_the_object_of_an_instruction_without_a_task_verb():
    g = parse_goal(
        "In the laundryroom there is a picture on the countertop to the left of the washing machine Put it in the living room"
    )
    assert (g.target.head, g.task, g.fallback) == ("picture", None, True)
    g = parse_goal("In the bedroom there are several pillows on the bed Select the one at the back right")
    assert g.target.head == "pillow"
    # a task verb still comes first
    g = parse_goal("There is a chair in the office Please bring me the blue pillow on it")
    assert (g.task, g.target.head) == ("bring", "pillow")
    # mid-sentence, *bring me the …* acts on what follows *me*
    g = parse_goal("Go to the living room and there is a couch with pillows plese bring me the small black pillow")
    assert (g.task, g.target.head, g.target.colour) == ("bring", "pillow", "black")
    assert parse_goal("Go to the family room and select the striped pillow").task == "select"


def test_no_task_verb_falls_back_to_the_last_object_noun():
    g = parse_goal("Go to the lounge with the blue chair")
    assert g.task is None and g.fallback and g.target.head == "chair" and g.room == "lounge"


def test_route_phrases_are_not_targets():
    assert parse_goal("Walk down the hall and make a sharp left.").target is None
    assert parse_goal("Make your way to the kitchen.").target is None
    # a size word may start a target phrase (*the furthest towel*), a turn's *left* / *right* not
    assert parse_goal("Take a right past the guitar and go to the bathroom.").task is None
    assert parse_goal("Take the furthest towel").target.head == "towel"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("Go to the bathroom and make sure that the light is on", ("make", "light")),
        ("Journey to the bathroom on level 1 and check if the toilet needs to be flushed", ("check", "toilet")),
        (
            "Go to the laundry room and check to make sure that the washing machine is empty",
            ("check", "washing machine"),
        ),
        # a quantity read off a thing is not the thing
        ("Go to the kitchen and make sure the time on the wall clock is correct", ("make", "clock")),
        ("Go to the entryway and check if there is anything on top of the banister", ("check", "banister")),
        ("Go to the patio kitchen and make sure that the extractor is turned off", ("make", "extractor")),
        # the particle after the object: *turn the sink on*
        ("Go to the kitchen on level 1 and turn the sink on", ("turn", "sink")),
        ("Go to the lobby on level 1 and activate the switch", ("activate", "switch")),
    ],
)
def test_a_check_or_a_late_particle_names_the_object(text, expected):
    g = parse_goal(text)
    assert (g.task, g.target.text if g.target else None) == expected
    assert situation(text, (), (), (), 0).search


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        # no *and* or stop between the room and the task: the verb is mid-sentence
        ("In the left most bedroom on the second floor clean the picture closest to the door", ("clean", "picture")),
        (
            "Go into the bedroom with a backgammon board and muscle shoals picture Remove the chair to the left of the table",
            ("remove", "chair"),
        ),
        (
            "Go to the bathroom on the second floor with 2 sinks and take a look at the picture closest to the door",
            ("look", "picture"),
        ),
    ],
)
def test_a_task_verb_mid_sentence_acts_on_the_object_phrase_after_it(text, expected):
    g = parse_goal(text)
    assert (g.task, g.target.text if g.target else None, g.fallback) == (*expected, False)
    assert situation(text, (), (), (), 0).search


def test_mid_sentence_only_a_determiner_and_a_known_noun_make_a_task():
    # *take a hard left* names no noun of the vocabulary; *the top* is a part, not an object
    g = parse_goal("Walk past the sofa where the rug is, take a hard left and stop at the plant.")
    assert g.task is None and g.fallback and g.target.head == "plant"
    g = parse_goal("Go up the steps on your right. When you get the top turn right and stop.")
    assert g.task is None
    # a clause start still comes first: a verb after *then* wins over an earlier mid-sentence one
    g = parse_goal("Go to the bathroom that has the mirror water the plant then clean the sink")
    assert (g.task, g.target.head) == ("clean", "sink")


def test_checks_that_name_no_object_and_route_verbs_stay_routes():
    # *make sure to …* is an order, not a check
    assert not situation("Walk down the hall and make sure to stop at the door.", (), (), (), 0).search
    # R2R annotators write *Locate the stairs. Travel …*: a route, not a task
    assert not situation("Locate the stairs. Travel up the stairs to the second landing.", (), (), (), 0).search
    assert parse_goal("Turn right and walk across the kitchen.").task is None
    assert parse_goal("Turn back, walk past the green vase on the left.").task is None  # no object after *turn*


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
        (Phrase(text="ceiling", head="ceiling"), "celling", 1.0),  # one slip in seven letters
        (Phrase(text="barricade", head="barricade"), "baracade", 1.0),  # two in nine
        (Phrase(text="chair", head="chair"), "chain", 0.0),  # five letters: no slip allowed
        (Phrase(text="basket", head="basket"), "blanket", 0.0),  # two slips in six letters
        (Phrase(text="fire alarm", head="alarm", modifiers=("fire",)), "firealarm", 1.0),  # one compound
        (Phrase(text="light-switch", head="light-switch"), "light switch", 1.0),
        (Phrase(text="lightswitch", head="lightswitch"), "light switch", 1.0),
        (Phrase(text="cushion", head="cushion"), "pillow", 0.5),  # related categories
        (Phrase(text="bottle", head="bottle"), "bottle of soap", 1.0),  # a bottle of soap is a bottle
        (Phrase(text="soap", head="soap"), "bottle of soap", 0.0),
        (Phrase(text="sink", head="sink"), "washbasin", 0.9),  # one canonical category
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


def test_a_short_instruction_that_names_a_floor_and_never_stops_is_a_search():
    assert parse_goal("Go to the bathroom on level 2 and climb on top of the toilet").floor
    assert situation("Go to the bathroom on level 2 and climb on top of the toilet", (), (), (), 0).search
    assert situation("Go to the sink next to the laundryroom door in the level 2", (), (), (), 0).search
    # a floor in a route: a clause that stops, or more clauses than a search has
    assert not situation("Walk up the stairs to the second level and stop at the top.", (), (), (), 0).search
    route = "Go up the stairs to the top level. Then go to the bedroom on the left, and enter the walk in closet."
    assert not situation(route, (), (), (), 0).search
    assert not parse_goal("Go to the bathroom and clean the sink").floor
