"""What each LLM call gives its prompt: the input's variables, per kind of world, checked at load time.

A prompt file declares the variables it uses; the call's input (a contract model) provides them,
formatted as text here (:func:`format_variables`). In an image world the perception calls see pixels and
their prompts get the input's text without the world's annotations (:func:`vision_variables`); in the
Matterport3D text world the perceiver and describer read the captions and annotated objects instead
(:func:`text_world_variables`, :data:`TEXT_WORLD`). :func:`check_variables` renders nothing: it compares
what a prompt declares with what its call provides in every kind of world a run serves, so a prompt that
lacks a variable fails when the roles are built, never mid-run.
"""

from __future__ import annotations

import functools
import typing
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import BaseModel

from profocus_graph.contracts import (
    FULL_PANORAMA,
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
    ViewObject,
)
from profocus_graph.errors import ConfigError

if TYPE_CHECKING:
    from profocus_graph.roles.llm import LLMRole

__all__ = [
    "TEXT_WORLD",
    "INPUT_TYPES",
    "WORLD_KINDS",
    "WorldKind",
    "IMAGE_SIZE_VARIABLES",
    "check_variables",
    "provided_variables",
    "sample_input",
    "format_variables",
    "vision_variables",
    "text_world_variables",
    "format_region",
]


def _num(x: float | None) -> str:
    return "?" if x is None else f"{round(float(x), 2):g}"


def format_region(r: FocusRegion | None) -> str:
    if r is None:
        return "(whole panorama)"
    return (
        f"heading {_num(r.heading_from)}..{_num(r.heading_to)} deg, "
        f"elevation {_num(r.elevation_from)}..{_num(r.elevation_to)} deg"
    )


def _fmt_item(v: Any) -> str:
    if isinstance(v, CandidateInfo):
        return f"{v.label} (id {v.waypoint}): heading {_num(v.heading)} deg, distance {_num(v.distance)} m" + (
            f", elevation {_num(v.elevation)} deg" if v.elevation else ""
        )
    if isinstance(v, DecisionCandidate):
        parts = [f"{v.label} (id {v.waypoint}):"]
        parts.append(f"heading {_num(v.heading)} deg," if v.heading is not None else "not adjacent,")
        parts.append(f"distance {_num(v.distance)} m")
        for name, x in (("semantic value", v.semantic_value), ("path value", v.path_value), ("score", v.score)):
            if x is not None:
                parts.append(f", {name} {_num(x)}")
        line = " ".join(parts).replace(" ,", ",")
        return line + "".join(f"\n    memory: {m}" for m in v.memory)
    if isinstance(v, QueryAnswer):
        return f"Q: {v.query} [{format_region(v.region)}] A: {v.answer}"
    if isinstance(v, ViewObject):
        line = v.name + (f" (box {list(v.box)})" if v.box else "") + f" at heading {_num(v.heading)} deg"
        line += f", {_num(v.distance)} m" if v.distance is not None else ""
        return line + (f" ({', '.join(v.attributes)})" if v.attributes else "")
    if isinstance(v, FocusRegion):
        return format_region(v)
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return _num(v)
    return "" if v is None else str(v)


def _holds_images(annotation: Any) -> bool:
    return annotation is ViewImage or any(_holds_images(a) for a in typing.get_args(annotation))


@functools.cache
def _text_fields(model: type[BaseModel]) -> tuple[str, ...]:
    """The fields of a contract input that can be prompt text (not images), in declaration order."""
    return tuple(n for n, f in model.model_fields.items() if not _holds_images(f.annotation))


def format_variables(obj: BaseModel) -> dict[str, str]:
    """Every field of a contract input as prompt text (sequences become one line per item).

    Image fields are skipped (by type, so the variables never depend on the values): images travel
    as content blocks, never inside a template.
    """
    out: dict[str, str] = {}
    for name in _text_fields(type(obj)):
        v = getattr(obj, name)
        out[name] = "\n".join(_fmt_item(x) for x in v) if isinstance(v, tuple) else _fmt_item(v)
    return out


def vision_variables(obj: BaseModel) -> dict[str, str]:
    """A vision call's variables in an image world: the input's text without ``annotations`` (a model
    that is sent the pixels is not told what the world knows is in them)."""
    out = format_variables(obj)
    out.pop("annotations", None)
    return out


def text_world_variables(obj: BaseModel) -> dict[str, str]:
    """A perception call's variables in a text world: ``captions`` of the covered sectors and
    ``objects``, the annotated objects inside the region (name, heading, distance) — what that world
    shows in place of pixels."""
    out = format_variables(obj)
    out["objects"] = out.pop("annotations", "")
    return out


WorldKind = Literal["image", "text"]
WORLD_KINDS: tuple[WorldKind, ...] = ("image", "text")
"""What a world shows its roles: pixels (bundled, views, MatterSim) or text (the Matterport3D text world)."""
IMAGE_SIZE_VARIABLES = ("image_width", "image_height")
"""Variables an image call adds: the size of the (first) image as sent, after downscaling."""


TEXT_WORLD: dict[str, tuple[str | None, Callable[[Any], Mapping[str, Any]] | None]] = {
    "scanner": (None, None),
    "perceiver": ("perceiver/answer_text", text_world_variables),
    "describe": ("perceiver/describe_text", text_world_variables),
}
"""Calls that see a text world differently: ``key → (prompt id, variables)``. ``None`` for the prompt:
no model call, the world's annotations are the detections (:class:`~.annotations.WorldAnnotations`).
Every other call renders the same prompt with the same variables in both kinds of world."""

INPUT_TYPES: dict[str, type[BaseModel]] = {
    "scanner": ScanInput,
    "query": OrchestratorInput,
    "query_or_sufficient": OrchestratorInput,
    "sufficiency": OrchestratorInput,
    "value": ValueInput,
    "perceiver": PerceiveInput,
    "describe": PerceiveInput,
    "decider": DecideInput,
    "all_candidates_decider": DecideInput,
    "navgpt_decider": NavGPTInput,
    "mapgpt_decider": MapGPTInput,
}
"""The contract input of each call kind (what :func:`check_variables` formats)."""


def sample_input(key: str, kind: WorldKind) -> BaseModel:
    """A minimal input of call ``key`` as a world of ``kind`` gives it (images only in image worlds)."""
    pixel = ViewImage(pixels=np.zeros((2, 2, 3), np.uint8), heading_from=-45.0, heading_to=45.0)
    image = pixel if kind == "image" else None
    base: dict[str, Any] = {"instruction": "", "trajectory_caption": ""}
    build: dict[type[BaseModel], Callable[[], BaseModel]] = {
        ScanInput: lambda: ScanInput(view_index=0, heading_from=-45.0, heading_to=45.0, image=image),
        OrchestratorInput: lambda: OrchestratorInput(**base, semantic_map=(), candidates=()),
        ValueInput: lambda: ValueInput(**base, semantic_map=(), answers=(), new_waypoints=()),
        PerceiveInput: lambda: PerceiveInput(query="", region=FULL_PANORAMA, crop=image),
        DecideInput: lambda: DecideInput(**base, current_context="", candidates=()),
        NavGPTInput: lambda: NavGPTInput(**base, current_context="", candidates=()),
        MapGPTInput: lambda: MapGPTInput(
            **base, current_context="", candidates=(), views=(pixel,) if kind == "image" else ()
        ),
    }
    return build[INPUT_TYPES[key]]()


def provided_variables(role: LLMRole, key: str, kind: WorldKind) -> set[str]:
    """The variables call ``key`` gives its prompt in a world of ``kind`` (its formatter's, plus the
    image size when it sends images)."""
    inp = sample_input(key, kind)
    out = set(role.variables_for(kind)(inp))
    if role._images(inp):
        out.update(IMAGE_SIZE_VARIABLES)
    return out


def check_variables(role: LLMRole, key: str, kinds: Iterable[WorldKind] = WORLD_KINDS) -> None:
    """Raise :class:`ConfigError` when a prompt of ``role`` declares a variable its call does not provide
    in a world it serves — at load time, so no run fails on it mid-way."""
    for kind in kinds:
        prompt = role.prompt_for(kind)
        if prompt is None:
            continue
        have = provided_variables(role, key, kind)
        missing = [v for v in prompt.variables if v not in have]
        if missing:
            other = "text" if kind == "image" else "image"
            elsewhere = [v for v in missing if v in provided_variables(role, key, other)]
            hint = f" ({', '.join(elsewhere)} only in {other} worlds)" if elsewhere else ""
            raise ConfigError(
                f"prompt {prompt.ref} ({prompt.source}) declares {missing}, which the {key!r} call does not provide "
                f"in {kind} worlds{hint}; it provides {sorted(have)}. Remove them from the prompt's 'variables' "
                f"(and its text), or pin a version written for {kind} worlds"
            )
