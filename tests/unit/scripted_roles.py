"""Scripted role implementations for graph tests: plain Runnables that record what they were given."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from langchain_core.runnables import RunnableLambda

from profocus_graph.contracts import (
    Decision,
    Detection,
    FocusRegion,
    Perception,
    ScanResult,
    SemanticValues,
    Sufficiency,
    VisualQuery,
    WaypointValue,
)


class Script:
    """Holds every input each role received, and the behaviour of each role (overridable)."""

    def __init__(self, **overrides: Callable[[Any], Any]):
        self.seen: dict[str, list[Any]] = {}
        self.behaviour: dict[str, Callable[[Any], Any]] = {
            "scanner": lambda i: ScanResult(
                view_index=i.view_index,
                detections=tuple(
                    Detection(label=a.name, box=a.box, heading=a.heading, distance=a.distance) for a in i.annotations
                ),
            ),
            "query": lambda i: (
                VisualQuery(query=None)
                if i.query_history
                else VisualQuery(query="What colour is the chair?", region=FocusRegion(heading_from=-45, heading_to=45))
            ),
            "sufficiency": lambda i: Sufficiency(sufficient=True),
            "value": lambda i: SemanticValues(
                values=tuple(
                    WaypointValue(waypoint=c.label, value=0.9 if abs(c.heading) < 45 else 0.2) for c in i.new_waypoints
                )
            ),
            "perceiver": lambda i: Perception(answer=f"{len(i.annotations)} objects in the region"),
            "describe": lambda i: Perception(answer="a hall"),
            "decider": lambda i: (
                Decision(action="stop") if i.step >= 3 else Decision(action="move", waypoint=i.candidates[0].label)
            ),
        }
        self.behaviour["all_candidates_decider"] = self.behaviour["decider"]
        self.behaviour["navgpt_decider"] = self.behaviour["decider"]
        self.behaviour["mapgpt_decider"] = self.behaviour["decider"]
        self.behaviour.update(overrides)

    def roles(self) -> dict[str, RunnableLambda]:
        def make(key: str) -> RunnableLambda:
            def run(inp: Any) -> Any:
                self.seen.setdefault(key, []).append(inp)
                return self.behaviour[key](inp)

            return RunnableLambda(run)

        return {k: make(k) for k in self.behaviour}

    def count(self, key: str) -> int:
        return len(self.seen.get(key, []))
