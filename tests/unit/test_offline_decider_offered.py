"""The offline decider chooses only among the waypoints it is offered, so ProFocus and its w/o BD-MCTS
ablation differ exactly in what the search offers (issue 28: ablations that keep their meaning offline)."""

from __future__ import annotations

import asyncio

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from profocus_graph.agents.graph_agent import make_graph_agent
from profocus_graph.contracts import DecideInput, DecisionCandidate, StepSummary, ViewObject
from profocus_graph.evaluation.runner import run_episode
from profocus_graph.roles.offline import offline_roles
from profocus_graph.roles.offline.decider import STYLES, OfflineDecider, decide
from tests.unit.tiny_world import TinyWorld

INSTRUCTIONS = (
    "Walk out of the bedroom and turn left. Walk down the hall and stop at the brown door.",
    "Go up the stairs and wait at the top.",
    "Turn around, walk past the sofa and stop when you enter the kitchen.",
    "Go to the bathroom and clean the sink.",
    "",
)
NAMES = ("door", "sofa", "stairs", "sink", "kitchen", "bedroom", "table", "chair")


@st.composite
def decide_inputs(draw) -> DecideInput:
    n = draw(st.integers(1, 7))
    cands = []
    for i in range(n):
        adjacent = draw(st.booleans())
        cands.append(
            DecisionCandidate(
                waypoint=f"vp{i}",
                label=f"W{i + 1}",
                heading=draw(st.floats(-180, 180)) if adjacent else None,
                elevation=draw(st.sampled_from([0.0, 25.0, -25.0])) if adjacent else None,
                distance=draw(st.floats(0.5, 12.0)),
                semantic_value=draw(st.none() | st.floats(0, 1)),
                score=draw(st.none() | st.floats(-1, 1)),
                path=tuple(f"W{k}" for k in range(draw(st.integers(0, 3)))) + (f"W{i + 1}",),
                adjacent=adjacent,
            )
        )
    objects = tuple(
        ViewObject(
            name=draw(st.sampled_from(NAMES)),
            heading=draw(st.floats(-180, 180)),
            distance=draw(st.none() | st.floats(0.3, 3.0)),
        )
        for _ in range(draw(st.integers(0, 6)))
    )
    step = draw(st.integers(0, 16))
    history = tuple(StepSummary(step=k, waypoint=f"past{k}", label=f"P{k}", objects=()) for k in range(min(step, 4)))
    return DecideInput(
        instruction=draw(st.sampled_from(INSTRUCTIONS)),
        trajectory_caption="",
        current_context="",
        candidates=tuple(cands),
        step=step,
        max_steps=15,
        trajectory=history,
        objects=objects,
    )


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inp=decide_inputs(), style=st.sampled_from(STYLES))
def test_every_move_names_an_offered_candidate(inp, style):
    d = decide(inp, style=style)
    assert d.action in ("move", "stop")
    if d.action == "move":
        assert d.waypoint in {c.label for c in inp.candidates}, (d, [c.label for c in inp.candidates])


def test_profocus_and_its_bd_mcts_ablation_read_their_candidates_with_the_same_decider():
    roles = offline_roles()
    a, b = roles["decider"], roles["all_candidates_decider"]
    assert isinstance(a, OfflineDecider) and isinstance(b, OfflineDecider)
    assert (a.style, a.settings) == (b.style, b.settings) == ("profocus", roles["value"].settings)


@pytest.mark.parametrize("agent", ["profocus", "profocus-no-bdmcts", "profocus-no-pp", "navgpt", "mapgpt"])
@pytest.mark.parametrize("episode", [0, 1])
def test_in_a_running_graph_every_move_goes_to_an_offered_waypoint(agent, episode):
    world = TinyWorld()
    rec = asyncio.run(run_episode(world, make_graph_agent(agent), world.episodes()[episode]))
    assert rec["error"] is None and rec["steps"]
    moves = [s for s in rec["steps"] if s["decision"]["action"] == "move"]
    assert moves, "the episode should move at least once"
    for s in moves:
        assert s["decision"]["target"] in s["offered"], (s["step"], s["decision"], s["offered"])
