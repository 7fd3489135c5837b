"""The Matterport3D text world on a tiny hand-made data folder (no real data needed).

Three viewpoints on a line: a (0,0) — b (0,2) — c (2,2). NavGPT text exists for a and b only; REVERIE
boxes for a only, so b and c exercise the "missing part" paths.
"""

from __future__ import annotations

import json
import math

import pytest

from profocus_graph.datasets import Task
from profocus_graph.envs.mp3d_text import FOCAL, Mp3dTextWorld, pixel_direction
from profocus_graph.errors import ConfigError, DataError


def pose(x, y, z=0.0):
    return [1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z, 0, 0, 0, 1]


def captions(vp):
    return [f"down: {vp} floor {i}\nmiddle: {vp} wall {i}\ntop: {vp} ceiling {i}" for i in range(8)]


# the chair (object 7) is seen from a in views 12 (heading 0°) and 13 (heading 30°), both level 1 (elevation 0).
# Its centre is at heading 20°: 10° left of view 13's centre, 20° right of view 12's. View 13 is the most
# central, so it decides; view 12's box is drawn 5° off on purpose, to show it is not used.
OFF_13 = FOCAL * math.tan(math.radians(-10))  # ≈ −73.3 px from the image centre
OFF_12 = FOCAL * math.tan(math.radians(25))
BOXES_A = {
    "a": {
        "5": {"name": "floor#lamp", "visible_pos": [15], "bbox2d": [[300, 220, 40, 40]]},  # centred in view 15 (90°)
        "7": {
            "name": "chair",
            "visible_pos": [12, 13],
            "bbox2d": [[320 + OFF_12 - 30, 200, 60, 80], [320 + OFF_13 - 30, 200, 60, 80]],
        },
        "9": {"name": "rug", "visible_pos": [], "bbox2d": []},  # listed but seen in no view
    }
}


@pytest.fixture
def root(tmp_path):
    def put(rel, data):
        f = tmp_path / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(json.dumps(data))

    ids = ["a", "b", "c"]
    links = {"a": [False, True, False], "b": [True, False, True], "c": [False, True, False]}
    xy = {"a": (0, 0), "b": (0, 2), "c": (2, 2)}
    put(
        "mp3d/connectivity/toy_connectivity.json",
        [
            {
                "image_id": v,
                "pose": pose(*xy[v]),
                "included": True,
                "visible": links[v],
                "unobstructed": links[v],
                "height": 1.5,
            }
            for v in ids
        ],
    )
    put("navgpt/observations_list/toy.json", {"a": captions("a"), "b": captions("b")})
    put("navgpt/observations_list_summarized/toy.json", {"a": [f"summary a{i}" for i in range(8)]})
    put("navgpt/observations_summarized/toy_summarized.json", {"a": "hallway with a lamp and a chair."})
    sectors = [{} for _ in range(8)]
    sectors[2] = {"floor lamp _1": {"heading": 93.0, "distance": 1.5}}  # 3° from the REVERIE lamp
    sectors[0] = {"chair": {"heading": 70.0, "distance": 2.5}}  # same name, but 50° away: no match
    put("navgpt/objects_list/toy.json", {"a": sectors, "b": [{} for _ in range(8)]})
    put("reverie/BBox/toy_a.json", BOXES_A)
    put(
        "r2r/R2R_val_seen.json",
        [
            {
                "distance": 4.0,
                "scan": "toy",
                "path_id": 1,
                "path": ["a", "b", "c"],
                "heading": 0.0,
                "instructions": ["walk ahead then right"],
            }
        ],
    )
    put(
        "reverie/v1/REVERIE_val_seen.json",
        [
            {
                "id": "1_5",
                "objId": 5,
                "scan": "toy",
                "path_id": 1,
                "heading": 0.0,
                "path": ["c", "b", "a"],
                "instructions": ["find the lamp"],
            }
        ],
    )
    return tmp_path


def task(start="a", heading=0.0):
    return Task(instr_id="1_0", dataset="r2r", scan="toy", start=start, heading=heading, instruction="go")


def test_pinhole_centre_and_offsets():
    assert pixel_direction(15, 320, 240) == pytest.approx((math.pi / 2, 0.0))
    h, e = pixel_direction(13, 320 + OFF_13, 240)
    assert math.degrees(h) == pytest.approx(20.0) and e == pytest.approx(0.0, abs=1e-12)
    h, e = pixel_direction(1, 320, 240)  # level 0 looks 30° down
    assert (math.degrees(h), math.degrees(e)) == pytest.approx((30.0, -30.0))
    _, e = pixel_direction(25, 320, 0)  # top edge of a view pitched 30° up: 30° + 30° (vertical FOV 60°)
    assert math.degrees(e) == pytest.approx(60.0)


def test_sectors_carry_navgpt_captions_summaries_and_objects(root):
    world = Mp3dTextWorld.from_root(root)
    obs = world.env().reset(task())
    assert len(obs.sectors) == 8
    assert obs.sectors[3].caption == "down: a floor 3\nmiddle: a wall 3\ntop: a ceiling 3"
    assert obs.sectors[3].summary == "summary a3"
    # NavGPT centres sector i on 45·i degrees
    assert (obs.sectors[3].heading_start, obs.sectors[3].heading_end) == pytest.approx(
        (math.radians(112.5), math.radians(157.5))
    )
    assert obs.sectors[0].heading_start == pytest.approx(math.radians(337.5))
    (lamp,) = obs.sectors[2].objects
    assert lamp.name == "floor lamp" and lamp.heading == pytest.approx(math.radians(93)) and lamp.distance == 1.5


def test_objects_are_merged_converted_and_boxed(root):
    world = Mp3dTextWorld.from_root(root)
    obs = world.env().reset(task(heading=math.pi / 2))  # facing the lamp
    by_id = {o.object_id: o for o in obs.objects}
    assert set(by_id) == {"5", "7"}  # the rug is seen in no view
    lamp, chair = by_id["5"], by_id["7"]
    assert lamp.name == "floor lamp" and lamp.heading == pytest.approx(math.pi / 2)
    assert lamp.elevation == pytest.approx(0)
    assert lamp.distance == 1.5  # from NavGPT's "floor lamp _1", 3° away
    assert math.degrees(chair.heading) == pytest.approx(20.0)  # from view 13, the most central
    assert chair.distance is None  # NavGPT's chair is 50° away
    # The lamp is straight ahead: its box is centred in the 2048-wide frame. 40 px in a view is
    # 2·atan(20 / f) ≈ 5.51° ≈ 31.4 px of the panorama (2048 px / 360°).
    x1, y1, x2, y2 = lamp.box
    assert (x1 + x2) / 2 == pytest.approx(1024, abs=1) and x2 - x1 == pytest.approx(31.4, abs=2)
    assert (y1 + y2) / 2 == pytest.approx(512, abs=1)
    # eq. 2 gives back the chair's relative heading: 20° − 90° = −70°
    cx1, _, cx2, _ = chair.box
    assert math.degrees(math.pi * (cx1 + cx2 - 2048) / 2048) == pytest.approx(-70, abs=0.3)
    assert [o.object_id for o in obs.objects] == ["7", "5"]  # left to right
    # facing north instead, the lamp sits a quarter turn to the right
    lamp0 = {o.object_id: o for o in world.env().reset(task()).objects}["5"]
    assert (lamp0.box[0] + lamp0.box[2]) / 2 == pytest.approx(1536, abs=1)


def test_missing_parts_give_empty_content_and_are_counted(root):
    world = Mp3dTextWorld.from_root(root)
    env = world.env()
    env.reset(task())
    assert not world.missing
    obs = env.step("b")  # captions yes, summaries no, objects_list yes, no BBox file
    assert obs.heading == pytest.approx(0.0) and obs.objects == ()
    assert obs.sectors[0].caption.startswith("down: b") and obs.sectors[0].summary is None
    obs = env.step("c")  # nothing at all
    assert obs.heading == pytest.approx(math.pi / 2)
    assert [s.caption for s in obs.sectors] == [""] * 8 and obs.objects == () and obs.summary is None
    assert world.missing == {
        "observations_list_summarized": 2,
        "observations_summarized": 2,
        "bbox": 2,
        "observations_list": 1,
        "objects_list": 1,
    }
    assert ("bbox", "toy", "c") in world.missing_viewpoints


def test_world_without_navgpt_or_bbox_folders(root):
    import shutil

    shutil.rmtree(root / "navgpt")
    shutil.rmtree(root / "reverie" / "BBox")
    world = Mp3dTextWorld.from_root(root)
    obs = world.env().reset(task())
    assert obs.objects == () and all(s.caption == "" for s in obs.sectors)
    assert world.missing["bbox"] == 1
    with pytest.raises(DataError, match="REVERIE BBox folder not found"):
        world.episodes("reverie", "val_seen")


def test_episodes(root):
    world = Mp3dTextWorld.from_root(root)
    (ep,) = world.episodes("r2r", "val_seen")
    assert ep.instr_id == "1_0" and ep.path == ("a", "b", "c")
    (rv,) = world.episodes("reverie", "val_seen")
    assert rv.target_viewpoints == {"a"} and rv.object_name == "floor lamp"
    with pytest.raises(ConfigError, match="unknown dataset 'soon'"):
        world.episodes("soon", "val_seen")
    with pytest.raises(DataError, match="REVERIE v2 split 'val_seen' not found"):
        world.episodes("reverie-v2", "val_seen")


def test_malformed_navgpt_file_names_the_file(root):
    (root / "navgpt" / "observations_list" / "toy.json").write_text("{oops")
    world = Mp3dTextWorld.from_root(root)
    with pytest.raises(DataError, match=r"observations_list/toy.json: not valid JSON"):
        world.env().reset(task())
    (root / "navgpt" / "observations_list" / "toy.json").write_text(json.dumps({"a": ["only one"]}))
    world = Mp3dTextWorld.from_root(root)
    with pytest.raises(DataError, match=r"toy.json: viewpoint 'a' must map to a list of 8"):
        world.env().reset(task())


def test_viewpoint_summary_is_navgpts_fourth_file(root):
    world = Mp3dTextWorld.from_root(root)
    obs = world.env().reset(task())
    assert obs.summary == "hallway with a lamp and a chair." and not world.missing
    f = root / "navgpt" / "observations_summarized" / "toy_summarized.json"
    f.write_text(json.dumps({"a": ["not", "a", "sentence"]}))
    with pytest.raises(DataError, match=r"toy_summarized.json: viewpoint 'a' must map to one sentence"):
        Mp3dTextWorld.from_root(root).env().reset(task())
    f.write_text("[1, 2]")
    with pytest.raises(DataError, match=r"toy_summarized.json: expected an object \{viewpoint: one sentence\}"):
        Mp3dTextWorld.from_root(root).env().reset(task())
