"""ProFocus with the offline roles on a hand-made REVERIE text world: go where the target is visible, stop there.

Five viewpoints (metres, +y is heading 0)::

        C(0,4)  a kitchen, a lamp in it
        |
        A(0,2)  a hallway
        |
        S(0,0) — B(2,0) — D(4,0)   the bedroom; its lamp is the target
        start, facing +y

Captions name the rooms; REVERIE boxes annotate a lamp at C and another at D. The instruction says
*bedroom*, so the agent turns right towards the bedroom's captions, and stops at D, where
perception confirms the lamp.
"""

from __future__ import annotations

import asyncio
import json

import pytest

from profocus_graph.agents import make_agent
from profocus_graph.envs.mp3d_text import Mp3dTextWorld
from profocus_graph.evaluation.runner import run_episode
from profocus_graph.roles.offline import offline_roles

XY = {"S": (0, 0), "A": (0, 2), "C": (0, 4), "B": (2, 0), "D": (4, 0)}
EDGES = {("S", "A"), ("A", "C"), ("S", "B"), ("B", "D")}
ROOMS = {"S": "hallway", "A": "hallway", "C": "kitchen", "B": "bedroom", "D": "bedroom"}
INSTRUCTION = "Go to the bedroom and clean the lamp"


def _linked(a: str, b: str) -> bool:
    return (a, b) in EDGES or (b, a) in EDGES


def _captions(vp: str) -> list[str]:
    out = []
    for i in range(8):  # sector i is centred on 45·i degrees
        room = ROOMS[vp]
        if vp == "S":
            room = {0: "hallway", 2: "bedroom"}.get(i, "wall")
        out.append(f"down: a {room} floor\nmiddle: a {room} with a door\ntop: a ceiling")
    return out


def _write(root, rel: str, data) -> None:
    f = root / rel
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(json.dumps(data))


@pytest.fixture
def world(tmp_path):
    ids = list(XY)
    _write(
        tmp_path,
        "mp3d/connectivity/toy_connectivity.json",
        [
            {
                "image_id": v,
                "pose": [1, 0, 0, XY[v][0], 0, 1, 0, XY[v][1], 0, 0, 1, 1.5, 0, 0, 0, 1],
                "included": True,
                "unobstructed": [_linked(v, o) for o in ids],
                "visible": [_linked(v, o) for o in ids],
                "height": 1.5,
            }
            for v in ids
        ],
    )
    _write(tmp_path, "navgpt/observations_list/toy.json", {v: _captions(v) for v in ids})
    # the lamps: seen level (view level 1), straight along heading 0° (view 12) from C and D
    lamp = {"name": "lamp", "visible_pos": [12], "bbox2d": [[300, 220, 40, 40]]}
    _write(tmp_path, "reverie/BBox/toy_C.json", {"C": {"7": lamp}})
    _write(tmp_path, "reverie/BBox/toy_D.json", {"D": {"8": lamp}})
    for vp in ("S", "A", "B"):
        _write(tmp_path, f"reverie/BBox/toy_{vp}.json", {vp: {}})
    _write(
        tmp_path,
        "reverie/v1/REVERIE_val_seen.json",
        [
            {"id": "1_8", "objId": 8, "scan": "toy", "path_id": 1, "heading": 0.0, "path": ["S", "B", "D"],
             "instructions": [INSTRUCTION]},
            {"id": "2_7", "objId": 7, "scan": "toy", "path_id": 2, "heading": 0.0, "path": ["S", "A", "C"],
             "instructions": [INSTRUCTION]},
        ],
    )  # fmt: skip
    return Mp3dTextWorld.from_root(tmp_path)


def _run(world, episode):
    # the toy house's goals are two moves (two edges) from the start, nearer than the length rules
    # and the benchmarks' 4-6-edge paths (stop_min_hops) wait for: these tests are about where the
    # search goes and what it stops for
    roles = offline_roles(search_min_length=False, search_min_moves=2, stop_min_hops=None)
    agent = make_agent("profocus", roles=roles)
    return asyncio.run(run_episode(world, agent, episode))


def test_the_agent_goes_to_the_named_room_and_stops_where_the_target_is_in_sight(world):
    bedroom, _ = world.episodes("reverie", "val_seen")
    assert bedroom.target_viewpoints == frozenset({"D"})
    r = _run(world, bedroom)
    assert r["error"] is None
    assert [vp for vp, _, _ in r["trajectory"]] == ["S", "B", "D"]
    assert r["metrics"]["SR"] == 1.0 and r["stopped"]
    last = r["steps"][-1]
    assert last["decision"]["action"] == "stop" and "lamp is in sight" in last["decision"]["reason"]
    assert any(q["query"].startswith("Is the lamp") for q in last["queries"])


def test_the_trajectory_does_not_depend_on_which_lamp_is_the_goal(world):
    bedroom, kitchen = world.episodes("reverie", "val_seen")
    a, b = _run(world, bedroom), _run(world, kitchen)
    assert a["trajectory"] == b["trajectory"]
    assert (a["metrics"]["SR"], b["metrics"]["SR"]) == (1.0, 0.0)
