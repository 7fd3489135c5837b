"""The ego-centric semantic map: eq. 2, depth, duplicate merging across views, eq. 3's text."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from profocus_graph.contracts import Detection, ScanResult
from profocus_graph.perception.directional_views import panorama_box_to_view_box, view_specs
from profocus_graph.perception.geometry import wrap_deg
from profocus_graph.perception.semantic_map import (
    DepthMapEstimator,
    MapEntry,
    NoDepth,
    box_elevation_deg,
    box_heading,
    box_heading_deg,
    direction_text,
    semantic_map_from_detections,
    semantic_map_line,
    semantic_map_lines,
)

PANO = (2048, 1024)
SPECS = view_specs()


# --------------------------------------------------------------------------- eq. 2
@pytest.mark.parametrize(
    ("box", "width", "degrees"),
    [
        ((450, 0, 550, 10), 1000, 0.0),  # centred: straight ahead
        ((0, 0, 100, 10), 1000, -162.0),  # 180·(100 − 1000)/1000
        ((750, 0, 850, 10), 1000, 108.0),  # 180·(1600 − 1000)/1000
        ((412, 230, 598, 371), 2048, 180.0 * (412 + 598 - 2048) / 2048),  # −91.23…
        ((990, 0, 1010, 10), 1000, 180.0),  # across the seam, canonical form
        ((990, 0, 1030, 10), 1000, -176.4),  # centre 1010 ≡ column 10: 180·(2020 − 1000)/1000 − 360
    ],
)
def test_eq2_heading_of_known_boxes(box, width, degrees):
    assert box_heading_deg(box, width) == pytest.approx(degrees)
    assert box_heading(box, width) == pytest.approx(math.radians(degrees))


def test_elevation_of_a_box_is_its_centre_row():
    assert box_elevation_deg((0, 0, 10, 512), 1024) == pytest.approx(45.0)
    assert box_elevation_deg((0, 500, 10, 524), 1024) == pytest.approx(0.0)


# --------------------------------------------------------------------------- depth
def test_depth_median_ignores_invalid_values():
    depth = np.full((10, 20), np.inf, np.float32)
    depth[2:5, 4:8] = [[1.0, 0.0, 2.0, -1.0], [3.0, np.nan, 5.0, np.inf], [0.0, 0.0, 4.0, 0.0]]
    est = DepthMapEstimator(depth)
    assert est((4, 2, 8, 5), (20, 10)) == pytest.approx(3.0)  # median of 1, 2, 3, 4, 5
    assert est((10, 6, 14, 9), (20, 10)) is None  # only inf there


def test_depth_map_of_another_resolution_and_a_seam_box():
    depth = np.zeros((5, 10), np.float32)
    depth[:, 0] = 2.0  # left edge
    depth[:, 9] = 4.0  # right edge
    est = DepthMapEstimator(depth)
    # panorama twice the depth map's size; a box of the last and first two columns
    assert est((18, 0, 22, 10), (20, 10)) == pytest.approx(3.0)
    assert NoDepth()((0, 0, 5, 5), (20, 10)) is None
    with pytest.raises(ValueError, match="H×W"):
        DepthMapEstimator(np.zeros((2, 2, 3)))


# --------------------------------------------------------------------------- eq. 3 text
def entry(**kw) -> MapEntry:
    kw.setdefault("label", "chair")
    kw.setdefault("heading", 0.0)
    return MapEntry(**kw)


def test_semantic_map_line_is_the_papers_form():
    e = entry(label="chair", attributes=("blue", "wooden"), box=(412, 230, 598, 371), heading=-35.2, depth=2.44)
    assert (
        semantic_map_line(e)
        == "turn left 35 degrees, blue wooden chair (bounding box [412, 230, 598, 371]) at 2.4 meters"
    )
    e = entry(label="sofa", box=(1500, 400, 1700, 600), heading=120.6, depth=None)
    assert (
        semantic_map_line(e) == "turn right 121 degrees, sofa (bounding box [1500, 400, 1700, 600]) at unknown distance"
    )


def test_text_world_lines_have_no_box_part():
    lines = semantic_map_lines(
        [entry(label="sofa", heading=-90.0, depth=3.0), entry(label="tv", heading=4.0, depth=1.26)]
    )
    assert lines == ["turn left 90 degrees, sofa at 3.0 meters", "go straight, tv at 1.3 meters"]


def test_straight_threshold_is_on_the_rounded_heading_and_turn_around_is_opt_in():
    assert direction_text(10.4) == "go straight"
    assert direction_text(-10.4) == "go straight"
    assert direction_text(10.6) == "turn right 11 degrees"
    assert direction_text(-170.0) == "turn left 170 degrees"
    assert direction_text(180.0) == "turn right 180 degrees"
    assert direction_text(-170.0, around_beyond=160.0) == "turn around"
    assert direction_text(5.0, straight_within=0.0) == "turn right 5 degrees"
    assert semantic_map_line(entry(box=(1, 2, 3, 4), depth=1.0), show_box=False) == "go straight, chair at 1.0 meters"


# --------------------------------------------------------------------------- building and merging
def seen_by(pano_box, label="chair", views=SPECS, **det):
    """ScanResults of every view that sees ``pano_box``, as a perfect detector would report it."""
    out = []
    for s in views:
        vb = panorama_box_to_view_box(s, pano_box, PANO)
        if vb is not None:
            out.append(ScanResult(view_index=s.index, detections=(Detection(label=label, box=vb, **det),)))
    return out


def test_one_object_seen_by_two_overlapping_views_is_one_entry_from_the_more_central_view():
    box = (1100, 450, 1180, 560)  # 13.4° … 27.4°: in view 4 (centre 0°) and view 5 (centre 45°)
    results = seen_by(box, attributes=("red",))
    assert [r.view_index for r in results] == [4, 5]
    depth = np.full((1024, 2048), 2.5, np.float32)
    (e,) = semantic_map_from_detections(results, views=SPECS, panorama_size=PANO, depth=DepthMapEstimator(depth))
    assert e.view_index == 4 and e.label == "chair" and e.attributes == ("red",)
    # Columns come back exactly; rows a little taller, since a view's straight box edge is a curve
    # on the panorama (view 4 sees it less slanted than view 5, so its box is the tighter one).
    assert abs(e.box[0] - box[0]) <= 1 and abs(e.box[2] - box[2]) <= 1
    assert box[1] - 8 <= e.box[1] <= box[1] and box[3] <= e.box[3] <= box[3] + 8
    assert e.heading == pytest.approx(20.4, abs=0.2) and e.depth == pytest.approx(2.5)
    assert semantic_map_lines([e]) == [
        f"turn right 20 degrees, red chair (bounding box [{', '.join(map(str, e.box))}]) at 2.5 meters"
    ]


def test_an_object_cut_at_a_views_edge_still_merges_with_its_whole_box():
    box = (1180, 450, 1300, 560)  # 27.4° … 48.5°: view 4 sees only up to 45°
    results = seen_by(box)
    (e,) = semantic_map_from_detections(results, views=SPECS, panorama_size=PANO)
    assert e.view_index == 5 and abs(e.box[2] - box[2]) <= 1


def test_pieces_of_one_wide_object_merge_across_view_borders_into_the_whole_box():
    # a counter from −80° to +20° (x 569 … 1138): wider than the views' 45° overlap, so view 5
    # (0° … 90°) sees only its right end, cut at its left border at 0°, which overlaps nothing of
    # view 3's piece (−80° … 0°, cut at its right border): two pieces, one object
    box = (569, 450, 1138, 560)
    results = seen_by(box, label="counter")
    assert [r.view_index for r in results] == [2, 3, 4, 5]
    (e,) = semantic_map_from_detections(results, views=SPECS, panorama_size=PANO)
    assert abs(e.box[0] - 569) <= 1 and abs(e.box[2] - 1138) <= 1
    assert e.heading == pytest.approx(180.0 * (569 + 1138 - 2048) / 2048, abs=0.2)  # −29.97°, not view 3's −40°


def test_two_objects_that_only_touch_are_not_pieces_of_one():
    # two sofas side by side, each whole in its view (no border cuts either): two entries
    left = panorama_box_to_view_box(SPECS[3], (683, 450, 910, 560), PANO)  # −60° … −20°, inside view 3
    right = panorama_box_to_view_box(SPECS[4], (910, 450, 1024, 560), PANO)  # −20° … 0°, inside view 4
    results = [
        ScanResult(view_index=3, detections=(Detection(label="sofa", box=left),)),
        ScanResult(view_index=4, detections=(Detection(label="sofa", box=right),)),
    ]
    entries = semantic_map_from_detections(results, views=SPECS, panorama_size=PANO)
    assert [round(e.heading) for e in entries] == [-40, -10]


def test_an_object_behind_the_agent_merges_across_the_seam():
    box = (2000, 450, 2096, 560)  # 171.6° … −171.6°, through ±180
    results = seen_by(box, label="door")
    assert [r.view_index for r in results] == [0, 1, 7]
    (e,) = semantic_map_from_detections(results, views=SPECS, panorama_size=PANO)
    assert e.view_index == 0 and e.box[0] < 2048 < e.box[2] and abs(wrap_deg(e.heading - 180.0)) < 0.3


def test_different_labels_and_two_objects_in_one_view_are_not_merged():
    box = (1100, 450, 1180, 560)
    vb = panorama_box_to_view_box(SPECS[4], box, PANO)
    twin = (vb[0] + 2, vb[1], vb[2] + 2, vb[3])  # a second chair right beside the first, same view
    results = [
        ScanResult(view_index=4, detections=(Detection(label="chair", box=vb), Detection(label="chair", box=twin))),
        ScanResult(
            view_index=5, detections=(Detection(label="table", box=panorama_box_to_view_box(SPECS[5], box, PANO)),)
        ),
    ]
    entries = semantic_map_from_detections(results, views=SPECS, panorama_size=PANO)
    assert sorted(e.label for e in entries) == ["chair", "chair", "table"]


def test_map_is_sorted_by_heading_then_label_whatever_the_result_order():
    results = (
        seen_by((300, 400, 400, 500), label="sofa")
        + seen_by((1000, 400, 1048, 500), label="tv")
        + seen_by((1000, 400, 1048, 500), label="lamp")
    )
    first = semantic_map_from_detections(results, views=SPECS, panorama_size=PANO)
    random.Random(0).shuffle(results)
    again = semantic_map_from_detections(results, views=SPECS, panorama_size=PANO)
    assert first == again
    assert [e.label for e in first] == ["sofa", "lamp", "tv"]


def test_text_world_map_uses_detection_headings_and_distances_and_merges_repeats():
    results = [
        ScanResult(
            view_index=4, detections=(Detection(label="sofa", heading=30.0, distance=3.0, attributes=("grey",)),)
        ),
        ScanResult(
            view_index=5,
            detections=(Detection(label="sofa", heading=30.0, distance=3.0), Detection(label="lamp", heading=60.0)),
        ),
        ScanResult(view_index=3, detections=(Detection(label="sofa", heading=-30.0, distance=3.0),)),
    ]
    entries = semantic_map_from_detections(results, views=SPECS)
    # The sofa at 30° is kept from view 5 (15° off its centre, against 30° in view 4), and takes the
    # attributes view 4 saw; the sofa at −30° is another sofa.
    assert [(e.label, e.heading, e.view_index, e.attributes) for e in entries] == [
        ("sofa", -30.0, 3, ()),
        ("sofa", 30.0, 5, ("grey",)),
        ("lamp", 60.0, 5, ()),
    ]
    assert semantic_map_lines(entries) == [
        "turn left 30 degrees, sofa at 3.0 meters",
        "turn right 30 degrees, grey sofa at 3.0 meters",
        "turn right 60 degrees, lamp at unknown distance",
    ]


def test_text_world_boxes_in_a_virtual_panorama_are_used_as_given():
    results = [ScanResult(view_index=4, detections=(Detection(label="bed", box=(1124, 500, 1224, 600), distance=2.0),))]
    (e,) = semantic_map_from_detections(results, panorama_size=PANO, box_frame="panorama")
    assert e.box == (1124, 500, 1224, 600) and e.heading == pytest.approx(180.0 * (2348 - 2048) / 2048)
    assert e.depth == 2.0  # the detector's distance beats the estimator


def test_boxes_without_their_view_spec_are_an_error_naming_the_fix():
    results = [ScanResult(view_index=9, detections=(Detection(label="bed", box=(1, 2, 3, 4)),))]
    with pytest.raises(ValueError, match="no ViewSpec with that index"):
        semantic_map_from_detections(results, views=SPECS, panorama_size=PANO)
    with pytest.raises(ValueError, match="neither a box nor a heading"):
        semantic_map_from_detections([ScanResult(view_index=2, detections=(Detection(label="x"),))])


@pytest.mark.slow
def test_synthetic_house_views_round_trip_into_a_semantic_map(tmp_path):
    """Integration with the bundled renderer: a perfect detector on the 8 views gives back the scene."""
    synthetic = pytest.importorskip("profocus_graph.envs.synthetic")
    from profocus_graph.perception.directional_views import scan_inputs
    from profocus_graph.perception.focus import perceive_input, region_from_box
    from profocus_graph.perception.geometry import pano_box_iomin

    world = synthetic.SyntheticWorld(houses=1, episodes_per_house=1, root=tmp_path, panorama_size=(512, 256))
    env = world.env()
    o = env.reset(world.episodes("synthetic", "val")[0].task())
    pano, depth = env.panorama(), env.depth()
    objects = [ob for ob in o.objects if ob.box is not None]
    assert objects, "the synthetic observation lists no boxed objects"
    inputs = scan_inputs(o, pano, size=(256, 256))
    results = [
        ScanResult(
            view_index=i.view_index,
            detections=tuple(Detection(label=a.name, box=a.box, attributes=a.attributes) for a in i.annotations),
        )
        for i in inputs
    ]
    entries = semantic_map_from_detections(
        results, views=view_specs(size=(256, 256)), panorama_size=o.panorama_size, depth=DepthMapEstimator(depth)
    )
    assert len(entries) <= len(objects)  # every view duplicate merged
    close = 0
    for ob in objects:
        match = [e for e in entries if e.label == ob.name and pano_box_iomin(e.box, ob.box, 512) >= 0.5]
        assert match, f"{ob.name} {ob.box} not in the map"
        close += any(e.depth is not None and abs(e.depth - ob.distance) <= 0.25 * ob.distance for e in match)
    assert close >= 0.7 * len(objects)
    # and a focus crop on the first object carries it, in crop pixels
    p = perceive_input(o, pano, region_from_box(objects[0].box, 512, 256), "what is this?")
    assert any(a.name == objects[0].name and a.box is not None for a in p.annotations)
