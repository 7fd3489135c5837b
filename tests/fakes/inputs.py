"""Hand-made contract inputs and valid replies for every LLM call kind (tests only)."""

from __future__ import annotations

import numpy as np

from profocus_graph.contracts import (
    CandidateInfo,
    DecideInput,
    DecisionCandidate,
    FocusRegion,
    MapGPTInput,
    NavGPTInput,
    OrchestratorInput,
    PerceiveInput,
    QueryAnswer,
    ScanInput,
    ValueInput,
    ViewImage,
)


def image(h: int = 240, w: int = 320, colour: tuple[int, int, int] = (200, 30, 30)) -> ViewImage:
    px = np.zeros((h, w, 3), np.uint8)
    px[:] = colour
    return ViewImage(pixels=px, heading_from=-45.0, heading_to=45.0)


CANDS = (
    CandidateInfo(waypoint="vp_a1", label="W1", heading=-30.0, distance=2.1),
    CandidateInfo(waypoint="vp_b2", label="W2", heading=95.0, distance=3.4),
)
DCANDS = (
    DecisionCandidate(
        waypoint="vp_a1",
        label="W1",
        heading=-30.0,
        distance=2.1,
        semantic_value=0.8,
        memory=("kitchen with a red kettle",),
    ),
    DecisionCandidate(waypoint="vp_b2", label="W2", heading=None, distance=6.0, semantic_value=0.3),
)
REGION = FocusRegion(heading_from=-30, heading_to=30)
QA = (QueryAnswer(query="Is there a door on the left?", region=REGION, answer="yes, a wooden door"),)


def inputs() -> dict[str, object]:
    orch = OrchestratorInput(
        instruction="Walk past the sofa and stop at the kitchen door.",
        trajectory_caption="Started in the living room.",
        semantic_map=("turn left 35 degrees, sofa at 2.4 meters",),
        candidates=CANDS,
        query_history=QA,
    )
    return {
        "scanner": ScanInput(view_index=2, heading_from=45, heading_to=135, image=image(), captions=("a sofa",)),
        "query": orch,
        "query_or_sufficient": orch,
        "sufficiency": orch,
        "value": ValueInput(
            instruction=orch.instruction,
            trajectory_caption="",
            semantic_map=orch.semantic_map,
            answers=QA,
            new_waypoints=CANDS,
        ),
        "perceiver": PerceiveInput(query="What colour is the sofa?", region=REGION, crop=image(120, 160)),
        "describe": PerceiveInput(
            query="Describe the panorama.", region=FocusRegion(heading_from=-180, heading_to=180), crop=image(256, 1024)
        ),
        "decider": DecideInput(
            instruction=orch.instruction, trajectory_caption="", current_context="sofa left", candidates=DCANDS
        ),
        "all_candidates_decider": DecideInput(
            instruction=orch.instruction, trajectory_caption="", current_context="sofa left", candidates=DCANDS
        ),
        "navgpt_decider": NavGPTInput(
            instruction=orch.instruction,
            trajectory_caption="",
            current_context="Current viewpoint W0:\nFront, range (left 22.50 to right 22.50):\n'a sofa'",
            candidates=DCANDS,
            history="Navigation has started; no action has been taken yet.",
            jump_targets=(("W5", "vp_c5"),),
        ),
        "mapgpt_decider": MapGPTInput(
            instruction=orch.instruction,
            trajectory_caption="",
            current_context="Place 0 connects to Places 1, 2.",
            candidates=(
                DecisionCandidate(waypoint="vp_a1", label="1", heading=-30.0, distance=2.1),
                DecisionCandidate(waypoint="vp_b2", label="2", heading=95.0, distance=3.4),
            ),
            views=(image(), image(colour=(0, 0, 255))),
            history="Navigation has just begun; nothing has been done yet.",
            places="Place 0",
            map="Place 0 connects to Places 1, 2.",
            supplementary="Nothing yet.",
            previous_plan="Navigation has just begun; there is no plan yet.",
            options="- stop\n- turn left to Place 1 (Image 1)\n- turn right to Place 2 (Image 2)",
            images="Images of the places (attached after this text, in this order, or in words):\n"
            "Image 1: attached image 1\nImage 2: attached image 2",
        ),
    }


REPLIES = {
    "scanner": {"view_index": 2, "detections": [{"label": "sofa", "box": [10, 20, 110, 90], "attributes": ["red"]}]},
    "query": {"query": "Is the kitchen door open?", "region": {"heading_from": -30, "heading_to": 30}, "reason": "r"},
    "query_or_sufficient": {"query": None, "region": None, "reason": "enough"},
    "sufficiency": {"sufficient": False, "reason": "need the door"},
    "value": {"values": [{"waypoint": "W1", "value": 0.9, "reason": "door"}, {"waypoint": "W2", "value": 0.2}]},
    "perceiver": {"answer": "red"},
    "describe": {"answer": "a living room with a red sofa"},
    "decider": {"action": "move", "waypoint": "W1", "reason": "towards the door"},
    "all_candidates_decider": {"action": "move", "waypoint": "W2", "reason": "r"},
    "navgpt_decider": {"action": "move", "waypoint": "W2", "reason": "r"},
    "mapgpt_decider": {"action": "stop", "waypoint": None, "reason": "arrived", "plan": "stop here"},
}
