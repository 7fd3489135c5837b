"""The memory bank M (eq. 8): what S_t keeps, how f_rec reconstructs τ from it, the retrieval budget,
and that every agent's path writes it."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest
from langgraph.store.memory import InMemoryStore

from profocus_graph.context import Context
from profocus_graph.contracts import ViewObject
from profocus_graph.errors import ConfigError
from profocus_graph.memory import MemoryBank, context_text, mentioned, objects_that_matter, trajectory_caption
from profocus_graph.nodes.remember import step_context
from tests.unit.scripted_roles import Script
from tests.unit.test_graph import run_episode
from tests.unit.tiny_world import TinyWorld


def run(coro):
    return asyncio.run(coro)


# --------------------------------------------------------------------------- S_t keeps the objects that matter
def test_objects_mentioned_by_the_instruction_or_a_query_come_first_then_the_nearest():
    objects = [
        ViewObject(name="lamp", heading=10.0, distance=1.0),
        ViewObject(name="sofa", heading=-40.0, distance=3.5),
        ViewObject(name="chair", heading=90.0, distance=None),
        ViewObject(name="coffee table", heading=5.0, distance=2.0),
        ViewObject(name="plant", heading=-5.0, distance=1.0),
    ]
    texts = ["Walk past the sofas and stop at the table.", "What colour is the chair?"]
    kept = objects_that_matter(objects, texts, budget=4)
    # mentioned (nearest first, unknown distance last): coffee table 2.0, sofa 3.5, chair ?;
    # then the rest: plant and lamp are both 1.0 m, the plant nearer straight ahead (5° < 10°); budget 4
    assert [o.name for o in kept] == ["coffee table", "sofa", "chair", "plant"]
    assert objects_that_matter(objects, texts, budget=0) == []


@pytest.mark.parametrize(
    "name, text, hit",
    [
        ("sofa", "the sofas", True),
        ("bench", "between the benches", True),
        ("shelf", "past the shelves", False),  # no irregular plurals: a miss, not a false hit
        ("coffee table", "go to the table", True),
        ("table", "the coffee table", True),
        ("glass", "a glass door", True),
        ("bathtub", "the bathroom", False),
        ("stairs", "up the stair", True),
    ],
)
def test_an_object_is_mentioned_by_its_head_noun(name, text, hit):
    from profocus_graph.memory import _words

    assert mentioned(name, _words(text)) is hit


def test_step_context_is_the_papers_s_t_with_where_and_what_could_be_chosen():
    world = TinyWorld()
    env = world.env()
    env.reset(world.episodes()[0].task())
    env.step("B")
    ctx = Context(env=env, memory_objects=2)
    state = {
        "instr_id": "t_0",
        "instruction": "Walk forward past the blue chair and stop at the grey sofa.",
        "step": 1,
        "viewpoint": "B",
        "heading": math.radians(-90.0),
        "labels": {"A": "W0", "B": "W1", "C": "W2", "D": "W3"},
        "trajectory": ["A", "B"],
        "trajectory_caption": "Step 0: at W0 in the hall, then went straight and went to W1. Now at W1.",
        "objects": [
            ViewObject(name="lamp", heading=120.0, distance=3.2).model_dump(),
            ViewObject(name="sofa", heading=20.0, distance=3.1, attributes=("grey",)).model_dump(),
            ViewObject(name="chair", heading=-60.0, distance=None, attributes=("blue",)).model_dump(),
        ],
        "query_history": [{"query": "Is the chair blue?", "region": None, "answer": "yes", "objects": ()}],
        "candidates": [
            {"waypoint": "C", "label": "W2", "heading": 90.0, "distance": 2.0, "elevation": 0.0},
            {"waypoint": "D", "label": "W3", "heading": 0.0, "distance": 2.0, "elevation": 0.0},
        ],
        "arrival": {"thought": "go on", "action": "move to W1"},
    }
    assert step_context(state, ctx) == {
        "step": 1,
        "viewpoint": "B",
        "label": "W1",
        "room": "hall",
        "heading": 270.0,
        "at": 1,
        "instruction": state["instruction"],
        "trajectory_caption": state["trajectory_caption"],
        # both the sofa (instruction) and the chair (instruction and query) are mentioned: the sofa is
        # nearer; the lamp is not mentioned and falls outside the budget of 2
        "objects": [
            {"name": "sofa", "heading": 20.0, "distance": 3.1, "attributes": ("grey",)},
            {"name": "chair", "heading": -60.0, "distance": None, "attributes": ("blue",)},
        ],
        "answers": [{"query": "Is the chair blue?", "answer": "yes"}],
        "candidates": [
            {"waypoint": "C", "label": "W2", "heading": 90.0, "distance": 2.0},
            {"waypoint": "D", "label": "W3", "heading": 0.0, "distance": 2.0},
        ],
        "summary": None,
        "directions": [],
        "arrival": {"thought": "go on", "action": "move to W1"},
    }


# --------------------------------------------------------------------------- f_rec
S0 = {
    "step": 0,
    "viewpoint": "A",
    "label": "W0",
    "room": "hall",
    "at": 0,
    "objects": [
        {"name": "sofa", "heading": -40.4, "distance": 2.345, "attributes": ("grey",)},
        {"name": "lamp", "heading": 170.0, "distance": None, "attributes": ()},
    ],
    "answers": [{"query": "What colour is the sofa?", "answer": "It is grey and quite large, with two cushions."}],
    "candidates": [{"waypoint": "B", "label": "W1", "heading": -35.0, "distance": 2.0}],
}
S1 = {
    "step": 1,
    "viewpoint": "B",
    "label": "W1",
    "room": None,
    "at": 1,
    "objects": [],
    "answers": [],
    "candidates": [{"waypoint": "C", "label": "W2", "heading": 100.0, "distance": 2.0}],
}
LABELS = {"A": "W0", "B": "W1", "C": "W2", "D": "W3"}


def test_f_rec_reconstructs_the_route_from_the_contexts_with_answers_and_passed_waypoints():
    caption = trajectory_caption([S0, S1], ["A", "B", "C", "D"], LABELS, max_objects=1, answer_chars=30)
    assert caption == (
        "Step 0: at W0 in the hall near grey sofa (2.3 m, 40 degrees left) "
        "(Q: What colour is the sofa? A: It is grey and quite large, w…), then turned left 35 degrees and went to W1. "
        "Step 1: at W1, then turned right 100 degrees and went via W2 to W3. Now at W3."
    )
    assert trajectory_caption([], ["A"], LABELS) == "You are at the start; you have not moved yet."


def test_f_rec_without_depth_still_names_what_was_seen_and_answered():
    """On real images without depth no object has a distance: τ must not shrink to turns alone."""
    s = {**S0, "objects": [{"name": "door", "heading": 0.0, "distance": None, "attributes": ("white",)}]}
    caption = trajectory_caption([s], ["A", "B"], LABELS)
    assert "white door (ahead)" in caption and "A: It is grey and quite large, with two cushions." in caption


def test_retrieved_context_text_quotes_answers_within_their_budget():
    text = context_text({**S0, "summary": "hallway with a grey sofa."}, answer_chars=12)
    assert text == (
        "W0 (step 0), in the hall: the scene is a hallway with a grey sofa. saw grey sofa (2.3 m, 40 degrees left); "
        "lamp (behind). answers: Q: What colour is the sofa? A: It is grey…"
    )


# --------------------------------------------------------------------------- the bank
def _bank_with(*contexts):
    bank = MemoryBank(InMemoryStore(), "ep")
    for c in contexts:
        bank.put(c)
    return bank


def test_retrieval_keeps_the_newest_contexts_that_fit_the_budget():
    s2 = {**S1, "step": 2, "viewpoint": "C", "label": "W2", "at": 2}
    bank = _bank_with(S0, S1, s2)
    full = [context_text(c) for c in (S0, S1, s2)]
    assert run(bank.aretrieve_path(["A", "B", "C"], max_chars=10_000)) == tuple(full)
    # room for the last two only: the oldest is dropped, never cut in the middle
    assert run(bank.aretrieve_path(["A", "B", "C"], max_chars=len(full[1]) + len(full[2]))) == tuple(full[1:])
    # room for less than the newest: it is cut to the budget
    one = run(bank.aretrieve_path(["A", "B", "C"], max_chars=10))
    assert one == (full[2][:9] + "…",)
    # shared across candidates: a context given once is then only named
    shown: set[str] = set()
    run(bank.aretrieve_path(["A", "B"], max_chars=10_000, shown=shown))
    assert run(bank.aretrieve_path(["A", "C"], max_chars=10_000, shown=shown)) == (
        "(also on this path: W0, described with an earlier candidate)",
        full[2],
    )


def test_the_bank_holds_one_context_per_step_and_a_waypoint_reads_its_latest():
    again = {**S0, "step": 2, "at": 2, "answers": []}
    bank = _bank_with(S0, S1, again)
    assert [c["step"] for c in bank.contexts()] == [0, 1, 2]
    assert bank.get("A")["step"] == 2 and bank.get("Z") is None
    bank.put({**S1, "answers": [{"query": "q", "answer": "a"}]})  # a replayed step replaces its own entry
    assert [c["step"] for c in bank.contexts()] == [0, 1, 2] and bank.get("B")["answers"]


def test_views_round_trip_and_clearing_forgets_the_episode():
    bank = MemoryBank(InMemoryStore(), "ep")
    bank.put(S0)
    pixels = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    run(bank.aput_view("B", pixels))
    assert np.array_equal(run(bank.aget_view("B")), pixels) and run(bank.aget_view("C")) is None
    other = MemoryBank(bank.store, "another")
    other.put(S1)
    assert run(bank.aclear()) == 2  # the context and the view, not the other episode's
    assert bank.contexts() == [] and run(bank.aget_view("B")) is None and other.contexts()


def test_a_graph_without_a_store_is_refused_with_the_fix():
    with pytest.raises(ConfigError, match=r"needs a LangGraph store: compile the graph with one"):
        MemoryBank(None, "ep")


# --------------------------------------------------------------------------- every path writes M
@pytest.mark.parametrize(
    "settings",
    [
        {},
        {"reasoning": "all-candidates"},
        {"perception": "passive"},
        {"perception": "none", "reasoning": "navgpt"},
        {"perception": "none", "reasoning": "mapgpt"},
    ],
    ids=["profocus", "no-bdmcts", "no-pp", "navgpt", "mapgpt"],
)
def test_every_agent_writes_one_context_per_decision_and_reads_tau_back_from_it(settings):
    store = InMemoryStore()
    out = run_episode(Script(), Context(**settings), store=store)
    contexts = MemoryBank(store, "t_0").contexts()
    steps = len(out["steps_log"])
    assert [c["step"] for c in contexts] == list(range(steps)) and steps >= 2
    assert all(log["memory"]["key"] == f"s{log['step']:04d}" for log in out["steps_log"])
    labels = {x["waypoint"]: x["label"] for c in contexts for x in c["candidates"]}
    labels |= {c["viewpoint"]: c["label"] for c in contexts}
    # the caption each step started from is f_rec over the contexts before it
    for i in range(1, steps):
        expected = trajectory_caption(contexts[:i], out["trajectory"][: contexts[i]["at"] + 1], labels)
        assert contexts[i]["trajectory_caption"] == expected
    if settings.get("reasoning") == "navgpt":
        assert all(len(c["directions"]) == 8 for c in contexts)
