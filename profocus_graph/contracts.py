"""Typed inputs and outputs of the four ProFocus roles, and the record of what each call cost.

A leaf module (it imports nothing of this package), so perception, roles, models and evaluation all
build on it without import cycles. It is part of the public surface: write your own roles against it.

Each role is a LangChain ``Runnable`` from one of these inputs to one of these outputs, so any
implementation with the same types can stand in: the LLM-backed roles (a prompt file + a chat model
with structured output), the deterministic offline roles, or a user's own.

=============  ==========================  ============================  =====================
role           call                        input                         output
=============  ==========================  ============================  =====================
scanner        F_scan (eq. 1)              :class:`ScanInput`            :class:`ScanResult`
orchestrator   query + focus (eq. 4)       :class:`OrchestratorInput`    :class:`VisualQuery`
orchestrator   sufficiency (eq. 6)         :class:`OrchestratorInput`    :class:`Sufficiency`
orchestrator   semantic values (eq. 7)     :class:`ValueInput`           :class:`SemanticValues`
perceiver      focused answer (eq. 5)      :class:`PerceiveInput`        :class:`Perception`
decider        focused decision (eq. 13)   :class:`DecideInput`          :class:`Decision`
decider        NavGPT-style decision       :class:`NavGPTInput`          :class:`Decision`
decider        MapGPT-style decision       :class:`MapGPTInput`          :class:`PlannedDecision`
=============  ==========================  ============================  =====================

Angles shown to and read from models are degrees relative to the agent's heading, negative to the
left, positive to the right, in [−180, 180].
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

__all__ = [
    "CallRecord",
    "FocusRegion",
    "FULL_PANORAMA",
    "ViewImage",
    "ViewObject",
    "Detection",
    "ScanInput",
    "ScanResult",
    "CandidateInfo",
    "QueryAnswer",
    "StepSummary",
    "OrchestratorInput",
    "VisualQuery",
    "Sufficiency",
    "ValueInput",
    "WaypointValue",
    "SemanticValues",
    "PerceiveInput",
    "Perception",
    "DecisionCandidate",
    "DecideInput",
    "NavGPTInput",
    "MapGPTInput",
    "Decision",
    "PlannedDecision",
    "clean_waypoint_name",
    "resolve_waypoint",
]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


# --------------------------------------------------------------------------- shared pieces
class FocusRegion(_Frozen):
    """Where to look: a heading range (clockwise from ``heading_from`` to ``heading_to``, wrapping
    through ±180° when ``heading_from > heading_to``) and an elevation range, in degrees relative to
    the agent's heading."""

    heading_from: float = Field(ge=-180.0, le=180.0, description="left edge, degrees (negative = left)")
    heading_to: float = Field(ge=-180.0, le=180.0, description="right edge, degrees (negative = left)")
    elevation_from: float = Field(default=-45.0, ge=-90.0, le=90.0, description="bottom edge, degrees")
    elevation_to: float = Field(default=45.0, ge=-90.0, le=90.0, description="top edge, degrees")

    @property
    def width(self) -> float:
        """Angular width in degrees (0 < width ≤ 360)."""
        w = (self.heading_to - self.heading_from) % 360.0
        return 360.0 if w == 0.0 else w

    @property
    def center(self) -> float:
        c = self.heading_from + self.width / 2.0
        return ((c + 180.0) % 360.0) - 180.0


FULL_PANORAMA = FocusRegion(heading_from=-180.0, heading_to=180.0, elevation_from=-90.0, elevation_to=90.0)
"""The whole sphere: what the passive (w/o PP) description looks at, and a query's region when it gives none."""


class ViewImage(BaseModel):
    """An image handed to a vision role (never stored in graph state)."""

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)

    pixels: Any = Field(repr=False, description="H×W×3 uint8 RGB numpy array")
    heading_from: float | None = None
    heading_to: float | None = None

    @field_validator("pixels")
    @classmethod
    def _rgb(cls, v: Any) -> Any:
        if not (isinstance(v, np.ndarray) and v.ndim == 3 and v.shape[2] == 3 and v.dtype == np.uint8):
            raise ValueError("pixels must be an H×W×3 uint8 RGB array")
        return v

    @property
    def size(self) -> tuple[int, int]:
        """(width, height)."""
        return int(self.pixels.shape[1]), int(self.pixels.shape[0])


class ViewObject(_Frozen):
    """An object the environment annotates inside a view or region (ground truth in synthetic houses,
    REVERIE boxes in the text world). Image models ignore these and look at the pixels; offline
    roles and text worlds use them."""

    name: str
    box: tuple[int, int, int, int] | None = None
    """In the coordinates of the image it accompanies (view or crop); None in text-only worlds."""
    heading: float
    """Degrees relative to the agent's heading."""
    elevation: float = 0.0
    distance: float | None = None
    attributes: tuple[str, ...] = ()


class CandidateInfo(_Frozen):
    """A waypoint as shown to models."""

    waypoint: str
    """Environment viewpoint id."""
    label: str
    """Short name used in prompts (e.g. ``W3``); models may answer with either."""
    heading: float
    """Degrees relative to the agent's current heading."""
    distance: float
    """Metres from the current viewpoint along known edges."""
    elevation: float = 0.0


class QueryAnswer(_Frozen):
    query: str
    region: FocusRegion | None
    answer: str
    objects: tuple[ViewObject, ...] = ()
    """Objects the answer refers to, when the perceiver reports them structurally (offline roles)."""


class StepSummary(_Frozen):
    """One past step of the episode in structured form; the trajectory caption τ_t is its text."""

    step: int
    waypoint: str
    label: str
    room: str | None = None
    turn: float | None = None
    """Degrees the agent turned to leave this waypoint (relative to its heading on arrival); None if it did not leave."""
    objects: tuple[ViewObject, ...] = ()
    """Objects of the semantic map at this step (headings relative to the agent's heading then)."""
    answers: tuple[str, ...] = ()


# --------------------------------------------------------------------------- scanner
class ScanInput(BaseModel):
    """One of the K directional views."""

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)

    view_index: int
    heading_from: float
    heading_to: float
    image: ViewImage | None = None
    """The view's pixels; None in text-only worlds."""
    annotations: tuple[ViewObject, ...] = ()
    """What the environment knows is in this view (boxes in view pixels)."""
    captions: tuple[str, ...] = ()
    """Text descriptions of this view, in text worlds."""


class Detection(_Frozen):
    label: str
    box: tuple[int, int, int, int] | None = None
    """(x1, y1, x2, y2) in the view's pixels; None in text-only worlds."""
    heading: float | None = None
    """Degrees relative to the agent, when the detector knows it without a box (text worlds)."""
    elevation: float | None = Field(
        default=None, description="degrees above the horizon, for text worlds only; image detectors leave empty"
    )
    """Degrees above (+) or below (−) the horizon, when the detector knows it without a box (text worlds)."""
    distance: float | None = None
    attributes: tuple[str, ...] = ()


class ScanResult(_Frozen):
    view_index: int
    detections: tuple[Detection, ...] = ()


# --------------------------------------------------------------------------- orchestrator
class OrchestratorInput(_Frozen):
    """Context of eq. 4 and eq. 6: C_t, τ_t, I and H_query."""

    instruction: str
    trajectory_caption: str
    semantic_map: tuple[str, ...]
    """Lines of the ego-centric semantic map (eq. 3)."""
    objects: tuple[ViewObject, ...] = ()
    """The same map as structured entries (panorama boxes), for non-LLM implementations."""
    trajectory: tuple[StepSummary, ...] = ()
    """Structured history; ``trajectory_caption`` is its text."""
    candidates: tuple[CandidateInfo, ...]
    """This step's navigable candidates."""
    query_history: tuple[QueryAnswer, ...] = ()
    step: int = 0
    max_queries: int = 3
    room: str | None = None
    """The room the environment says the agent is in now (synthetic houses); None when it does not know."""


class VisualQuery(_Frozen):
    """Eq. 4: a visual query and its focus region; ``query=None`` means nothing needs asking."""

    query: str | None = Field(description="the question for the perception agent, or null if nothing needs asking")
    region: FocusRegion | None = Field(default=None, description="where the perception agent should look")
    reason: str = ""


class Sufficiency(_Frozen):
    """Eq. 6."""

    sufficient: bool
    reason: str = ""


class WaypointValue(_Frozen):
    waypoint: str = Field(description="a candidate's label or id")
    value: float = Field(description="semantic value in [0, 1]")
    reason: str = ""


class ValueInput(_Frozen):
    """Context of eq. 7."""

    instruction: str
    trajectory_caption: str
    semantic_map: tuple[str, ...]
    answers: tuple[QueryAnswer, ...]
    new_waypoints: tuple[CandidateInfo, ...]
    objects: tuple[ViewObject, ...] = ()
    trajectory: tuple[StepSummary, ...] = ()
    step: int = 0
    room: str | None = None
    """The room the environment says the agent is in now; None when it does not know."""


class SemanticValues(_Frozen):
    values: tuple[WaypointValue, ...] = ()


# --------------------------------------------------------------------------- perceiver
class PerceiveInput(BaseModel):
    """Eq. 5: the query and the crop O_t|R_focus (or, in text worlds, the covered sectors' text)."""

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)

    query: str
    region: FocusRegion
    crop: ViewImage | None = None
    annotations: tuple[ViewObject, ...] = ()
    """What the environment knows is inside the region (boxes in crop pixels)."""
    captions: tuple[str, ...] = ()
    tiles: tuple[ViewImage, ...] = ()
    """The same region as several images at full resolution, left to right (w/o PP: the whole
    panorama in 90° tiles, so no part is sent coarser than a focus crop); when given, these are the
    images a model is sent instead of ``crop``."""


class Perception(_Frozen):
    answer: str
    objects: tuple[ViewObject, ...] = Field(default=(), exclude=False, description="leave empty")
    """Objects the answer refers to (offline perceivers fill it; LLMs leave it empty)."""


# --------------------------------------------------------------------------- decider
class DecisionCandidate(_Frozen):
    """A top-k candidate with its BD-MCTS explanation and retrieved memory."""

    waypoint: str
    label: str
    heading: float | None = None
    """Degrees relative to the agent's heading for adjacent candidates; None when not in view."""
    distance: float
    """Metres along known edges from the current viewpoint."""
    elevation: float | None = None
    """Degrees up (+) or down (−) to an adjacent candidate (stairs); None when not adjacent."""
    semantic_value: float | None = None
    path_value: float | None = None
    score: float | None = None
    path: tuple[str, ...] = ()
    """Labels along the root→candidate path of the search tree."""
    adjacent: bool = True
    """A navigable neighbour of the current waypoint (else reached along known edges)."""
    memory: tuple[str, ...] = ()
    """Memory-bank contexts along the root→candidate path, oldest first, bounded in size."""
    start_hops: int | None = None
    """Fewest observed edges from the episode's start to this candidate (an upper bound of the true
    graph's count); None when not given (the NavGPT- and MapGPT-style inputs)."""


class DecideInput(_Frozen):
    instruction: str
    trajectory_caption: str
    current_context: str
    """S_t as text: semantic map and this step's answers."""
    candidates: tuple[DecisionCandidate, ...]
    step: int = 0
    max_steps: int = 15
    trajectory: tuple[StepSummary, ...] = ()
    objects: tuple[ViewObject, ...] = ()
    """The current semantic map, structured."""
    answers: tuple[QueryAnswer, ...] = ()
    """This step's perception answers."""
    views: tuple[ViewImage, ...] = ()
    """Images for the decision (MapGPT-style baseline: all K views); empty for ProFocus."""
    note: str = ""
    """Feedback for a repair turn (e.g. the previous reply named a waypoint that is not a candidate)."""
    room: str | None = None
    """The room the environment says the agent is in now; None when it does not know."""
    start_hops: int | None = None
    """Fewest edges from the episode's start to here over the edges observed so far (at least the
    true graph's count); None when not known."""


class NavGPTInput(DecideInput):
    """The NavGPT-style decision (Zhou et al. 2024): ``current_context`` is the current viewpoint's
    per-direction observation; the candidates are the adjacent viewpoints it lists."""

    history: str = ""
    """The earlier steps: the start, then each step's reasoning, action and the scene it reached."""
    jump_targets: tuple[tuple[str, str], ...] = ()
    """``(label, waypoint)`` of the other viewpoints the agent has observed: NavGPT may name one of
    them too, and the agent walks there along known edges."""


class MapGPTInput(DecideInput):
    """The MapGPT-style decision (Chen et al. 2024): the candidates are the adjacent places, labelled by
    place number; ``views`` are the images of every observed place, in place order."""

    history: str = ""
    """The options chosen so far: ``step 0: turn left to Place 3 (Image 3), …``."""
    places: str = ""
    """The visited places in order, repeats included: ``Place 0 2 5 2``."""
    map: str = ""
    """One line per visited place: the places it connects to."""
    supplementary: str = ""
    """Places seen but neither visited nor an option now."""
    previous_plan: str = ""
    """The plan the model wrote at the previous step."""
    options: str = ""
    """What can be done now, one option a line (``stop`` only from step 3 on)."""
    images: str = ""
    """One line per observed place's image, in the order the images are attached (or, in text
    worlds, the text that stands in for the image)."""
    stop_allowed: bool = True


class Decision(_Frozen):
    action: Literal["move", "stop"]
    waypoint: str | None = Field(default=None, description="the chosen candidate's label or id when action is move")
    reason: str = ""


class PlannedDecision(Decision):
    """A decision with the multi-step plan the model writes for itself (MapGPT's "New Planning"),
    read back at the next step."""

    plan: str = Field(default="", description="the updated multi-step plan, read back at the next step")


# --------------------------------------------------------------------------- records
class CallRecord(BaseModel):
    """Cost and provenance of one role call (plain data: it goes into graph state and results)."""

    model_config = ConfigDict(extra="forbid")

    role: str
    step: int | None = None
    """The episode step the call belongs to (set by the graph's nodes)."""
    call: str
    """Which call of the role: ``detect``, ``query``, ``sufficiency``, ``value``, ``answer``, ``decide`` …"""
    model: str = "offline"
    prompt_ref: str | None = None
    input_tokens: int = 0
    output_tokens: int = 0
    """Every token the model wrote, billed as output: the answer and, for a thinking model, its reasoning."""
    reasoning_tokens: int = 0
    """Of ``output_tokens``, those the model spent reasoning (its answer is the rest)."""
    cached_input_tokens: int = 0
    cache_hit: bool = False
    """The whole reply came from the response cache (no tokens billed)."""
    images: int = 0
    """Images that reached a model: once per reply it sent (a repair turn sends them again); none for a
    cache hit or a call that got no reply."""
    pixels: int = 0
    """Pixels of those images, as sent (after downscaling)."""
    seconds: float = 0.0
    started_at: float | None = None
    """Wall-clock time (``time.time()``) the call started: with ``seconds``, when it was in flight, so calls
    that overlap can be told from calls made one after another (the critical path)."""
    retries: int = 0
    repair_turns: int = 0
    discarded: bool = False
    """A speculative call whose answer the graph did not use (``Context.speculate``): its tokens were spent."""
    fallback: str | None = None
    """Why the output is a fallback rather than the model's own answer, or None."""
    notes: list[str] = Field(default_factory=list)
    """Other recorded events (clipped values, unknown waypoint names, …)."""


# --------------------------------------------------------------------------- waypoint names
_WRAP = "\"'`[](){}<>*. "
_PREFIX = re.compile(r"^(?:waypoint|candidate|place|label|id)\s*[:#]?\s*", re.IGNORECASE)


def clean_waypoint_name(name: str) -> str:
    """A model's name for a waypoint without surrounding quotes, brackets, dots and a leading
    ``waypoint``/``candidate``/``place``/``label``/``id``: ``"[Waypoint W2]."`` → ``W2``."""
    s = name.strip()
    for _ in range(3):
        s = _PREFIX.sub("", s.strip(_WRAP)).strip(_WRAP)
    return s


def resolve_waypoint(name: str | None, known: Iterable[tuple[str, str]]) -> str | None:
    """The one rule for what a model's waypoint name refers to.

    ``known`` holds ``(label, waypoint_id)`` pairs (the candidates the model was shown). A name
    matches a label (``W3``) or an id, exactly after :func:`clean_waypoint_name`, else ignoring case.
    Returns the waypoint id, or None when nothing matches.
    """
    if not name:
        return None
    pairs = list(known)
    key = clean_waypoint_name(name)
    for label, wid in pairs:
        if key in (label, wid):
            return wid
    low = key.casefold()
    for label, wid in pairs:
        if low in (label.casefold(), wid.casefold()):
            return wid
    return None
