"""The ProFocus graph (paper §3; ARCHITECTURE.md §3), read top to bottom: nodes, routers, wiring.

::

    START → observe → scan ─(Send ×K)→ scan_view → semantic_map → orchestrate ⇄ perceive
            orchestrate(sufficient) → value → bd_mcts → remember → decide → act → observe … → END
    observe → directions → remember   (NavGPT-style)      observe → places → remember   (MapGPT-style)

``observe`` routes by ``Context.reasoning``: the baselines bring their own observation (``directions``:
NavGPT's per-direction text; ``places``: MapGPT's numbered places and their views), everything else
scans. ``semantic_map`` branches by ``Context.perception``: ``proactive`` (ProFocus) into the query
loop, ``passive`` (w/o PP) into one full-panorama ``describe``, ``none`` straight to ``value``. Every
path writes S_t to the memory bank in ``remember`` before the decision. The environment, the roles
and the settings come through ``Runtime[Context]``; the memory bank is the graph's store. Each node
lives in the module of its name under ``nodes/``. (LangGraph's drawing, ``get_graph()``, shows an
``observe → semantic_map`` edge that cannot be taken: it explores every conditional branch at once,
and the deferred fan-in node then looks reachable from ``observe``.)
"""

from __future__ import annotations

from typing import Literal

from langgraph.graph import END, START, StateGraph
from langgraph.runtime import Runtime
from langgraph.store.memory import InMemoryStore

from profocus_graph.context import Context
from profocus_graph.nodes.act import act
from profocus_graph.nodes.bd_mcts import abd_mcts
from profocus_graph.nodes.decide import decide
from profocus_graph.nodes.describe import describe
from profocus_graph.nodes.directions import directions
from profocus_graph.nodes.observe import observe
from profocus_graph.nodes.orchestrate import orchestrate
from profocus_graph.nodes.perceive import perceive
from profocus_graph.nodes.places import places
from profocus_graph.nodes.remember import remember
from profocus_graph.nodes.scan import fan_out_views, scan
from profocus_graph.nodes.scan_view import scan_view
from profocus_graph.nodes.semantic_map import semantic_map
from profocus_graph.nodes.value import value
from profocus_graph.state import InputState, OutputState, ProFocusState

__all__ = ["build_graph", "add_profocus", "graph", "NODES"]

NODES = (
    "observe",
    "scan",
    "scan_view",
    "semantic_map",
    "orchestrate",
    "perceive",
    "describe",
    "value",
    "bd_mcts",
    "directions",
    "places",
    "remember",
    "decide",
    "act",
)


# Routers and the pure search node are ``async`` although they never wait: LangGraph runs a sync function of
# an async graph in a thread pool, a thread hand-off per call (8 a step), which cost more than the graph's
# own nodes (evals/perf/bench_graph_cost.py).
async def after_observe(
    state: ProFocusState, runtime: Runtime[Context]
) -> Literal["scan", "directions", "places", "__end__"]:
    """The baselines' own observation (NavGPT: directions; MapGPT: places), else the ProFocus scan."""
    if state.get("done"):
        return END
    return {"navgpt": "directions", "mapgpt": "places"}.get(runtime.context.reasoning, "scan")


async def after_semantic_map(
    state: ProFocusState, runtime: Runtime[Context]
) -> Literal["orchestrate", "describe", "value"]:
    """Proactive perception (the query loop), passive (w/o PP), or none (V_sem from C_t alone)."""
    return {"proactive": "orchestrate", "passive": "describe"}.get(runtime.context.perception, "value")


async def after_orchestrate(state: ProFocusState) -> Literal["perceive", "value"]:
    """The sufficiency edge: insufficient (a pending query) loops to perceive; the cap is enforced in orchestrate."""
    return "perceive" if state.get("pending_query") else "value"


async def after_act(state: ProFocusState) -> Literal["observe", "__end__"]:
    return END if state.get("done") else "observe"


def build_graph() -> StateGraph:
    """The uncompiled builder: compile it with your own checkpointer and store, or mount it."""
    b = StateGraph(ProFocusState, context_schema=Context, input_schema=InputState, output_schema=OutputState)
    return add_profocus(b)


def add_profocus(b: StateGraph, *, after: str = START) -> StateGraph:
    """Add the ProFocus nodes and edges to ``b``, entered from ``after`` (``START``, or a node of
    yours that prepares the episode, as the served graph's ``task`` does). ``b``'s state schema must
    include :class:`ProFocusState`; its context must be a :class:`Context`."""
    b.add_node("observe", observe)
    b.add_node("scan", scan)
    b.add_node("scan_view", scan_view)
    b.add_node("semantic_map", semantic_map, defer=True)
    b.add_node("orchestrate", orchestrate)
    b.add_node("perceive", perceive)
    b.add_node("describe", describe)
    b.add_node("value", value)
    b.add_node("bd_mcts", abd_mcts)
    b.add_node("directions", directions)
    b.add_node("places", places)
    b.add_node("remember", remember)
    b.add_node("decide", decide)
    b.add_node("act", act)

    b.add_edge(after, "observe")
    b.add_conditional_edges("observe", after_observe)
    b.add_conditional_edges("scan", fan_out_views, ["scan_view"])
    b.add_edge("scan_view", "semantic_map")
    b.add_conditional_edges("semantic_map", after_semantic_map)
    b.add_conditional_edges("orchestrate", after_orchestrate)
    b.add_edge("perceive", "orchestrate")
    b.add_edge("describe", "value")
    b.add_edge("value", "bd_mcts")
    b.add_edge("bd_mcts", "remember")
    b.add_edge("directions", "remember")
    b.add_edge("places", "remember")
    b.add_edge("remember", "decide")
    b.add_edge("decide", "act")
    b.add_conditional_edges("act", after_act)
    return b


graph = build_graph().compile(store=InMemoryStore())
"""Compiled with an in-memory store, for quick use in-process; pass ``context=Context(env=…)``. Not what
LangGraph Server loads: ``langgraph.json`` names :func:`profocus_graph.serve.make_graph`."""
