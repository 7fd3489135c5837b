"""What the decision agent is given, by ``Context.reasoning`` (the ``decide`` node's inputs).

=================  ======================================================================================
``bd-mcts``        ProFocus (eq. 13): the BD-MCTS top-k, best first, each with its scores and the memory
                   retrieved along its root→candidate path; S_t as the current context.
``all-candidates`` w/o BD-MCTS: every discovered, unvisited waypoint in label order (``W2`` before
                   ``W10``), each with its semantic value and the memory along the route that discovered
                   it; S_t as the current context. Nothing else differs from ProFocus.
``navgpt``         NavGPT-style: the current viewpoint's eight directions, the history rebuilt from M
                   (thoughts, actions, turns, scene sentences); the adjacent viewpoints as candidates.
``mapgpt``         MapGPT-style: the places, their views, the map of visited places (from M), the chosen
                   options so far, the previous plan; the adjacent places as candidates.
=================  ======================================================================================
"""

from __future__ import annotations

import math
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, field
from typing import Any

from profocus_graph.baselines import mapgpt as mg
from profocus_graph.baselines import navgpt as ng
from profocus_graph.context import Context
from profocus_graph.contracts import DecideInput, DecisionCandidate, MapGPTInput, NavGPTInput, ViewImage
from profocus_graph.memory import MemoryBank
from profocus_graph.nodes._common import (
    answers_of,
    candidates_of,
    history_of,
    label_order,
    objects_of,
    perception_of,
)
from profocus_graph.nodes.directions import world_objects
from profocus_graph.nodes.places import candidate_order
from profocus_graph.search import KnownGraph
from profocus_graph.state import ProFocusState

__all__ = ["Prepared", "prepare"]


@dataclass(frozen=True)
class Prepared:
    """A decision input and how to read the reply: the names it may use and each option's text."""

    input: DecideInput
    known: list[tuple[str, str]]
    """``(label, waypoint)`` the reply may name."""
    options: dict[str, str] = field(default_factory=dict)
    """Waypoint → the option text shown for it (MapGPT-style), for the history."""
    lost: list[str] = field(default_factory=list)
    """Places whose kept view could not be read back (MapGPT-style), each a recorded fallback."""


def _past(path: list[str], state: ProFocusState) -> list[str]:
    """The waypoints of a path whose memory to retrieve: all but the current one, whose context
    S_t is already the decision prompt's current context."""
    return [v for v in path if v != state["viewpoint"]]


def _current_context(state: ProFocusState) -> str:
    lines = ["Semantic map:", *(state.get("semantic_map") or ["(nothing detected)"])]
    answers = list(state.get("query_history") or [])
    if answers:
        lines.append("Visual answers:")
        lines += [f"Q: {q['query']} A: {q['answer']}" for q in answers]
    return "\n".join(lines)


def _hops_from_start(state: ProFocusState) -> dict[str, int]:
    """Observed edges from the episode's start to every known waypoint ({} before the first step)."""
    trajectory = state.get("trajectory") or []
    if not trajectory:
        return {}
    return KnownGraph.from_edges(state.get("known_edges") or []).hops_from(trajectory[0])


def _base(state: ProFocusState, ctx: Context, hops: dict[str, int] | None = None) -> dict[str, Any]:
    """The fields every decision input shares; ``hops``: :func:`_hops_from_start`, when already read."""
    hops = _hops_from_start(state) if hops is None else hops
    return {
        "instruction": state["instruction"],
        "trajectory_caption": state.get("trajectory_caption") or "",
        "step": state["step"],
        "max_steps": ctx.max_steps,
        "trajectory": history_of(state),
        "objects": objects_of(state),
        "answers": answers_of(state),
        "start_hops": hops.get(state["viewpoint"]),
    }


def _prepared(inp: DecideInput, **kw: Any) -> Prepared:
    return Prepared(input=inp, known=[(c.label, c.waypoint) for c in inp.candidates], **kw)


# --------------------------------------------------------------------------- ProFocus and w/o BD-MCTS
async def _top_k(state: ProFocusState, ctx: Context, bank: MemoryBank) -> Prepared:
    labels = state.get("labels") or {}
    adjacent = {c.waypoint: c for c in candidates_of(state)}
    shown: set[str] = set()  # memory already given with an earlier candidate of this decision
    hops = _hops_from_start(state)
    out = []
    for p in state.get("top_k") or []:
        vp = p["viewpoint"]
        adj = adjacent.get(vp)
        memory = await bank.aretrieve_path(
            _past(p["path"][:-1], state), max_chars=ctx.memory_chars, shown=shown, answer_chars=ctx.memory_answer_chars
        )
        out.append(
            DecisionCandidate(
                waypoint=vp,
                label=labels.get(vp, vp),
                heading=adj.heading if adj else None,
                elevation=adj.elevation if adj else None,
                distance=round(p["distance"], 2),
                semantic_value=round(p["q"], 3),
                path_value=round(p["v_path"], 3),
                score=round(p["score"], 3),
                path=tuple(labels.get(v, v) for v in p["path"]),
                adjacent=adj is not None,
                memory=memory,
                start_hops=hops.get(vp),
            )
        )
    inp = DecideInput(**_base(state, ctx, hops), current_context=_current_context(state), candidates=tuple(out))
    return _prepared(inp)


def _discovery_route(vp: str, tree_nodes: dict[str, dict[str, Any]]) -> list[str]:
    """The waypoints from the root to the one that discovered ``vp``, root first."""
    chain, cur = [], tree_nodes.get(vp, {}).get("parent")
    while cur is not None:
        chain.append(cur)
        cur = tree_nodes.get(cur, {}).get("parent")
    return chain[::-1]


async def _all_candidates(state: ProFocusState, ctx: Context, bank: MemoryBank) -> Prepared:
    labels = state.get("labels") or {}
    adjacent = {c.waypoint: c for c in candidates_of(state)}
    dist = KnownGraph.from_edges(state.get("known_edges") or []).distances_from(state["viewpoint"])
    visited = set(state.get("visited") or [])
    tree_nodes = {n["id"]: n for n in (state.get("tree") or {}).get("nodes", [])}
    seen = {v for e in state.get("known_edges") or [] for v in e[:2]}
    shown: set[str] = set()
    hops = _hops_from_start(state)
    out = []
    for vp in sorted(seen - visited, key=lambda v: label_order(labels.get(v, v))):
        adj, node = adjacent.get(vp), tree_nodes.get(vp)
        route = _discovery_route(vp, tree_nodes) if node is not None else []
        memory = await bank.aretrieve_path(
            _past(route, state), max_chars=ctx.memory_chars, shown=shown, answer_chars=ctx.memory_answer_chars
        )
        out.append(
            DecisionCandidate(
                waypoint=vp,
                label=labels.get(vp, vp),
                heading=adj.heading if adj else None,
                elevation=adj.elevation if adj else None,
                distance=round(dist.get(vp, math.inf), 2),
                semantic_value=None if node is None else round(node["q"], 3),
                path=tuple(labels.get(v, v) for v in (*route, vp)) if node is not None else (),
                adjacent=adj is not None,
                memory=memory,
                start_hops=hops.get(vp),
            )
        )
    inp = DecideInput(**_base(state, ctx, hops), current_context=_current_context(state), candidates=tuple(out))
    return _prepared(inp)


# --------------------------------------------------------------------------- NavGPT-style
def _scene_of(c: dict[str, Any]) -> tuple[str | None, str | None]:
    """A context's scene sentence, and the description ahead of the agent there (when there is none)."""
    dirs = c.get("directions") or []
    ahead = dirs[ng.sector_of(c["heading"])] if len(dirs) == 8 and dirs[ng.sector_of(c["heading"])] else None
    return c.get("summary"), ahead


def _navgpt_history(contexts: list[dict[str, Any]], current: str, budget: int) -> str:
    if not contexts:
        return ng.start_entry("?", None)
    start = ng.start_entry(contexts[0]["label"], *_scene_of(contexts[0]))
    moves = [
        ng.Move(
            thought=c["arrival"]["thought"],
            action=c["arrival"]["action"],
            result=ng.move_entry(
                c["arrival"]["heading_before"], c["arrival"]["heading_after"], c["label"], *_scene_of(c)
            ),
        )
        for c in contexts[1:]
        if c.get("arrival")
    ]
    return ng.scratchpad(start, moves, budget=budget, current=current)


async def _navgpt(state: ProFocusState, ctx: Context, bank: MemoryBank) -> Prepared:
    obs = perception_of(ctx.require_env()).observation
    labels = state.get("labels") or {}
    heading = math.degrees(obs.heading) % 360.0
    navigable = [
        ng.Seen(labels.get(c.viewpoint, c.viewpoint), math.degrees(c.heading) % 360.0, c.distance)
        for c in obs.candidates
    ]
    objects = [
        ng.Seen(o.name, math.degrees(o.heading) % 360.0, o.distance or 0.0)
        for o in world_objects(obs, ctx.navgpt_object_range)
    ]
    texts = list(state.get("directions") or [""] * 8)
    label = labels.get(obs.viewpoint, obs.viewpoint)
    current = f"Current viewpoint {label}:\n" + "\n".join(ng.direction_block(heading, texts, objects, navigable))
    history = _navgpt_history(await bank.acontexts(), current, ctx.navgpt_history_chars)
    cands = tuple(
        DecisionCandidate(
            waypoint=c.waypoint, label=c.label, heading=c.heading, elevation=c.elevation, distance=c.distance
        )
        for c in candidates_of(state)
    )
    near = {c.waypoint for c in cands} | {obs.viewpoint}
    jumps = tuple(sorted(((lab, vp) for vp, lab in labels.items() if vp not in near), key=lambda p: label_order(p[0])))
    inp = NavGPTInput(
        **_base(state, ctx), current_context=current, candidates=cands, history=history, jump_targets=jumps
    )
    return Prepared(input=inp, known=[(c.label, c.waypoint) for c in cands] + list(jumps))


# --------------------------------------------------------------------------- MapGPT-style
def _has_view(p: dict[str, Any]) -> bool:
    return p.get("image") is not None or bool(p.get("text"))


async def _place_images(
    places: dict[str, dict[str, Any]], bank: MemoryBank
) -> tuple[list[str], tuple[ViewImage, ...], list[str]]:
    """One line per observed place's view (Place 0 has none), in place order; the images attached;
    the places whose kept image is gone from the store (a store that does not persist across a resume)."""
    lines, images, lost = [], [], []
    for vp, p in sorted(places.items(), key=lambda kv: kv[1]["place"]):
        if p["place"] == 0:
            continue
        if p.get("image") is not None:
            pixels = await bank.aget_view(vp)
            if pixels is None:
                lost.append(f"Place {p['place']}")
                lines.append(f"Image {p['place']}: (its image is no longer available)")
            else:
                images.append(ViewImage(pixels=pixels))
                lines.append(f"Image {p['place']}: attached image {len(images)}")
        elif p.get("text"):
            lines.append(f"Image {p['place']} (in words): " + "; ".join(p["text"].splitlines()))
    return lines, tuple(images), lost


async def _mapgpt(state: ProFocusState, ctx: Context, bank: MemoryBank) -> Prepared:
    obs = perception_of(ctx.require_env()).observation
    places = dict(state.get("places") or {})
    numbers = {vp: p["place"] for vp, p in places.items()}
    contexts = await bank.acontexts()
    visited = [c["viewpoint"] for c in contexts]
    adjacency: dict[str, list[str]] = {}
    for c in contexts:  # the connections seen at the first visit
        adjacency.setdefault(
            c["viewpoint"], sorted((x["waypoint"] for x in c["candidates"]), key=lambda v: numbers.get(v, 0))
        )
    heading = math.degrees(obs.heading) % 360.0
    adjacent = {c.waypoint: c for c in candidates_of(state)}
    options: dict[str, str] = {}
    cands = []
    for c in candidate_order(obs.candidates):
        p = places[c.viewpoint]
        word = mg.action_word(p["heading"], p["elevation"], heading)
        options[c.viewpoint] = mg.option_text(word, p["place"], has_image=p["place"] != 0 and _has_view(p))
        a = adjacent[c.viewpoint]
        cands.append(
            DecisionCandidate(
                waypoint=c.viewpoint,
                label=str(p["place"]),
                heading=a.heading,
                elevation=a.elevation,
                distance=a.distance,
            )
        )
    stop_allowed = state["step"] >= ctx.stop_after
    lines, images, lost = await _place_images(places, bank)
    previous = mg.START_PLAN if state["step"] == 0 else (state.get("plan") or mg.NO_PLAN)
    chosen = [c["arrival"]["option"] for c in contexts[1:] if (c.get("arrival") or {}).get("option")]
    map_text = "\n".join(mg.map_lines(visited, adjacency, numbers))
    inp = MapGPTInput(
        **_base(state, ctx),
        current_context=map_text,
        candidates=tuple(cands),
        views=images,
        history=mg.history_text(chosen),
        places=mg.trajectory_text(visited, numbers),
        map=map_text,
        supplementary="\n".join(mg.supplementary(numbers, visited, options)),
        previous_plan=previous,
        options="\n".join(["- stop"] * stop_allowed + [f"- {o}" for o in options.values()]),
        images="\n".join(["Images of the places (attached after this text, in this order, or in words):", *lines])
        if lines
        else "No place has an image yet.",
        stop_allowed=stop_allowed,
    )
    return _prepared(inp, options=options, lost=lost)


_BUILDERS: dict[str, Callable[[ProFocusState, Context, MemoryBank], Coroutine[Any, Any, Prepared]]] = {
    "bd-mcts": _top_k,
    "all-candidates": _all_candidates,
    "navgpt": _navgpt,
    "mapgpt": _mapgpt,
}


async def prepare(state: ProFocusState, ctx: Context, store: Any) -> Prepared:
    """The decision input of this step for ``ctx.reasoning``, read from state and the memory bank."""
    return await _BUILDERS[ctx.reasoning](state, ctx, MemoryBank(store, ctx.memory_namespace_key(state["instr_id"])))
