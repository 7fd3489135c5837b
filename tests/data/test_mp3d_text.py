"""The Matterport3D text world on real viewpoints: candidates, NavGPT text, REVERIE object geometry."""

from __future__ import annotations

import json
import math

import pytest

from profocus_graph.datasets import wrap_angle
from profocus_graph.envs.mp3d_text import FOCAL, Mp3dTextWorld, view_direction

pytestmark = pytest.mark.data


@pytest.fixture(scope="module")
def world(data_root) -> Mp3dTextWorld:
    return Mp3dTextWorld.from_root(data_root)


@pytest.fixture(scope="module")
def episodes(world):
    return world.episodes("reverie", "val_seen")


def project(ix: int, heading: float, elevation: float) -> tuple[float, float] | None:
    """Pixel of an absolute direction in discrete view ``ix`` (the inverse of the world's pinhole model)."""
    h0, e0 = view_direction(ix)
    dh = heading - h0
    fwd, right, up = math.cos(elevation) * math.cos(dh), math.cos(elevation) * math.sin(dh), math.sin(elevation)
    z = math.cos(e0) * fwd + math.sin(e0) * up
    y = -math.sin(e0) * fwd + math.cos(e0) * up
    if z <= 0:
        return None
    return 320 + FOCAL * right / z, 240 - FOCAL * y / z


def test_observations_match_navgpt_files(world, episodes, data_root):
    for ep in episodes[:60:12]:  # five episodes in different scans
        env = world.env()
        obs = env.reset(ep.task())
        navigable = json.loads((data_root / "navgpt" / "navigable" / f"{ep.scan}_navigable.json").read_text())
        ref = navigable[obs.viewpoint]
        assert {c.viewpoint for c in obs.candidates} == set(ref)
        for c in obs.candidates:
            assert abs(wrap_angle(c.heading - ref[c.viewpoint]["heading"])) < 1e-3
            assert c.distance == pytest.approx(ref[c.viewpoint]["distance"], abs=1e-4)
            assert c.rel_heading == pytest.approx(wrap_angle(c.heading - ep.heading))
        captions = json.loads((data_root / "navgpt" / "observations_list" / f"{ep.scan}.json").read_text())
        summaries = json.loads((data_root / "navgpt" / "observations_list_summarized" / f"{ep.scan}.json").read_text())
        assert [s.caption for s in obs.sectors] == captions[obs.viewpoint]
        assert [s.summary for s in obs.sectors] == summaries[obs.viewpoint]
        whole = json.loads(
            (data_root / "navgpt" / "observations_summarized" / f"{ep.scan}_summarized.json").read_text()
        )
        assert obs.summary == whole[obs.viewpoint] and obs.summary
        assert [s.heading_start for s in obs.sectors] == pytest.approx(
            [math.radians((45 * i - 22.5) % 360) for i in range(8)]
        )
        assert obs.objects, "every start viewpoint has REVERIE objects"
        obs = env.step(obs.candidates[0].viewpoint)
        assert [s.caption for s in obs.sectors] == captions[obs.viewpoint]
    assert not world.missing


def test_target_objects_lie_where_reverie_sees_them(world, episodes, data_root):
    """At each goal viewpoint, the target's centre projects back inside its boxes in the other views.

    REVERIE's per-view boxes bound the *visible part* of an object, so a view that sees a different
    part may disagree; small or border-cut boxes are skipped, and 90% agreement is required.
    """
    agree = total = 0
    for ep in episodes[::3]:
        env = world.env()
        env.reset(ep.task())
        env.move_along(ep.path)
        objs = {o.object_id: o for o in env.observe().objects}
        target = objs[ep.object_id]
        assert target.name == ep.object_name
        # eq. 2 on the panorama box gives back the relative heading (within the box's pixel rounding)
        x1, _, x2, _ = target.box
        rel = math.pi * (x1 + x2 - 2048) / 2048
        clipped = x1 == 0 or x2 == 2048  # across the frame's back seam
        assert clipped or abs(wrap_angle(rel - wrap_angle(target.heading - env.heading))) < math.radians(0.5)
        raw = json.loads((data_root / "reverie" / "BBox" / f"{ep.scan}_{ep.goal}.json").read_text())[ep.goal]
        rec = raw[ep.object_id]
        for ix, (x, y, w, h) in zip(rec["visible_pos"], rec["bbox2d"]):
            if w < 20 or h < 20 or x <= 0 or y <= 0 or x + w >= 640 or y + h >= 480:
                continue
            total += 1
            p = project(ix, target.heading, target.elevation)
            agree += p is not None and x - w / 4 <= p[0] <= x + 1.25 * w and y - h / 4 <= p[1] <= y + 1.25 * h
    assert total > 50
    assert agree / total >= 0.9, (agree, total)


def test_objects_get_navgpt_distances(world, episodes):
    obs = world.env().reset(episodes[0].task())
    assert all(o.distance is not None and 0 < o.distance <= 3.0 for o in obs.objects)
    assert all(0 <= o.heading < 2 * math.pi for s in obs.sectors for o in s.objects)


def test_navgpt_objects_lie_in_their_centred_sector(data_root):
    """NavGPT's sector i is centred on 45·i degrees: every listed object's heading falls inside it."""
    world = Mp3dTextWorld.from_root(data_root)
    ep = world.episodes("r2r", "val_seen")[0]
    env = world.env()
    obs = env.reset(ep.task())
    checked = 0
    for sector in obs.sectors:
        width = (sector.heading_end - sector.heading_start) % (2 * math.pi)
        for o in sector.objects:
            assert (o.heading - sector.heading_start) % (2 * math.pi) <= width + 1e-9, (sector.index, o)
            checked += 1
    assert checked > 0
