"""BD-MCTS by hand: each phase (paper eq. 9–12) on trees small enough to work out on paper."""

from __future__ import annotations

import ast
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import profocus_graph.search as search
from profocus_graph.search import KnownGraph, SearchError, SearchTree

SEARCH_DIR = Path(search.__file__).parent


def two_step_tree() -> SearchTree:
    """r → {a 0.8, b 0.3}; the agent moves to a and sees {c 0.9, d 0.1} (and r again)."""
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"a": 0.8, "b": 0.3})
    tree.backpropagate(to="r")
    tree.mark_visited("a")
    tree.expand(at="a", values={"c": 0.9, "d": 0.1, "r": 0.7})
    tree.backpropagate(to="a")
    return tree


# ---- the root and Phase I (eq. 9–10) ----------------------------------------------------------


def test_root_is_visited_with_neutral_prior_and_no_visits():
    tree = SearchTree.rooted_at("r")
    assert (tree.q("r"), tree.n("r"), tree.is_visited("r")) == (0.5, 0, True)
    assert tree.frontier() == ()


def test_expansion_initialises_q_from_semantic_value_and_n_to_zero():
    tree = SearchTree.rooted_at("r")
    res = tree.expand(at="r", values={"vp9": 0.3, "vp7": 0.8})
    assert res.added == ("vp7", "vp9")  # id order, whatever the mapping's order
    assert (tree.q("vp7"), tree.n("vp7"), tree.parent("vp7")) == (0.8, 0, "r")
    assert (tree.q("vp9"), tree.n("vp9")) == (0.3, 0)
    assert tree.frontier() == ("vp7", "vp9")
    assert tree.children("r") == ("vp7", "vp9")


def test_waypoint_in_another_branch_is_skipped_not_reparented_and_logged():
    # Cyclic world: r–a, r–b, a–b. From a, both r (an ancestor) and b (r's child) are seen again.
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"a": 0.6, "b": 0.4})
    tree.backpropagate(to="r")
    tree.mark_visited("a")
    res = tree.expand(at="a", values={"r": 0.9, "b": 0.9, "c": 0.2, "a": 0.1})
    assert res.added == ("c",)
    assert [(s["viewpoint"], s["reason"], s["existing_parent"]) for s in res.skipped] == [
        ("a", "current", "r"),
        ("b", "cross_branch", "r"),
        ("r", "cross_branch", None),
    ]
    assert tree.parent("b") == "r" and tree.q("b") == 0.4  # the offered 0.9 changed nothing
    res2 = tree.expand(at="a", values={"c": 0.7})
    assert [s["reason"] for s in res2.skipped] == ["already_child"]
    log = SearchTree.from_dict(json.loads(json.dumps(tree.to_dict()))).log
    assert [(e["event"], e["expansion"], e["viewpoint"]) for e in log] == [
        ("skip", 2, "a"),
        ("skip", 2, "b"),
        ("skip", 2, "r"),
        ("skip", 3, "c"),
    ]


@pytest.mark.parametrize(
    "given, used, reason",
    [
        (1.7, 1.0, "above_1"),
        (-0.2, 0.0, "below_0"),
        (math.nan, 0.5, "nan"),
        (math.inf, 1.0, "above_1"),
        ("high", 0.5, "not_a_number"),
        (None, 0.5, "not_a_number"),
        (True, 0.5, "not_a_number"),
    ],
)
def test_out_of_range_or_invalid_values_are_repaired_and_reported(given, used, reason):
    tree = SearchTree.rooted_at("r")
    res = tree.expand(at="r", values={"a": given, "b": 0.25})
    assert tree.q("a") == used and tree.q("b") == 0.25
    assert [(s["viewpoint"], s["used"], s["reason"]) for s in res.sanitised] == [("a", used, reason)]
    json.dumps(res.to_dict(), allow_nan=False)  # the report itself is strict JSON
    assert tree.log[-1]["event"] == "sanitise"


def test_a_bad_viewpoint_id_leaves_the_tree_unchanged():
    tree = SearchTree.rooted_at("r")
    before = tree.to_dict()
    with pytest.raises(SearchError, match="must be a non-empty string"):
        tree.expand(at="r", values={"a": 0.5, 7: 0.5})
    assert tree.to_dict() == before


def test_expanding_at_an_unknown_viewpoint_names_it():
    with pytest.raises(SearchError, match="'zz' is not in the search tree"):
        SearchTree.rooted_at("r").expand(at="zz", values={"a": 0.5})


# ---- Phase II (eq. 11) -------------------------------------------------------------------------


def test_backprop_uses_mean_of_new_children_then_incremental_mean():
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"a": 0.8, "b": 0.3})
    bp = tree.backpropagate(to="r")
    # R_1 = (0.8 + 0.3) / 2 = 0.55;  N(r) = 1;  Q(r) = 0.5 + (0.55 − 0.5) / 1 = 0.55
    assert (bp.reward, bp.reward_source, bp.path) == (pytest.approx(0.55), "new_children", ("r",))
    assert tree.n("r") == 1 and tree.q("r") == pytest.approx(0.55)

    tree.mark_visited("a")
    tree.expand(at="a", values={"c": 0.9, "d": 0.1})
    bp = tree.backpropagate(to="a")
    # R_2 = (0.9 + 0.1) / 2 = 0.5 along r → a
    # N(r) = 2;  Q(r) = 0.55 + (0.5 − 0.55) / 2 = 0.525
    # N(a) = 1;  Q(a) = 0.8  + (0.5 − 0.8)  / 1 = 0.5   (a's V_sem prior is replaced at first visit)
    assert bp.reward == pytest.approx(0.5) and bp.path == ("r", "a")
    assert (tree.n("r"), tree.q("r")) == (2, pytest.approx(0.525))
    assert (tree.n("a"), tree.q("a")) == (1, pytest.approx(0.5))
    assert (tree.n("c"), tree.q("c")) == (0, 0.9)  # off the path: untouched


def test_revisit_with_nothing_new_backpropagates_current_quality():
    tree = two_step_tree()  # Q(r) = 0.525, N(r) = 2, Q(a) = 0.5, N(a) = 1
    tree.expand(at="a", values={"c": 0.2})  # already a child: nothing new
    bp = tree.backpropagate(to="a")
    # R_3 = Q(a) = 0.5
    # N(r) = 3;  Q(r) = 0.525 + (0.5 − 0.525) / 3 = 0.51666…
    # N(a) = 2;  Q(a) = 0.5   + (0.5 − 0.5)   / 2 = 0.5
    assert (bp.reward, bp.reward_source) == (pytest.approx(0.5), "current_q")
    assert tree.q("r") == pytest.approx(0.525 - 0.025 / 3) and tree.n("r") == 3
    assert (tree.q("a"), tree.n("a")) == (pytest.approx(0.5), 2)
    assert tree.backprops == tree.n("r") == 3


def test_backprop_reward_only_counts_children_added_at_that_node():
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"a": 1.0})
    tree.backpropagate(to="r")  # Q(r) = 1.0
    tree.expand(at="a", values={"b": 0.0})  # added at a, but we backpropagate to r
    bp = tree.backpropagate(to="r")
    # R = Q(r) = 1.0, not 0.0: the pending addition was at a, and is dropped
    assert (bp.reward, bp.reward_source) == (1.0, "current_q")


# ---- Phase III (eq. 12) ------------------------------------------------------------------------


def test_v_path_weights_each_node_by_visits_plus_one():
    tree = two_step_tree()  # Q(r) = 0.525, N(r) = 2;  Q(a) = 0.5, N(a) = 1;  b 0.3, c 0.9, d 0.1
    # V_path(c) = (3·0.525 + 2·0.5 + 1·0.9) / (3 + 2 + 1) = 3.475 / 6
    # V_path(b) = (3·0.525 + 1·0.3) / (3 + 1)             = 1.875 / 4 = 0.46875
    assert tree.v_path("c") == pytest.approx(3.475 / 6)
    assert tree.v_path("b") == pytest.approx(0.46875)
    assert tree.v_path("r") == pytest.approx(0.525)


def test_score_subtracts_normalised_distance_penalty():
    tree = two_step_tree()
    graph = KnownGraph.from_edges([("r", "a", 2.0), ("r", "b", 3.0), ("a", "c", 1.0), ("a", "d", 4.0)])
    picks = tree.top_k("a", k=4, distances=graph, penalty=0.2)
    # From a: d(c) = 1, d(d) = 4, d(b) = 2 + 3 = 5 → max over L = 5
    # Score(c) = 3.475/6 − 0.2·1/5 = 0.579166… − 0.04 = 0.539166…
    # Score(d) = 2.675/6 − 0.2·4/5 = 0.445833… − 0.16 = 0.285833…
    # Score(b) = 0.46875 − 0.2·5/5 = 0.26875
    assert [p.viewpoint for p in picks] == ["c", "d", "b"]
    c, d, b = picks
    assert c.score == pytest.approx(3.475 / 6 - 0.04)
    assert d.score == pytest.approx(2.675 / 6 - 0.16)
    assert b.score == pytest.approx(0.26875)
    assert (b.distance, b.normalised_distance, b.penalty) == (5.0, 1.0, pytest.approx(0.2))
    assert (c.parent, c.path, c.q, c.n, c.rank) == ("a", ("r", "a", "c"), 0.9, 0, 1)
    assert [p.rank for p in picks] == [1, 2, 3]
    json.dumps([p.to_dict() for p in picks], allow_nan=False)


def test_branch_diversity_caps_two_children_per_parent():
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"a": 0.9, "b": 0.8, "c": 0.7, "x": 0.1})
    tree.backpropagate(to="r")  # R = 2.5/4 = 0.625 → Q(r) = 0.625, N(r) = 1
    tree.mark_visited("x")
    tree.expand(at="x", values={"y": 0.05})
    tree.backpropagate(to="x")  # R = 0.05 → Q(r) = 0.625 + (0.05 − 0.625)/2 = 0.3375; Q(x) = 0.05
    # V_path: a (3·0.3375 + 0.9)/4 = 0.478125;  b … + 0.8 → 0.453125;  c … + 0.7 → 0.428125
    #         y (3·0.3375 + 2·0.05 + 0.05)/6 = 0.19375
    flat = {"a": 1.0, "b": 1.0, "c": 1.0, "y": 1.0, "x": 1.0}  # equal distances: no ordering effect
    picks = tree.top_k("x", k=3, distances=flat, penalty=0.2)
    assert [p.viewpoint for p in picks] == ["a", "b", "y"]  # c would be r's third child
    assert picks[2].v_path == pytest.approx(0.19375)
    loose = tree.top_k("x", k=3, distances=flat, penalty=0.2, max_per_parent=3)
    assert [p.viewpoint for p in loose] == ["a", "b", "c"]


def test_fewer_picks_than_k_when_the_cap_binds():
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"a": 0.9, "b": 0.8, "c": 0.7})
    picks = tree.top_k("r", k=4, distances={"a": 1, "b": 1, "c": 1}, penalty=0.0)
    assert [p.viewpoint for p in picks] == ["a", "b"]  # feasible = min(2, 3) = 2


def test_all_leaves_at_distance_zero_means_no_penalty():
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"a": 0.9, "b": 0.4})
    picks = tree.top_k("r", k=2, distances={"a": 0.0, "b": 0.0}, penalty=5.0)
    assert [(p.normalised_distance, p.penalty) for p in picks] == [(0.0, 0.0), (0.0, 0.0)]
    # Q(r) = 0.5, N(r) = 0: V_path(a) = (0.5 + 0.9)/2 = 0.7
    assert picks[0].score == pytest.approx(0.7)


def test_unreachable_leaves_are_not_candidates_and_not_in_the_max():
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"a": 0.6, "b": 0.4, "far": 1.0})
    picks = tree.top_k("r", k=3, distances={"a": 2.0, "b": 4.0, "far": math.inf}, penalty=0.2)
    assert [p.viewpoint for p in picks] == ["a", "b"]
    assert picks[1].normalised_distance == 1.0  # max over reachable leaves is 4 m, not inf
    assert tree.top_k("r", k=3, distances={}, penalty=0.2) == ()


def test_ties_break_by_viewpoint_id():
    tree = SearchTree.rooted_at("r")
    tree.expand(at="r", values={"vp3": 0.5, "vp1": 0.5, "vp2": 0.5})
    picks = tree.top_k("r", k=3, distances={"vp1": 1, "vp2": 1, "vp3": 1}, penalty=0.2, max_per_parent=3)
    assert [p.viewpoint for p in picks] == ["vp1", "vp2", "vp3"]


def test_current_and_visited_waypoints_are_never_candidates():
    tree = two_step_tree()
    picks = tree.top_k("a", k=10, distances={"r": 2, "a": 0, "b": 5, "c": 1, "d": 4}, penalty=0.2, max_per_parent=10)
    assert {p.viewpoint for p in picks} == {"b", "c", "d"}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"k": -1}, "k=-1"),
        ({"k": 2, "max_per_parent": 0}, "max_per_parent"),
        ({"k": 2, "penalty": -0.1}, "penalty"),
        ({"k": 2, "penalty": math.nan}, "penalty"),
    ],
)
def test_bad_top_k_options_are_refused(kwargs, match):
    tree = two_step_tree()
    kwargs.setdefault("penalty", 0.2)
    with pytest.raises(SearchError, match=match):
        tree.top_k("a", distances={}, **kwargs)


# ---- plain data --------------------------------------------------------------------------------


def test_round_trip_through_json_keeps_every_number():
    tree = two_step_tree()
    tree.expand(at="a", values={"e": 0.7})  # pending, not yet backpropagated
    data = json.loads(json.dumps(tree.to_dict(), allow_nan=False))
    back = SearchTree.from_dict(data)
    assert back.to_dict() == tree.to_dict()
    assert back.backpropagate(to="a") == tree.backpropagate(to="a")  # the pending reward survived


@pytest.mark.parametrize(
    "breakage, match",
    [
        (lambda d: d.update(format="other/9"), "format"),
        (lambda d: d["nodes"].reverse(), "first node must be the root"),
        (lambda d: d["nodes"].insert(1, d["nodes"].pop()), "before its parent"),
        (lambda d: d["nodes"][2].update(q=1.5), "q in"),
        (lambda d: d.update(backprops=7), "backprops"),
    ],
)
def test_malformed_tree_data_is_refused(breakage, match):
    data = two_step_tree().to_dict()
    breakage(data)
    with pytest.raises(SearchError, match=match):
        SearchTree.from_dict(data)


# ---- the observed graph ------------------------------------------------------------------------


def test_known_graph_distances_and_repair_after_new_edges():
    graph = KnownGraph.from_edges([["a", "b", 1.0], ["b", "c", 5.0]])
    before = graph.distances_from("a")
    assert dict(before) == {"a": 0.0, "b": 1.0, "c": 6.0}
    assert graph.add_edges([("a", "c", 2.5), ("c", "d", 1.0), ("a", "b", 3.0)]) == 2  # a–b kept at 1
    assert dict(graph.distances_from("a")) == {"a": 0.0, "b": 1.0, "c": 2.5, "d": 3.5}
    assert graph.distances_from("a") == before  # the cached table was repaired, not rebuilt
    assert graph.distance("d", "b") == 4.5 and graph.distance("a", "zz") == math.inf
    assert graph.edges() == [["a", "b", 1.0], ["a", "c", 2.5], ["b", "c", 5.0], ["c", "d", 1.0]]


@pytest.mark.parametrize("edge", [("a", "b"), ("a", 3, 1.0), ("a", "b", -1.0), ("a", "b", math.nan)])
def test_known_graph_refuses_bad_edges(edge):
    with pytest.raises(SearchError, match="known edge 0"):
        KnownGraph.from_edges([edge])


def test_search_core_imports_no_langgraph_or_model_code():
    forbidden = ("langgraph", "langchain", "openai", "profocus_graph.roles", "profocus_graph.models")
    for path in SEARCH_DIR.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else ([node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            )
            assert not [n for n in names if n.startswith(forbidden)], f"{path.name} imports {names}"


def test_public_names():
    assert sorted(search.__all__) == [
        "Backprop",
        "DEFAULT_LEAF_WEIGHT",
        "DEFAULT_VPATH_WEIGHTING",
        "ExpandResult",
        "KnownGraph",
        "NEUTRAL_VALUE",
        "Pick",
        "SearchError",
        "SearchTree",
        "TREE_FORMAT",
        "VPATH_WEIGHTINGS",
        "VPathWeighting",
        "sanitise_value",
    ]


def test_results_do_not_depend_on_the_hash_seed():
    # Checkpoints are replayed in other processes: nothing may depend on set or hash order.
    script = (
        "import json, sys\n"
        "from profocus_graph.search import KnownGraph, SearchTree\n"
        "t = SearchTree.rooted_at('r'); g = KnownGraph()\n"
        "world = {'r': {'a': 1, 'b': 1, 'c': 2}, 'a': {'r': 1, 'b': 1, 'd': 1, 'e': 1},\n"
        "         'b': {'r': 1, 'a': 1, 'f': 3}, 'c': {'r': 2}, 'd': {'a': 1}, 'e': {'a': 1}, 'f': {'b': 3}}\n"
        "out = []\n"
        "for step, cur in enumerate(['r', 'a', 'b', 'a']):\n"
        "    t.mark_visited(cur); g.add_edges((cur, v, w) for v, w in world[cur].items())\n"
        "    t.expand(at=cur, values={v: 0.5 for v in world[cur]}); t.backpropagate(to=cur)\n"
        "    out.append([p.to_dict() for p in t.top_k(cur, k=3, distances=g, penalty=0.2)])\n"
        "print(json.dumps([out, t.to_dict()]))\n"
    )
    runs = [
        subprocess.run(
            [sys.executable, "-c", script],
            capture_output=True,
            text=True,
            check=True,
            cwd=SEARCH_DIR.parents[1],
            env={**os.environ, "PYTHONHASHSEED": seed},
        ).stdout
        for seed in ("1", "2")
    ]
    assert runs[0] == runs[1] and runs[0].startswith("[[[")


@pytest.mark.parametrize(
    "given, used, reason",
    [
        (0.3, 0.3, None),
        (1.7, 1.0, "above_1"),
        (-2, 0.0, "below_0"),
        (float("inf"), 1.0, "above_1"),
        (float("nan"), 0.4, "nan"),
        ("high", 0.4, "not_a_number"),
        (True, 0.4, "not_a_number"),
    ],
)
def test_sanitise_value_is_the_one_rule_for_semantic_values(given, used, reason):
    assert search.sanitise_value(given, default=0.4) == (used, reason)


def test_known_graph_path_follows_the_shortest_observed_route():
    g = KnownGraph.from_edges([["a", "b", 1.0], ["b", "c", 1.0], ["a", "c", 2.5], ["c", "d", 1.0]])
    assert g.path("a", "d") == ("a", "b", "c", "d")
    assert g.path("d", "a") == ("d", "c", "b", "a")
    assert g.path("a", "a") == ("a",)
    with pytest.raises(SearchError, match="no observed path"):
        g.path("a", "z")


def test_known_graph_path_breaks_ties_by_observation_order():
    # two routes of 2 m from a to d: the one through the first-observed neighbour wins
    g = KnownGraph.from_edges([["a", "b", 1.0], ["a", "c", 1.0], ["b", "d", 1.0], ["c", "d", 1.0]])
    assert g.path("a", "d") == ("a", "b", "d")
    h = KnownGraph.from_edges([["a", "c", 1.0], ["a", "b", 1.0], ["c", "d", 1.0], ["b", "d", 1.0]])
    assert h.path("a", "d") == ("a", "c", "d")


def test_known_graph_counts_the_fewest_observed_edges():
    graph = KnownGraph.from_edges([["s", "a", 9.0], ["a", "g", 9.0], ["s", "b", 1.0], ["b", "c", 1.0], ["c", "g", 1.0]])
    assert graph.hops("s", "g") == 2  # the fewest edges, not the shortest metres (3 edges, 3 m)
    assert graph.hops("s", "s") == 0 and graph.hops("s", "c") == 2
    assert graph.hops("s", "elsewhere") is None
    every = graph.hops_from("s")
    assert every == {"s": 0, "a": 1, "b": 1, "g": 2, "c": 2}
    assert all(graph.hops("s", v) == n for v, n in every.items())
    assert graph.hops_from("elsewhere") == {"elsewhere": 0}
