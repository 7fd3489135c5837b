"""scan_view: F_scan on one of the K directional views (eq. 1), one parallel branch per view."""

from __future__ import annotations

from typing import Any, TypedDict

from langgraph.runtime import Runtime

from profocus_graph.context import Context
from profocus_graph.contracts import ScanResult
from profocus_graph.nodes._common import ask_role, perception_of
from profocus_graph.nodes.scan import ViewBranch

__all__ = ["scan_view", "ScanViewUpdate"]


class ScanViewUpdate(TypedDict):
    scans: list[dict[str, Any]]
    """This view's detections: ``{step, view_index, detections}`` (the reducer keeps the step's K)."""
    step_calls: list[dict[str, Any]]
    step_fallbacks: list[dict[str, Any]]


async def scan_view(branch: ViewBranch, runtime: Runtime[Context]) -> ScanViewUpdate:
    """Detect the objects of one view with the scanner; writes its detections and the call record."""
    ctx = runtime.context
    step, i = branch["step"], branch["view_index"]
    view = perception_of(ctx.require_env()).scan_inputs(ctx)[i]
    asked = await ask_role(
        ctx, "scanner", view, output=ScanResult, role="scanner", call="detect", step=step, tag=f"v{i}"
    )
    detections = [d.model_dump() for d in asked.output.detections]
    return {
        "scans": [{"step": step, "view_index": i, "detections": detections}],
        "step_calls": asked.calls,
        "step_fallbacks": asked.fallbacks,
    }
