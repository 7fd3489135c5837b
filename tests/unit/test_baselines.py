"""The NavGPT- and MapGPT-style text builders, on hand numbers."""

from __future__ import annotations

import pytest

from profocus_graph.baselines import mapgpt as mg
from profocus_graph.baselines import navgpt as ng


# --------------------------------------------------------------------------- NavGPT
@pytest.mark.parametrize(
    "heading, sector",
    [(0.0, 0), (22.4, 0), (22.5, 1), (67.4, 1), (180.0, 4), (337.4, 7), (337.5, 0), (359.9, 0), (-10.0, 0)],
)
def test_sectors_are_centred_on_45_i_and_wrap_mod_8(heading, sector):
    # NavGPT's own rule gives 8 for 337.5 ≤ H < 360 and never shows those candidates; here it wraps to 0
    assert ng.sector_of(heading) == sector


def test_angles_are_worded_left_or_right_with_two_decimals():
    assert ng.left_right(-32.5) == "left 32.50" and ng.left_right(12.5) == "right 12.50"
    assert ng.left_right(0.0) == "right 0.00" and ng.left_right(190.0) == "left 170.00"


def test_direction_block_names_directions_from_the_heading_and_files_things_by_absolute_sector():
    texts = [f"text {i}" for i in range(8)]
    objects = [ng.Seen("chair", 100.0, 1.234), ng.Seen("chair", 80.0, 2.0), ng.Seen("sofa", 350.0, 2.5)]
    navigable = [ng.Seen("W3", 345.0, 2.04), ng.Seen("W1", 10.0, 1.5)]
    block = ng.direction_block(10.0, texts, objects, navigable)
    assert len(block) == 8
    # heading 10°: Front is sector 0 (−22.5…22.5), its range relative to 10° is left 32.50 … right 12.50
    assert block[0] == (
        "Front, range (left 32.50 to right 12.50):\n'text 0'\n"
        "Front Objects in 3m: {'sofa': 'left 20.00, 2.50m'}\n"
        "Front Navigable Viewpoints: {'W3': 'left 25.00, 2.04m', 'W1': 'right 0.00, 1.50m'}"
    )
    # both chairs lie in sector 2 (67.5…112.5): the second of a name is numbered, in angle order
    assert block[2] == (
        "Right, range (right 57.50 to right 102.50):\n'text 2'\n"
        "Right Objects in 3m: {'chair': 'right 70.00, 2.00m', 'chair 2': 'right 90.00, 1.23m'}\n"
        "Right Navigable Viewpoints: None"
    )
    assert block[4].startswith("Rear, range (right 147.50 to left 167.50):\n'text 4'")
    assert [b.split(",")[0] for b in block] == list(ng.DIRECTIONS)
    with pytest.raises(ValueError, match="need 8 sector texts"):
        ng.direction_block(0.0, texts[:3], [], [])


def test_direction_block_starts_front_at_the_sector_holding_the_heading():
    block = ng.direction_block(200.0, [f"t{i}" for i in range(8)], [], [])
    assert block[0].startswith("Front, range (left 42.50 to right 2.50):\n't4'")  # 200° lies in sector 4
    assert block[1].startswith("Front Right, range (right 2.50 to right 47.50):\n't5'")
    assert "(no description)" in ng.direction_block(0.0, [""] * 8, [], [])[0]


def test_history_entries_name_the_turn_normalised_and_the_scene():
    assert ng.start_entry("W0", "hallway with a lamp.") == (
        "Navigation has started; no action has been taken yet.\n"
        "Current viewpoint W0: the scene from the viewpoint is a hallway with a lamp."
    )
    # from 350° to 20°: NavGPT would print −330; the turn is 30° to the right
    assert ng.move_entry(350.0, 20.0, "W2", None, "a kitchen.") == (
        "Turned 30.00 degrees, from heading left 10.00 to right 20.00.\nCurrent viewpoint W2: ahead of it, a kitchen."
    )
    assert ng.move_entry(0.0, 0.0, "W2", None).endswith("Current viewpoint W2: the scene is not described.")


def test_scratchpad_keeps_thoughts_verbatim_and_drops_whole_old_steps_to_fit():
    moves = [ng.Move(f"thought {i}", f"move to W{i}", f"result {i}") for i in range(1, 4)]
    full = ng.scratchpad("START", moves, budget=10_000)
    assert full == (
        "START\nThought: thought 1\nAction: move to W1\nObservation: result 1\n"
        "Thought: thought 2\nAction: move to W2\nObservation: result 2\n"
        "Thought: thought 3\nAction: move to W3"
    )
    cut = ng.scratchpad("START", moves, budget=len(full) - 5)
    assert (
        cut.startswith("START\n(earlier steps omitted)\nThought: thought 2")
        and "thought 1" not in cut
        and "thought 2" in cut
    )
    tiny = ng.scratchpad("START", moves, budget=0, current="x" * 100)
    assert tiny.endswith("Thought: thought 3\nAction: move to W3") and "thought 2" not in tiny


# --------------------------------------------------------------------------- MapGPT
@pytest.mark.parametrize(
    "heading, elevation, view",
    [(0.0, 0.0, (0.0, 0.0)), (14.9, -14.0, (0.0, 0.0)), (15.1, -16.0, (30.0, -30.0)), (352.0, 40.0, (0.0, 30.0))],
)
def test_the_view_of_a_place_is_the_nearest_of_the_36_discrete_views(heading, elevation, view):
    assert mg.view_direction(heading, elevation) == view


@pytest.mark.parametrize(
    "view, elevation, agent, word",
    [
        (30.0, 0.0, 25.0, "go forward"),
        (30.0, 0.0, 10.0, "turn right"),
        (300.0, 0.0, 10.0, "turn left"),
        (200.0, 0.0, 10.0, "turn around"),
        (100.0, 0.0, 10.0, "turn right"),  # 90° exactly is still a right turn
        (0.0, 30.0, 0.0, "go up"),
        (0.0, -30.0, 0.0, "go down"),
    ],
)
def test_action_words(view, elevation, agent, word):
    assert mg.action_word(view, elevation, agent) == word


def test_places_are_numbered_from_the_start_in_order_of_first_sight():
    first = mg.number_places("s", ["a", "b"], {})
    assert first == {"s": 0, "a": 1, "b": 2}
    assert mg.number_places("s", ["c", "a", "d"], first) == {"s": 0, "a": 1, "b": 2, "c": 3, "d": 4}


def test_map_supplementary_trajectory_and_history_lines():
    places = {"s": 0, "a": 1, "b": 2, "c": 3, "d": 4}
    adjacency = {"s": ["a", "b"], "a": ["s", "c", "d"]}
    assert mg.map_lines(["s", "a", "s", "a"], adjacency, places) == [
        "Place 0 connects to Places 1, 2.",
        "Place 1 connects to Places 0, 3, 4.",
    ]
    assert mg.supplementary(places, ["s", "a"], ["c"]) == ["Place 2 (Image 2)", "Place 4 (Image 4)"]
    assert mg.supplementary({"s": 0}, ["s"], []) == ["Nothing yet."]
    assert mg.trajectory_text(["s", "a", "s", "a"], places) == "Place 0 1 0 1"
    assert mg.history_text(["turn left to Place 1 (Image 1)", "go forward to Place 3 (Image 3)"]) == (
        "step 0: turn left to Place 1 (Image 1), step 1: go forward to Place 3 (Image 3)"
    )
    assert mg.history_text([]) == mg.START_HISTORY
    assert mg.option_text("turn around", 0, has_image=False) == "turn around to Place 0"
    assert round(mg.VIEW_HFOV, 1) == 75.2
