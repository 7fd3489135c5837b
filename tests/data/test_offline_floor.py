"""The offline roles stay well above the random walk on stable samples of the held-out val_seen splits.

A floor, not a benchmark: the numbers the README reports come from whole splits (``profocus eval``);
this checks a small stable sample (the suites' sampling) so a change that breaks the object search
or the route following shows up in the test run. Nothing here was used to tune anything.
"""

from __future__ import annotations

import asyncio

import pytest

from profocus_graph.agents import make_agent
from profocus_graph.envs.mp3d_text import Mp3dTextWorld
from profocus_graph.evaluation import aggregate
from profocus_graph.evaluation.runner import run_episode
from profocus_graph.evaluation.suites import sample_episodes

pytestmark = [pytest.mark.data, pytest.mark.slow]

SAMPLE = 60


@pytest.fixture(scope="module")
def world(data_root) -> Mp3dTextWorld:
    return Mp3dTextWorld.from_root(data_root)


def _sr(world, dataset: str, agent_name: str) -> float:
    episodes = sample_episodes(world.episodes(dataset, "val_seen"), SAMPLE, 0)
    agent = make_agent(agent_name, roles="offline") if agent_name != "random" else make_agent("random")

    async def run():
        return await asyncio.gather(*(run_episode(world, agent, e) for e in episodes))

    records = asyncio.run(run())
    assert all(r["error"] is None for r in records)
    return aggregate([r["metrics"] for r in records])["SR"]


# The sample's SR at the defaults is 15.0 (REVERIE) and 40.0 (R2R); the roles before issue 18 got
# about 5 and 28 on the whole splits, the random walk 2.5 and 13.6: a floor between the two.
@pytest.mark.parametrize(("dataset", "floor"), [("reverie", 8.0), ("r2r", 20.0)])
def test_profocus_offline_is_above_its_floor_and_the_random_walk(world, dataset, floor):
    profocus, random = _sr(world, dataset, "profocus"), _sr(world, dataset, "random")
    assert profocus >= floor
    assert profocus >= random + 5.0
