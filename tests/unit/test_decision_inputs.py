"""The decision inputs that are not whole prompts: w/o BD-MCTS's candidate set and order."""

from __future__ import annotations

import asyncio

from langgraph.store.memory import InMemoryStore

from profocus_graph.context import Context
from profocus_graph.nodes._common import label_order
from profocus_graph.nodes._decide_inputs import prepare
from profocus_graph.prompts import PromptLibrary


def test_labels_sort_by_their_number():
    assert sorted(["W10", "W2", "W1", "place", "W0"], key=label_order) == ["W0", "W1", "W2", "W10", "place"]


def test_without_bd_mcts_every_discovered_unvisited_waypoint_is_offered_in_label_order():
    tree = {
        "root": "a",
        "nodes": [
            {"id": "a", "parent": None, "q": 0.5, "n": 2, "visited": True},
            {"id": "b", "parent": "a", "q": 0.4, "n": 1, "visited": True},
            {"id": "c", "parent": "a", "q": 0.9, "n": 0, "visited": False},
            {"id": "d", "parent": "b", "q": 0.2, "n": 0, "visited": False},
            {"id": "e", "parent": "b", "q": 0.7, "n": 0, "visited": False},
        ],
    }
    state = {
        "instr_id": "ep",
        "instruction": "go",
        "step": 1,
        "viewpoint": "b",
        "visited": ["a", "b"],
        "labels": {"a": "W0", "b": "W1", "c": "W10", "d": "W2", "e": "W3"},
        "known_edges": [["a", "b", 2.0], ["a", "c", 1.0], ["b", "d", 2.0], ["b", "e", 3.0]],
        "candidates": [
            {"waypoint": "d", "label": "W2", "heading": -30.0, "distance": 2.0, "elevation": 0.0},
            {"waypoint": "e", "label": "W3", "heading": 40.0, "distance": 3.0, "elevation": 0.0},
            {"waypoint": "a", "label": "W0", "heading": 180.0, "distance": 2.0, "elevation": 0.0},
        ],
        "tree": tree,
        "top_k": [],
    }
    prep = asyncio.run(prepare(state, Context(reasoning="all-candidates"), InMemoryStore()))
    cands = prep.input.candidates
    assert [c.label for c in cands] == ["W2", "W3", "W10"]  # numeric, not "W10" < "W2"
    by = {c.label: c for c in cands}
    assert by["W10"].distance == 3.0 and not by["W10"].adjacent and by["W10"].path == ("W0", "W10")
    assert by["W2"].heading == -30.0 and by["W2"].semantic_value == 0.2 and by["W2"].path == ("W0", "W1", "W2")
    assert all(c.score is None and c.path_value is None for c in cands)  # nothing from the search
    assert prep.input.start_hops is None  # no trajectory in this state: the start is not known


def test_the_decision_is_told_how_many_observed_edges_lie_between_the_start_and_here():
    state = {
        "instr_id": "ep",
        "instruction": "go",
        "step": 2,
        "viewpoint": "b",
        "visited": ["c", "a", "b"],
        "trajectory": ["c", "a", "b"],
        "labels": {"a": "W1", "b": "W2", "c": "W0", "d": "W3"},
        # c-a-b is two edges; the 9 m edge c-b was seen too, and is the fewest edges
        "known_edges": [["a", "b", 2.0], ["a", "c", 1.0], ["b", "c", 9.0], ["b", "d", 2.0]],
        "candidates": [{"waypoint": "d", "label": "W3", "heading": 0.0, "distance": 2.0, "elevation": 0.0}],
        "tree": {"root": "c", "nodes": []},
        "top_k": [],
    }
    prep = asyncio.run(prepare(state, Context(reasoning="all-candidates"), InMemoryStore()))
    assert prep.input.start_hops == 1
    assert {c.label: c.start_hops for c in prep.input.candidates} == {"W3": 2}  # c-b-d
    state["known_edges"] = state["known_edges"][:2] + state["known_edges"][3:]
    prep = asyncio.run(prepare(state, Context(reasoning="all-candidates"), InMemoryStore()))
    assert prep.input.start_hops == 2
    assert {c.label: c.start_hops for c in prep.input.candidates} == {"W3": 3}  # c-a-b-d
    # ProFocus's top-k candidates carry the count too
    state["top_k"] = [
        {"viewpoint": "d", "path": ["c", "a", "b", "d"], "distance": 2.0, "q": 0.6, "v_path": 0.5, "score": 0.4}
    ]
    prep = asyncio.run(prepare(state, Context(reasoning="bd-mcts"), InMemoryStore()))
    assert [(c.label, c.start_hops) for c in prep.input.candidates] == [("W3", 3)]
    assert prep.input.start_hops == 2


def test_no_decision_prompt_cites_the_wrong_equation():
    lib = PromptLibrary()
    for pid in ("decider/decide", "decider/all_candidates", "decider/navgpt", "decider/mapgpt"):
        p = lib.get(pid)
        assert "Eq. 12" not in p.description and "Eq. 12" not in p.source.read_text(encoding="utf-8"), p.ref
    assert lib.get("decider/decide").description.startswith("Eq. 13")
