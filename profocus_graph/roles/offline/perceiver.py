"""The offline perception agent (eq. 5) and the passive describer of the w/o-PP ablation.

**OfflinePerceiver** answers from the crop ``O_t|R_focus``. For each annotated object inside the
region (boxes in crop pixels) it measures the colour from the crop's pixels
(:func:`~.colour.measure_colour`) and reads the material from the annotation's attributes when the
environment has one (a material is a texture, which a crop this close shows; colour is never read
from the annotation). Objects the query names come first in the answer. In text worlds (no crop)
it answers from the annotations inside the region and the captions: an annotated object is asked
about when the query names its category or its head word (*Is the office chair at right 40° the
chair?*); each gets the colour and material words the covered sectors' captions write right before
its noun, and the answer quotes those sentences. An attribute query (*What colour and material is
…*) about a noun only the captions mention reports that noun at the region's centre; an object
query (*Is the … ?*) reports only what is annotated, followed by the region's other annotated
objects (what is next to it), so a caption's passing mention never stands in for a real object.

**OfflineDescriber** gets the whole panorama as the crop and describes every annotated object
passively, as a VLM given the full panorama under the passive path's pixel budget would: the
panorama is first downscaled to at most ``max_pixels`` (default 0.25 MP, area interpolation) and
colours are measured there, so an object that shrinks below a few pixels loses its colour, and
materials are reported only for objects at least :data:`MATERIAL_MIN_PIXELS` pixels large in the
downscaled image. Passive perception is coarser by construction, not by fiat.
"""

from __future__ import annotations

import math
import re

import cv2
from langchain_core.runnables import RunnableConfig

from profocus_graph.contracts import CallRecord, PerceiveInput, Perception, ViewObject
from profocus_graph.roles.base import Role
from profocus_graph.roles.offline.colour import measure_colour
from profocus_graph.roles.offline.goal import singular
from profocus_graph.roles.offline.orchestrator import where
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.vocabulary import COLOURS, MATERIALS, canonical, find_nouns, tokens

__all__ = ["OfflinePerceiver", "OfflineDescriber", "DESCRIBE_MAX_PIXELS", "MATERIAL_MIN_PIXELS"]

DESCRIBE_MAX_PIXELS = DEFAULT.describe_max_pixels
MATERIAL_MIN_PIXELS = DEFAULT.material_min_pixels


def _materials(obj: ViewObject) -> tuple[str, ...]:
    return tuple(MATERIALS[a] for a in obj.attributes if a in MATERIALS)


def _queried(query: str) -> set[str]:
    return {cat for _, _, cat in find_nouns(tokens(query))}


def _phrase(o: ViewObject) -> str:
    return " ".join((*o.attributes, o.name))


def _answer(objects: list[ViewObject], query: str, empty: str) -> str:
    if not objects:
        return empty
    parts = []
    for o in objects:
        dist = f", {o.distance:.1f} m away" if o.distance is not None else ""
        parts.append(f"a {_phrase(o)} at {where(o.heading)}{dist}")
    return "I see " + "; ".join(parts) + "."


def _order(objects: list[ViewObject], wanted: set[str]) -> list[ViewObject]:
    return sorted(objects, key=lambda o: (canonical(o.name) not in wanted, abs(o.heading), o.name, o.heading))


def _caption_attributes(captions: tuple[str, ...], noun: str) -> tuple[str | None, str | None, list[str]]:
    """(colour, material, sentences) written about ``noun`` in the captions."""
    colour = material = None
    sentences = []
    for line in captions:
        body = line.split(":", 1)[1] if re.match(r"^from -?\d", line) else line
        for part in re.split(r"[\n.]", body):
            words = tokens(part)
            hits = [(i, j) for i, j, cat in find_nouns(words) if cat == noun]
            if not hits:
                continue
            sentences.append(part.strip())
            for i, _ in hits:
                for w in words[max(0, i - 3) : i]:
                    if colour is None and w in COLOURS:
                        colour = COLOURS[w]
                    if material is None and w in MATERIALS:
                        material = MATERIALS[w]
    return colour, material, sentences


def _asked_about(query: str, wanted: set[str], obj: ViewObject) -> bool:
    """The query names the object's category or its head word (singular forms)."""
    if canonical(obj.name) in wanted:
        return True
    words = {singular(w) for w in tokens(query)}
    name = tokens(obj.name)
    return bool(name) and singular(name[-1]) in words


def _text_answer(inp: PerceiveInput, wanted: set[str]) -> Perception:
    """A text world's answer: annotations asked about (with caption attributes), then the rest."""
    object_query = not re.match(r"\s*what colou?r", inp.query, re.I)
    found, lines = [], []
    asked = [a for a in inp.annotations if _asked_about(inp.query, wanted, a)]
    for noun in sorted(wanted | {canonical(a.name) or a.name for a in asked}):
        colour, material, sentences = _caption_attributes(inp.captions, noun)
        lines.extend(x for x in sentences if x not in lines)
        attrs = tuple(x for x in (colour, material) if x)
        hits = [a for a in asked if (canonical(a.name) or a.name) == noun]
        found.extend(a.model_copy(update={"attributes": attrs or a.attributes}) for a in hits)
        if not hits and sentences and not object_query and noun in wanted:
            found.append(ViewObject(name=noun, heading=inp.region.center, attributes=attrs))
    found = _order(found, wanted)
    if object_query:
        found += sorted((a for a in inp.annotations if a not in asked), key=lambda o: (abs(o.heading), o.name))
    answer = _answer(found, inp.query, "Nothing like that is described in this direction.")
    if lines:
        answer += " Captions: " + " | ".join(lines[:4])
    return Perception(answer=answer, objects=tuple(found))


class OfflinePerceiver(Role[PerceiveInput, Perception]):
    """Answers a focused query from the crop's pixels (image worlds) or the annotations and captions
    (text worlds)."""

    role = "perceiver"
    call_name = "answer"

    def __init__(self, *, settings: OfflineSettings = DEFAULT) -> None:
        self.settings = settings

    async def acall(self, input: PerceiveInput, config: RunnableConfig | None = None) -> tuple[Perception, CallRecord]:
        wanted = _queried(input.query)
        if input.crop is None:
            return _text_answer(input, wanted), CallRecord(role=self.role, call=self.call_name, model="offline")
        pixels = input.crop.pixels
        found = []
        for a in input.annotations:
            colour, _ = measure_colour(pixels, a.box)
            attrs = ((colour,) if colour else ()) + _materials(a)
            found.append(a.model_copy(update={"attributes": attrs}))
        found = _order(found, wanted)
        w, h = input.crop.size
        out = Perception(answer=_answer(found, input.query, "I see none of that in this region."), objects=tuple(found))
        return out, CallRecord(role=self.role, call=self.call_name, model="offline", images=1, pixels=w * h)


class OfflineDescriber(Role[PerceiveInput, Perception]):
    """The w/o-PP passive description of the whole panorama (see module doc)."""

    role = "perceiver"
    call_name = "describe"

    def __init__(self, *, settings: OfflineSettings = DEFAULT) -> None:
        self.settings = settings
        self.max_pixels = settings.describe_max_pixels

    async def acall(self, input: PerceiveInput, config: RunnableConfig | None = None) -> tuple[Perception, CallRecord]:
        if input.crop is None:
            found = sorted(input.annotations, key=lambda o: (o.heading, o.name))
            return (
                Perception(
                    answer=_answer(list(found), input.query, "Nothing is annotated here."), objects=tuple(found)
                ),
                CallRecord(role=self.role, call=self.call_name, model="offline"),
            )
        pixels = input.crop.pixels
        h, w = pixels.shape[:2]
        s = min(1.0, math.sqrt(self.max_pixels / float(w * h)))
        if s < 1.0:
            nw, nh = max(1, int(w * s)), max(1, int(h * s))
            small = cv2.resize(pixels, (nw, nh), interpolation=cv2.INTER_AREA)
            sx, sy = nw / w, nh / h
        else:
            small, sx, sy = pixels, 1.0, 1.0
        found = []
        for a in input.annotations:
            box = None
            if a.box is not None:
                x1, y1, x2, y2 = a.box
                box = (
                    int(math.floor(x1 * sx)),
                    int(math.floor(y1 * sy)),
                    int(math.ceil(x2 * sx)),
                    int(math.ceil(y2 * sy)),
                )
            colour, _ = measure_colour(small, box)
            size = (box[2] - box[0]) * (box[3] - box[1]) if box else 0
            attrs = ((colour,) if colour else ()) + (_materials(a) if size >= self.settings.material_min_pixels else ())
            found.append(a.model_copy(update={"attributes": attrs}))
        found.sort(key=lambda o: (o.heading, o.name))
        ph, pw = small.shape[:2]
        return (
            Perception(
                answer=_answer(found, input.query, "The panorama shows no annotated object."), objects=tuple(found)
            ),
            CallRecord(role=self.role, call=self.call_name, model="offline", images=1, pixels=pw * ph),
        )
