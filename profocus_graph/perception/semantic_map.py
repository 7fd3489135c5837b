"""The ego-centric semantic map C_t (§3.2, eqs. 2–3): detections → headings, depths, text lines.

Image worlds: the scanner returns boxes in view pixels; each is mapped to the panorama
(:func:`~profocus_graph.perception.directional_views.view_box_to_panorama_box`), its heading is eq. 2
``h = π·(x1 + x2 − F)/F`` and its depth comes from a :class:`DepthEstimator`. Text worlds: the
detection carries ``heading`` (degrees relative) and ``distance`` itself, and may carry a box
already in a (virtual) panorama frame (``box_frame="panorama"``).

The same object is usually seen by two overlapping views; duplicates are merged (same label,
different views, overlapping panorama boxes — wrap-aware — or, without boxes, headings within
``merge_heading`` degrees), keeping the entry of the view that sees it most centrally, since
a pinhole view cuts and stretches objects near its edges. Entries are then sorted by heading,
then label, so the map's text is deterministic.

Text form (eq. 3), one line per entry::

    turn left 35 degrees, blue wooden chair (bounding box [412, 230, 598, 371]) at 2.4 meters

Ours where the paper is silent: headings are rounded to whole degrees; within ``straight_within``
(default 10°) the direction reads ``go straight``, since "turn left 3 degrees" asks the reader for a
precision the box does not have; ``turn around`` is off by default (the paper's form is only
"turn left/right h degrees") and can be enabled with ``around_beyond``; attributes go before the
label; seam-crossing boxes are printed in their canonical form (``x2 > F``, see
:mod:`profocus_graph.perception.geometry`). Where no entry has a depth (a world without depth, no
depth model) the map says so once, in a first line (:data:`NO_DEPTH_LINE`), and the object lines
carry no distance; where only some lack one, those read ``at unknown distance``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Literal, Protocol

import numpy as np

from profocus_graph.contracts import Detection, ScanResult
from profocus_graph.perception.directional_views import ViewSpec, view_box_to_panorama_box
from profocus_graph.perception.geometry import (
    Box,
    heading_deg_to_x,
    normalize_pano_box,
    pano_box_iomin,
    round_half_up,
    wrap_deg,
    y_to_elevation_deg,
)

_EDGE_PIXELS = 1.5
"""A box edge this close (panorama pixels) to a view border was cut by it; pieces this close meet."""

__all__ = [
    "MapEntry",
    "DepthEstimator",
    "NoDepth",
    "DepthMapEstimator",
    "box_heading",
    "box_heading_deg",
    "box_elevation_deg",
    "semantic_map_from_detections",
    "merge_duplicates",
    "sort_entries",
    "direction_text",
    "semantic_map_line",
    "semantic_map_lines",
    "NO_DEPTH_LINE",
]

NO_DEPTH_LINE = "(no depth at this viewpoint: object distances are unknown)"
"""The first line of a semantic map none of whose objects has a distance."""


@dataclass(frozen=True, slots=True, kw_only=True)
class MapEntry:
    """One element ``(h_i, obj_i(b_i), d_i)`` of C_t (eq. 3)."""

    label: str
    attributes: tuple[str, ...] = ()
    box: Box | None = None
    """Panorama box, canonical seam form; None in text worlds without one."""
    heading: float
    """Degrees relative to the agent, (−180, 180], negative = left."""
    elevation: float | None = None
    """Degrees of the box centre, or the detector's own when it has no box; None when unknown."""
    depth: float | None = None
    """Metres, or None when unknown."""
    view_index: int | None = None
    """The view the entry was taken from (after merging: the most central one)."""


# --------------------------------------------------------------------------- eq. 2
def box_heading(box: Sequence[float], width: int) -> float:
    """Eq. 2: ``h = π·(x1 + x2 − F)/F`` in radians, wrapped to (−π, π] for seam-crossing boxes."""
    x1, _, x2, _ = box
    h = math.pi * (x1 + x2 - width) / width
    return math.radians(wrap_deg(math.degrees(h)))


def box_heading_deg(box: Sequence[float], width: int) -> float:
    """Eq. 2 in degrees relative, (−180, 180]."""
    x1, _, x2, _ = box
    return wrap_deg(180.0 * (x1 + x2 - width) / width)


def box_elevation_deg(box: Sequence[float], height: int) -> float:
    """Elevation of the box centre row, degrees (the vertical analogue of eq. 2)."""
    return y_to_elevation_deg((box[1] + box[3]) / 2.0, height)


# --------------------------------------------------------------------------- depth
class DepthEstimator(Protocol):
    """``f_depth``: metres to the object in a panorama box, or None when it cannot tell."""

    def __call__(self, box: Box, panorama_size: tuple[int, int]) -> float | None: ...


class NoDepth:
    """The estimator of worlds without depth: always unknown."""

    def __call__(self, box: Box, panorama_size: tuple[int, int]) -> float | None:
        return None


class DepthMapEstimator:
    """Median of the environment's depth map inside the box.

    The paper takes depth inside a SAM2 mask of the object (``d_i ← f_depth(O_t, m_i)``); we have no
    segmenter, and the median of the box is the stand-in: it ignores the background around a
    compact object as long as the object fills more than half of its box. Invalid depths (≤ 0, NaN,
    inf — holes and sky in rendered or sensor depth) are ignored; a box with none valid gives None.
    The depth map may have another resolution than the panorama; the box is scaled to it.
    """

    def __init__(self, depth: np.ndarray) -> None:
        if depth.ndim != 2:
            raise ValueError(f"DepthMapEstimator: depth must be an H×W array, got shape {depth.shape}")
        self.depth = depth

    def __call__(self, box: Box, panorama_size: tuple[int, int]) -> float | None:
        width, height = panorama_size
        dh, dw = self.depth.shape
        x1, y1, x2, y2 = normalize_pano_box(box, width)
        c1, c2 = math.floor(x1 * dw / width), math.ceil(x2 * dw / width)
        r1 = min(max(math.floor(y1 * dh / height), 0), dh)
        r2 = min(max(math.ceil(y2 * dh / height), 0), dh)
        cols = np.arange(c1, max(c2, c1 + 1)) % dw  # modulo: seam-crossing boxes read both edges
        values = self.depth[r1 : max(r2, r1 + 1)][:, cols].astype(np.float64).ravel()
        values = values[np.isfinite(values) & (values > 0.0)]
        return float(np.median(values)) if values.size else None


# --------------------------------------------------------------------------- building the map
def _entry(
    det: Detection,
    view_index: int,
    spec: ViewSpec | None,
    panorama_size: tuple[int, int] | None,
    depth: DepthEstimator,
    box_frame: Literal["view", "panorama"],
) -> MapEntry:
    box: Box | None = None
    if det.box is not None:
        if panorama_size is None:
            raise ValueError(
                f"semantic map: view {view_index} detection {det.label!r} has a box but no panorama_size was given"
            )
        if box_frame == "panorama":
            box = normalize_pano_box(det.box, panorama_size[0])
        elif spec is None:
            raise ValueError(
                f"semantic map: view {view_index} detection {det.label!r} has a box in view pixels but no "
                "ViewSpec with that index was given (pass views=, or box_frame='panorama')"
            )
        else:
            box = view_box_to_panorama_box(spec, det.box, panorama_size)
    if box is not None:
        heading = box_heading_deg(box, panorama_size[0])  # type: ignore[index]
        elevation: float | None = box_elevation_deg(box, panorama_size[1])  # type: ignore[index]
    elif det.heading is not None:
        heading, elevation = wrap_deg(det.heading), det.elevation
    elif spec is not None:
        heading, elevation = spec.heading, None  # the detector only said "in this view"
    else:
        raise ValueError(f"semantic map: view {view_index} detection {det.label!r} has neither a box nor a heading")
    # A distance the detector knows (text worlds) beats an estimate from pixels.
    d = det.distance
    if d is None and box is not None:
        d = depth(box, panorama_size)  # type: ignore[arg-type]
    return MapEntry(
        label=det.label.strip(),
        attributes=tuple(det.attributes),
        box=box,
        heading=heading,
        elevation=elevation,
        depth=d,
        view_index=view_index,
    )


def semantic_map_from_detections(
    results: Iterable[ScanResult],
    *,
    views: Sequence[ViewSpec] | None = None,
    panorama_size: tuple[int, int] | None = None,
    depth: DepthEstimator | None = None,
    box_frame: Literal["view", "panorama"] = "view",
    merge: bool = True,
    merge_overlap: float = 0.5,
    merge_heading: float = 2.0,
    merge_depth: float = 0.5,
) -> list[MapEntry]:
    """C_t (eq. 3) from the K scan results: map, merge duplicates across views, sort.

    ``views`` are the specs the results' ``view_index`` refer to (needed for boxes in view pixels
    and for choosing the most central duplicate); ``panorama_size`` is ``(F, H)``. Detections
    without a box use their ``heading`` (degrees relative), else the view's centre heading.
    """
    by_index = {s.index: s for s in views or ()}
    est = depth if depth is not None else NoDepth()
    entries = [
        _entry(det, r.view_index, by_index.get(r.view_index), panorama_size, est, box_frame)
        for r in sorted(results, key=lambda r: r.view_index)  # Send fan-out order is not a contract
        for det in r.detections
    ]
    if merge:
        entries = merge_duplicates(
            entries,
            views=views,
            panorama_width=panorama_size[0] if panorama_size else None,
            overlap=merge_overlap,
            heading_tolerance=merge_heading,
            depth_tolerance=merge_depth,
            panorama_height=panorama_size[1] if panorama_size else None,
        )
    return sort_entries(entries)


def _centrality(entry: MapEntry, by_index: dict[int, ViewSpec]) -> float:
    spec = by_index.get(entry.view_index) if entry.view_index is not None else None
    return abs(wrap_deg(entry.heading - spec.heading)) if spec is not None else 0.0


def _cut_sides(entry: MapEntry, by_index: dict[int, ViewSpec], width: int | None) -> tuple[bool, bool]:
    """Whether the entry's panorama box ends at its view's left / right edge (within a pixel): the
    view cut the object there, so the object goes on beyond."""
    spec = by_index.get(entry.view_index) if entry.view_index is not None else None
    if entry.box is None or spec is None or width is None:
        return False, False
    x1, _, x2, _ = entry.box
    left = heading_deg_to_x(spec.heading_from, width)
    right = heading_deg_to_x(spec.heading_to, width)

    def near(x: float, edge: float) -> bool:
        d = (x - edge) % width
        return min(d, width - d) <= _EDGE_PIXELS

    return near(x1, left), near(x2, right)


def _shifted(anchor: Box, box: Box, width: int) -> Box:
    """``box`` moved by −F, 0 or +F to the placement whose centre is nearest ``anchor``'s (the seam is no edge)."""
    centre, mid = (anchor[0] + anchor[2]) / 2.0, (box[0] + box[2]) / 2.0
    shift = min((0, -width, width), key=lambda sh: abs(mid + sh - centre))
    return (box[0] + shift, box[1], box[2] + shift, box[3])


def _pieces(a: MapEntry, b: MapEntry, by_index: dict[int, ViewSpec], width: int | None) -> bool:
    """Two boxes of one label that meet (or overlap) where a view border cut one of them: the two
    pieces of one object wider than the overlap of the views."""
    if width is None or a.box is None or b.box is None or a.label.lower() != b.label.lower():
        return False
    sb = _shifted(a.box, b.box, width)
    if min(a.box[3], sb[3]) - max(a.box[1], sb[1]) <= 0:
        return False  # no shared rows
    a_cut, b_cut = _cut_sides(a, by_index, width), _cut_sides(b, by_index, width)
    if sb[0] >= a.box[0]:  # b lies to the right of a: a's right edge meets b's left edge
        meets = sb[0] - a.box[2] <= _EDGE_PIXELS
        return meets and (a_cut[1] or b_cut[0])
    meets = a.box[0] - sb[2] <= _EDGE_PIXELS
    return meets and (a_cut[0] or b_cut[1])


def _union(keeper: MapEntry, others: Sequence[MapEntry], width: int, height: int | None) -> MapEntry:
    """The keeper with the box holding every piece, and the heading (eq. 2) and elevation of that box."""
    x1, y1, x2, y2 = keeper.box  # type: ignore[misc]
    for o in others:
        if o.box is None:
            continue
        ox1, oy1, ox2, oy2 = _shifted(keeper.box, o.box, width)  # type: ignore[arg-type]
        x1, y1, x2, y2 = min(x1, ox1), min(y1, oy1), max(x2, ox2), max(y2, oy2)
    box = normalize_pano_box((x1, y1, min(x2, x1 + width), y2), width)
    elevation = box_elevation_deg(box, height) if height is not None else keeper.elevation
    return replace(keeper, box=box, heading=box_heading_deg(box, width), elevation=elevation)


def _same_object(
    a: MapEntry, b: MapEntry, width: int | None, overlap: float, heading_tolerance: float, depth_tolerance: float
) -> bool:
    if a.label.lower() != b.label.lower():
        return False
    if a.box is not None and b.box is not None and width is not None:
        return pano_box_iomin(a.box, b.box, width) >= overlap
    if abs(wrap_deg(a.heading - b.heading)) > heading_tolerance:
        return False
    return a.depth is None or b.depth is None or abs(a.depth - b.depth) <= depth_tolerance


def _cluster(
    entries: Sequence[MapEntry],
    by_index: dict[int, ViewSpec],
    width: int | None,
    tolerances: tuple[float, float, float],
) -> list[tuple[MapEntry, set[int | None], list[MapEntry]]]:
    """Entries grouped into objects, most central first; each group is (keeper, views, the others)."""
    order = sorted(
        range(len(entries)), key=lambda i: (_centrality(entries[i], by_index), entries[i].view_index or 0, i)
    )
    clusters: list[tuple[MapEntry, set[int | None], list[MapEntry]]] = []
    for i in order:
        e = entries[i]
        for keeper, seen, others in clusters:
            if e.view_index in seen:
                continue
            if _same_object(keeper, e, width, *tolerances) or any(
                _pieces(m, e, by_index, width) for m in (keeper, *others)
            ):
                seen.add(e.view_index)
                others.append(e)
                break
        else:
            clusters.append((e, {e.view_index}, []))
    return clusters


def merge_duplicates(
    entries: Sequence[MapEntry],
    *,
    views: Sequence[ViewSpec] | None = None,
    panorama_width: int | None = None,
    overlap: float = 0.5,
    heading_tolerance: float = 2.0,
    depth_tolerance: float = 0.5,
    panorama_height: int | None = None,
) -> list[MapEntry]:
    """Merge the entries that are one object seen from several views.

    Two entries are one object when they share a label (case-insensitive), come from different
    views, and either their panorama boxes overlap by ``overlap`` of the smaller box (wrap-aware),
    or — when one has no box — their headings differ by at most ``heading_tolerance`` degrees and
    their depths (when both known) by at most ``depth_tolerance`` metres. Entries from one view are
    never merged with each other: a detector that reports two chairs side by side means two.

    An object wider than the views' overlap (a long sofa, a kitchen counter) reaches past both
    edges of a view: each view sees a *piece*, cut by its border. Two boxes of one label that meet
    or overlap at a view border that cut one of them (the box ends within a pixel of it) are pieces
    of one object too, whatever their overlap; the merged entry gets the box holding all its pieces,
    and the heading (eq. 2) and elevation of that box.

    The kept entry is the most central (smallest angle between its heading and its view's centre);
    attributes and depth it lacks are taken from the first duplicate that has them.
    """
    by_index = {s.index: s for s in views or ()}
    width = panorama_width
    clusters = _cluster(entries, by_index, width, (overlap, heading_tolerance, depth_tolerance))
    merged = []
    for keeper, _, others in clusters:
        group = (keeper, *others)
        if width is not None and keeper.box is not None and any(any(_cut_sides(e, by_index, width)) for e in group):
            keeper = _union(keeper, others, width, panorama_height)
        if not keeper.attributes:
            keeper = replace(keeper, attributes=next((o.attributes for o in others if o.attributes), ()))
        if keeper.depth is None:
            keeper = replace(keeper, depth=next((o.depth for o in others if o.depth is not None), None))
        merged.append(keeper)
    return merged


def sort_entries(entries: Iterable[MapEntry]) -> list[MapEntry]:
    """Deterministic order: by heading (left to right), then label, then box and depth."""
    return sorted(
        entries,
        key=lambda e: (e.heading, e.label, e.box or (), -1.0 if e.depth is None else e.depth, e.attributes),
    )


# --------------------------------------------------------------------------- eq. 3 as text
def direction_text(heading: float, *, straight_within: float = 10.0, around_beyond: float | None = None) -> str:
    """``turn left 35 degrees`` / ``turn right 120 degrees`` / ``go straight`` for a heading in degrees."""
    deg = round_half_up(abs(wrap_deg(heading)))  # halves away from zero: ±10.5 → 11
    if deg <= straight_within:
        return "go straight"
    if around_beyond is not None and deg >= around_beyond:
        return "turn around"
    side = "left" if wrap_deg(heading) < 0 else "right"
    return f"turn {side} {deg} degrees"


def semantic_map_line(
    entry: MapEntry,
    *,
    straight_within: float = 10.0,
    around_beyond: float | None = None,
    show_box: bool = True,
    show_distance: bool = True,
) -> str:
    """Eq. 3 as the paper writes it: ``turn left/right h degrees, obj (bounding box b) at d meters``
    (``show_distance=False``: without the distance clause, for a map that says once it has none)."""
    name = " ".join((*entry.attributes, entry.label))
    box = ""
    if show_box and entry.box is not None:
        box = " (bounding box [{}, {}, {}, {}])".format(*entry.box)
    dist = ""
    if show_distance:
        dist = " at unknown distance" if entry.depth is None else f" at {entry.depth:.1f} meters"
    direction = direction_text(entry.heading, straight_within=straight_within, around_beyond=around_beyond)
    return f"{direction}, {name}{box}{dist}"


def semantic_map_lines(
    entries: Iterable[MapEntry],
    *,
    straight_within: float = 10.0,
    around_beyond: float | None = None,
    show_box: bool = True,
) -> list[str]:
    """The text of C_t, one line per entry, in the entries' order; when entries exist and none has a
    depth, :data:`NO_DEPTH_LINE` first and no distance on the object lines.

    A line that repeats an earlier one word for word is left out: without boxes, the sightings of
    one noun at one heading and different heights (a text world's ``middle:`` and ``top:`` captions
    of a sector) read the same, and the reader learns nothing from the second. The entries (the
    step's objects) keep both."""
    entries = list(entries)
    no_depth = bool(entries) and all(e.depth is None for e in entries)
    lines = [
        semantic_map_line(
            e,
            straight_within=straight_within,
            around_beyond=around_beyond,
            show_box=show_box,
            show_distance=not no_depth,
        )
        for e in entries
    ]
    lines = list(dict.fromkeys(lines))
    return [NO_DEPTH_LINE, *lines] if no_depth else lines
