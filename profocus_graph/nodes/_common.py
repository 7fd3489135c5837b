"""What the nodes share: the per-step perception cache, the role-call helper, and state items for
call records and fallbacks."""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np
from pydantic import BaseModel

from profocus_graph.context import Context
from profocus_graph.contracts import CallRecord, CandidateInfo, QueryAnswer, ScanInput, StepSummary, ViewObject
from profocus_graph.envs.base import NavEnv, Observation
from profocus_graph.roles.base import call_role

__all__ = [
    "StepPerception",
    "RoleAnswer",
    "ask_role",
    "perception_of",
    "record_item",
    "fallback_item",
    "candidates_of",
    "history_of",
    "objects_of",
    "answers_of",
    "label_order",
]

Out = TypeVar("Out", bound=BaseModel)


@dataclass
class StepPerception:
    """The current step's observation and images, computed once and shared by the nodes of the step.

    Keyed by (viewpoint, heading, moves) so a new step — or a resumed run whose environment is at a
    different pose — never sees a stale entry.
    """

    key: tuple[str, float, int]
    observation: Observation
    panorama: np.ndarray | None
    depth: np.ndarray | None
    _scan_inputs: list[ScanInput] | None = field(default=None, repr=False)

    def scan_inputs(self, context: Context) -> list[ScanInput]:
        if self._scan_inputs is None:
            from profocus_graph.perception import scan_inputs, views_for_text

            if self.panorama is not None:
                self._scan_inputs = scan_inputs(
                    self.observation,
                    self.panorama,
                    context.num_views,
                    hfov=context.view_fov,
                    vfov=context.view_fov,
                    size=context.view_size,
                )
            else:
                self._scan_inputs = views_for_text(self.observation, context.num_views, hfov=context.view_fov)
        return self._scan_inputs


# id(env) → (weak reference, entry); environments need not be hashable (dataclasses are not)
_CACHE: dict[int, tuple[weakref.ref, StepPerception]] = {}


def perception_of(env: NavEnv) -> StepPerception:
    """The environment's current observation and images, cached per pose."""
    traj = env.trajectory  # cheap, unlike observe(), which may compute object visibility
    vp, heading, _ = traj[-1]
    key = (vp, round(heading, 9), len(traj) - 1)
    slot = _CACHE.get(id(env))
    cached = slot[1] if slot is not None and slot[0]() is env else None
    if cached is None or cached.key != key:
        obs = env.observe()
        pano = env.panorama() if obs.has_panorama else None
        depth = env.depth() if obs.has_panorama else None
        cached = StepPerception(key=key, observation=obs, panorama=pano, depth=depth)
        if slot is None or slot[0]() is not env:
            env_id = id(env)
            weakref.finalize(env, _CACHE.pop, env_id, None)
            _CACHE[env_id] = (weakref.ref(env), cached)
        else:
            _CACHE[id(env)] = (slot[0], cached)
    return cached


def record_item(record: CallRecord, *, step: int, tag: str) -> dict[str, Any]:
    """A call record as a state item with a stable id (so replays do not duplicate it)."""
    return {**record.model_dump(), "id": f"{step}:{record.role}:{record.call}:{tag}", "step": step}


def fallback_item(*, step: int, role: str, call: str, reason: str, tag: str = "0") -> dict[str, Any]:
    return {"id": f"{step}:{role}:{call}:{tag}", "step": step, "role": role, "call": call, "reason": reason}


def label_order(label: str) -> tuple[int, int, str]:
    """Sort key of waypoint labels in numeric order: ``W2`` before ``W10``; other names after, by text."""
    digits = label[1:] if label[:1].isalpha() else ""
    return (0, int(digits), label) if digits.isdigit() else (1, 0, label)


def candidates_of(state: Mapping[str, Any]) -> list[CandidateInfo]:
    """This step's navigable candidates, as contract objects."""
    return [CandidateInfo(**c) for c in state.get("candidates") or []]


def history_of(state: Mapping[str, Any]) -> tuple[StepSummary, ...]:
    """The structured history of the steps taken so far (τ_t is its text)."""
    return tuple(StepSummary(**h) for h in state.get("history") or [])


def objects_of(state: Mapping[str, Any]) -> tuple[ViewObject, ...]:
    """C_t as structured entries."""
    return tuple(ViewObject(**o) for o in state.get("objects") or ())


def answers_of(state: Mapping[str, Any]) -> tuple[QueryAnswer, ...]:
    """H_query of this step."""
    return tuple(QueryAnswer(**q) for q in state.get("query_history") or ())


@dataclass(frozen=True)
class RoleAnswer(Generic[Out]):
    """A role's validated output with the state items the call leaves: its record and any fallback."""

    output: Out
    calls: list[dict[str, Any]]
    fallbacks: list[dict[str, Any]]


async def ask_role(
    context: Context, key: str, input: Any, *, output: type[Out], role: str, call: str, step: int, tag: str
) -> RoleAnswer[Out]:
    """Call the role ``key`` of the context, validate its output, and record the call and its fallback.

    The one sequence every node uses (call → validate → record → fallback): ``tag`` makes the state
    items' ids unique within the step, so a replayed update never duplicates them.
    """
    raw, record = await call_role(context.role(key), input, role=role, call=call)
    out = raw if isinstance(raw, output) else output.model_validate(raw)
    fallbacks = []
    if record.fallback:
        fallbacks.append(fallback_item(step=step, role=role, call=call, reason=record.fallback, tag=tag))
    return RoleAnswer(output=out, calls=[record_item(record, step=step, tag=tag)], fallbacks=fallbacks)
