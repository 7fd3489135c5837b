"""scan: prepare the step's K directional views once, and fan them out to ``scan_view`` with ``Send``."""

from __future__ import annotations

from typing import TypedDict

from langgraph.runtime import Runtime
from langgraph.types import Send

from profocus_graph.context import Context
from profocus_graph.nodes._common import perception_of
from profocus_graph.state import ProFocusState

__all__ = ["scan", "fan_out_views", "ScanUpdate", "ViewBranch"]


class ScanUpdate(TypedDict):
    """scan writes nothing: the views live in the step's perception cache, not in state."""


class ViewBranch(TypedDict):
    """The private input of one ``scan_view`` branch."""

    step: int
    view_index: int


async def scan(state: ProFocusState, runtime: Runtime[Context]) -> ScanUpdate:
    """Cut the step's K views from the panorama (or take the text world's sectors) once, so the
    parallel ``scan_view`` branches share them."""
    ctx = runtime.context
    perception_of(ctx.require_env()).scan_inputs(ctx)
    return {}


async def fan_out_views(state: ProFocusState, runtime: Runtime[Context]) -> list[Send]:
    """One ``scan_view`` branch per view (eq. 1 runs the views in parallel)."""
    return [Send("scan_view", ViewBranch(step=state["step"], view_index=i)) for i in range(runtime.context.num_views)]
