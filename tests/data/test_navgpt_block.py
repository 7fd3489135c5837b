"""The NavGPT-style observation on real viewpoints: every candidate and every listed object shown once."""

from __future__ import annotations

import math
import re

import pytest

from profocus_graph.baselines.navgpt import Seen, direction_block
from profocus_graph.envs.base import Observation
from profocus_graph.envs.mp3d_text import Mp3dTextWorld
from profocus_graph.nodes.directions import _navgpt_text, world_objects

pytestmark = pytest.mark.data
ENTRY = re.compile(r"'[^']+': '(?:left|right) [\d.]+, [\d.]+m'")


def _check(obs: Observation) -> int:
    texts = _navgpt_text(obs)
    assert texts is not None and obs.summary
    heading = math.degrees(obs.heading) % 360.0
    nav = [Seen(f"C{i}", math.degrees(c.heading) % 360.0, c.distance) for i, c in enumerate(obs.candidates)]
    objs = [Seen(o.name, math.degrees(o.heading) % 360.0, o.distance) for o in world_objects(obs, 3.0)]
    lines = "\n".join(direction_block(heading, texts, objs, nav)).splitlines()
    assert sorted(re.findall(r"'(C\d+)': '", "\n".join(lines))) == sorted(s.name for s in nav)
    assert sum(len(ENTRY.findall(line)) for line in lines if "Objects in 3m" in line) == len(objs)
    return sum(1 for s in nav if s.heading >= 337.5)


def test_every_candidate_and_listed_object_appears_once_in_the_eight_directions(data_root):
    world = Mp3dTextWorld.from_root(data_root)
    hidden_by_navgpt = 0
    for ep in world.episodes("r2r", "val_seen")[:300:10]:
        env = world.env()
        obs = env.reset(ep.task())
        hidden_by_navgpt += _check(obs)
        hidden_by_navgpt += _check(env.step(obs.candidates[0].viewpoint))
    assert hidden_by_navgpt > 0  # some of these candidates NavGPT itself would never have shown
