"""``OfflineScanner``: F_scan (eq. 1) as a category detector.

With an image, it reports each annotated object's label and box (view pixels) — categories only,
never colour or material: a detector gives categories, attributes are what proactive perception is
for, which keeps the w/o-PP ablation meaningful. Without an image (text worlds), it reports the
annotations with their heading and distance, and the vocabulary nouns it finds in the view's
captions. A caption noun is placed at the centre of the caption's sector (``from A to B degrees:``)
and at the pitch of the view its caption describes: NavGPT captions three views per sector,
``down:`` −30°, ``middle:`` 0° and ``top:`` +30°, so stairs that a ``top:`` caption names are seen
above the horizon, as an annotation's would be. A noun of the ``down:`` caption (whose centre ray
meets the floor about 2.6 m away from a 1.5 m camera) gets the distance ``down_distance``
(:class:`~.settings.OfflineSettings`); other caption nouns have an unknown distance. Annotations
keep their elevation (stairs seen below the horizon lead down).
"""

from __future__ import annotations

import re

from langchain_core.runnables import RunnableConfig

from profocus_graph.contracts import CallRecord, Detection, ScanInput, ScanResult
from profocus_graph.perception.geometry import wrap_deg
from profocus_graph.roles.base import Role
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.vocabulary import find_nouns, tokens

__all__ = ["OfflineScanner", "caption_detections", "DOWN_DISTANCE"]

DOWN_DISTANCE = DEFAULT.down_distance
_LEVELS = {"down": -30.0, "middle": 0.0, "top": 30.0}
"""Elevation of a caption's view: NavGPT captions three views per sector, pitched 30° down, level and 30° up."""
_RANGE = re.compile(r"^from (-?\d+(?:\.\d+)?) to (-?\d+(?:\.\d+)?) degrees(, summary)?:\s*(.*)$", re.S)


def _sector_centre(a: float, b: float) -> float:
    width = (b - a) % 360.0 or 360.0
    return wrap_deg(a + width / 2.0)


def caption_detections(
    captions: tuple[str, ...], heading_from: float, heading_to: float, *, down_distance: float = DOWN_DISTANCE
) -> list[Detection]:
    """Vocabulary nouns of caption lines, one detection per (noun, sector, level), deterministic order."""
    seen: set[tuple[str, float, str]] = set()
    out: list[Detection] = []
    for line in captions:
        m = _RANGE.match(line.strip())
        if m:
            heading = _sector_centre(float(m.group(1)), float(m.group(2)))
            if m.group(3):
                continue  # summaries repeat the captions
            body = m.group(4)
        else:
            heading, body = _sector_centre(heading_from, heading_to), line
        for part in body.split("\n"):
            level, _, text = part.partition(":") if re.match(r"^\s*(down|middle|top)\s*:", part) else ("", "", part)
            level = level.strip()
            distance = down_distance if level == "down" else None
            elevation = _LEVELS.get(level)
            for _, _, cat in find_nouns(tokens(text)):
                key = (cat, heading, level)  # the same noun in two views of a sector is two sightings
                if key not in seen:
                    seen.add(key)
                    out.append(Detection(label=cat, heading=heading, elevation=elevation, distance=distance))
    return out


class OfflineScanner(Role[ScanInput, ScanResult]):
    """Deterministic detector over the environment's annotations (see module doc)."""

    role = "scanner"
    call_name = "detect"

    def __init__(self, *, settings: OfflineSettings = DEFAULT) -> None:
        self.settings = settings

    async def acall(self, input: ScanInput, config: RunnableConfig | None = None) -> tuple[ScanResult, CallRecord]:
        dets: list[Detection] = []
        images = pixels = 0
        if input.image is not None:
            w, h = input.image.size
            images, pixels = 1, w * h
            for a in input.annotations:
                if a.box is not None:
                    dets.append(Detection(label=a.name, box=a.box))
                else:
                    dets.append(Detection(label=a.name, heading=a.heading, elevation=a.elevation, distance=a.distance))
        else:
            for a in input.annotations:
                dets.append(Detection(label=a.name, heading=a.heading, elevation=a.elevation, distance=a.distance))
            if self.settings.captions:
                dets.extend(
                    caption_detections(
                        input.captions,
                        input.heading_from,
                        input.heading_to,
                        down_distance=self.settings.down_distance,
                    )
                )
        record = CallRecord(role=self.role, call=self.call_name, model="offline", images=images, pixels=pixels)
        return ScanResult(view_index=input.view_index, detections=tuple(dets)), record
