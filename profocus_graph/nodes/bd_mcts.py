"""The BD-MCTS tool node: one search step (paper §3.3, eq. 9–12) over plain state data.

A thin shell around :class:`profocus_graph.search.SearchTree`. It is pure: it rebuilds the tree from
the state's plain dict, never mutates its input, calls no model, and returns a fresh dict, so a
replay from a checkpoint gives the same update bit for bit. (It tells ``Context.observer``, if one is
set, what it found; observers never change what the graph does.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, TypedDict

from profocus_graph.hooks import notify
from profocus_graph.search import KnownGraph, SearchError, SearchTree

__all__ = ["bd_mcts", "abd_mcts", "BdMctsUpdate"]

_CONTEXT_FIELDS = (
    "top_k",
    "distance_penalty",
    "max_children_per_parent",
    "vpath_weighting",
    "vpath_leaf_weight",
    "default_value",
)


class BdMctsUpdate(TypedDict):
    tree: dict[str, Any]
    """The search tree after this step (plain data, :meth:`SearchTree.to_dict`)."""
    top_k: list[dict[str, Any]]
    """The picks, best first (:meth:`Pick.to_dict`)."""
    search_log: dict[str, Any]
    step_fallbacks: list[dict[str, Any]]
    """One per neighbour that had no semantic value and got ``Context.default_value``."""


def bd_mcts(state: Mapping[str, Any], runtime: Any) -> BdMctsUpdate:
    """Mark the current waypoint visited, expand, backpropagate and pick the top-k leaves.

    Reads from ``state``: ``tree`` (plain dict from the previous step, or None at the first),
    ``start`` (root viewpoint, used when ``tree`` is None), ``viewpoint`` (the current waypoint
    ``v_t``), ``values`` (viewpoint → ``V_sem`` for this step's candidates; those already in the tree
    are skipped by the tree itself), ``known_edges`` (every observed ``[a, b, metres]``). A
    neighbour of ``v_t`` in ``known_edges`` that is neither in the tree nor in ``values`` is added
    with ``default_value``, listed under ``search_log["missing_values"]`` and recorded as a fallback.
    Reads from ``runtime.context``: ``top_k``, ``distance_penalty`` (λ), ``max_children_per_parent``,
    ``vpath_weighting`` and ``vpath_leaf_weight`` (the reading of V_path), ``default_value`` (and
    ``observer``, if it has one).

    Writes ``tree`` (new plain dict), ``top_k`` (pick dicts, best first), ``search_log`` (what was
    added, skipped and sanitised, ``R_t`` and its source, and why leaves were left out) and
    ``fallbacks``.
    """
    k, penalty, cap, weighting, alpha, default = _settings(runtime)
    tree, current = _tree_and_current(state)

    graph = KnownGraph.from_edges(state.get("known_edges") or [])
    values = dict(state.get("values") or {})
    # A waypoint observed from here but given no value would never enter the tree, so the agent
    # could never choose it: it gets the neutral value, reported as a fallback (ARCHITECTURE §2).
    missing = sorted(v for v in graph.neighbours(current) if v not in tree and v not in values)
    values.update(dict.fromkeys(missing, default))

    tree.mark_visited(current)
    expansion = tree.expand(at=current, values=values)
    backprop = tree.backpropagate(to=current)
    distances = graph.distances_from(current)
    picks = tree.top_k(
        current,
        k=k,
        distances=distances,
        penalty=penalty,
        max_per_parent=cap,
        weighting=weighting,
        leaf_weight=alpha,
    )

    frontier = [v for v in tree.frontier() if v != current]
    unreachable = [v for v in frontier if distances.get(v, math.inf) == math.inf]
    step = state.get("step", tree.backprops - 1)
    update: BdMctsUpdate = {
        "tree": tree.to_dict(),
        "top_k": [p.to_dict() for p in picks],
        "step_fallbacks": [_missing_value(step, vp, default) for vp in missing],
        "search_log": {
            "step": tree.backprops,
            **expansion.to_dict(),
            "missing_values": missing,
            "reward": backprop.reward,
            "reward_source": backprop.reward_source,
            "backprop_path": list(backprop.path),
            "frontier_size": len(frontier),
            "unreachable": unreachable,
            "k": k,
            "distance_penalty": penalty,
            "max_children_per_parent": cap,
            "vpath_weighting": weighting,
            "vpath_leaf_weight": alpha,
            "picked": [p.viewpoint for p in picks],
        },
    }
    notify(
        getattr(runtime.context, "observer", None),
        "search",
        instr_id=state.get("instr_id"),
        step=state.get("step"),
        tree=update["tree"],
        top_k=update["top_k"],
        labels=dict(state.get("labels") or {}),
    )
    return update


async def abd_mcts(state: Mapping[str, Any], runtime: Any) -> BdMctsUpdate:
    """:func:`bd_mcts` as the graph's node: the same pure step, run on the event loop (LangGraph would run a
    sync node in a thread, a hand-off that costs more than the search)."""
    return bd_mcts(state, runtime)


def _tree_and_current(state: Mapping[str, Any]) -> tuple[SearchTree, str]:
    """The tree from the state's plain dict (a copy: the state is never touched), or a new one rooted
    at ``start``; and the current waypoint ``v_t``."""
    if state.get("tree") is None:
        start = state.get("start")
        if start is None:
            raise SearchError(
                "bd_mcts: state has neither 'tree' nor 'start'; the first step needs "
                "'start' (the episode's start viewpoint) to root the search tree"
            )
        tree = SearchTree.rooted_at(start)
    else:
        tree = SearchTree.from_dict(state["tree"])
    current = state.get("viewpoint")
    if current is None:
        raise SearchError("bd_mcts: state has no 'viewpoint' (the agent's current waypoint)")
    return tree, current


def _missing_value(step: int, viewpoint: str, default: float) -> dict[str, Any]:
    return {
        "id": f"{step}:search:missing:{viewpoint}",
        "step": step,
        "role": "orchestrator",
        "call": "value",
        "reason": f"bd_mcts: no semantic value for {viewpoint}; default {default} used",
    }


def _settings(runtime: Any) -> tuple[int, float, int, str, float, float]:
    context = getattr(runtime, "context", None)
    missing = [f for f in _CONTEXT_FIELDS if not hasattr(context, f)]
    if missing:
        raise SearchError(
            f"bd_mcts: runtime.context {type(context).__name__} lacks {missing}; the "
            f"run Context must define {', '.join(_CONTEXT_FIELDS)}"
        )
    return tuple(getattr(context, f) for f in _CONTEXT_FIELDS)  # type: ignore[return-value]
