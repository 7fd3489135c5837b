"""describe: w/o PP — the perception agent describes the full panorama once, passively (no query loop).

The panorama goes at the resolution the focus crops are cut at (its own, unless
``Context.passive_max_pixels`` caps it), as ``Context.passive_tiles`` side-by-side tiles, so that a
model's limit on an image's longest side never shrinks it below the crops: the passive description
is the token-heavy option the paper presents, not a thumbnail.
"""

from __future__ import annotations

from typing import Any, Literal, TypedDict

import numpy as np
from langgraph.runtime import Runtime

from profocus_graph.context import Context
from profocus_graph.contracts import FULL_PANORAMA, PerceiveInput, Perception, QueryAnswer, ViewImage, VisualQuery
from profocus_graph.hooks import notify
from profocus_graph.nodes._common import StepPerception, ask_role, perception_of
from profocus_graph.perception import perceive_input
from profocus_graph.state import ProFocusState

__all__ = ["describe", "DescribeUpdate", "DESCRIBE_QUERY", "tiles", "passive_input"]

DESCRIBE_QUERY = "Describe everything you see in this panorama."


class DescribeUpdate(TypedDict):
    query_history: list[dict[str, Any]]
    """The one passive description, as H_query's only entry."""
    loop_end: Literal["passive"]
    step_calls: list[dict[str, Any]]
    step_fallbacks: list[dict[str, Any]]


def tiles(image: ViewImage, n: int) -> tuple[ViewImage, ...]:
    """``image`` (the whole panorama, −180…180°) cut into ``n`` side-by-side tiles, left to right."""
    pixels = image.pixels
    width = pixels.shape[1]
    edges = [round(width * i / n) for i in range(n + 1)]
    return tuple(
        ViewImage(
            pixels=np.ascontiguousarray(pixels[:, a:b]),
            heading_from=-180.0 + 360.0 * a / width,
            heading_to=-180.0 + 360.0 * b / width,
        )
        for a, b in zip(edges, edges[1:])
        if b > a
    )


def passive_input(sp: StepPerception, ctx: Context) -> PerceiveInput:
    """The describer's input: the whole panorama (within ``passive_max_pixels``), in tiles."""
    pano = sp.panorama
    budget = ctx.passive_max_pixels or (pano.shape[0] * pano.shape[1] if pano is not None else 1)
    inp = perceive_input(sp.observation, pano, FULL_PANORAMA, DESCRIBE_QUERY, max_pixels=budget)
    if inp.crop is not None and ctx.passive_tiles > 1:
        inp = inp.model_copy(update={"tiles": tiles(inp.crop, ctx.passive_tiles)})
    return inp


async def describe(state: ProFocusState, runtime: Runtime[Context]) -> DescribeUpdate:
    """Send the whole panorama, at the crops' resolution and in tiles, for one description."""
    ctx = runtime.context
    sp = perception_of(ctx.require_env())
    step = state["step"]
    inp = passive_input(sp, ctx)
    asked = await ask_role(
        ctx, "describe", inp, output=Perception, role="perceiver", call="describe", step=step, tag="d"
    )
    answer = asked.output
    qa = QueryAnswer(query=inp.query, region=None, answer=answer.answer, objects=answer.objects)
    notify(
        ctx.observer,
        "query",
        instr_id=state["instr_id"],
        step=step,
        query=VisualQuery(query=inp.query, region=FULL_PANORAMA),
        perceive_input=inp,
        answer=answer,
    )
    return {
        "query_history": [qa.model_dump()],
        "loop_end": "passive",
        "step_calls": asked.calls,
        "step_fallbacks": asked.fallbacks,
    }
