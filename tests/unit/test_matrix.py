"""Every configuration a user can write runs end to end: world × graph agent × role kind, then with faults.

Each cell is one episode through the evaluation runner (preflight included), the LLM roles over real
HTTP to the loopback fake server (see :mod:`tests.fakes.matrix`). The numbers are printed by
``evals/perf/bench_matrix.py``.
"""

from __future__ import annotations

import itertools

import pytest

from profocus_graph.agents import make_agent
from profocus_graph.evaluation.results import read_results
from profocus_graph.evaluation.runner import run_eval
from profocus_graph.fake_server import FakeOpenAIServer
from tests.fakes.matrix import (
    AGENTS,
    ANNOTATIONS_MODEL,
    CONTEXT,
    FAULTS,
    ROLE_KINDS,
    WORLDS,
    build_worlds,
    episodes_of,
    llm_models,
    run_cell,
    scanner_models,
)

PIXELS = ("bundled", "views", "mattersim")


@pytest.fixture(scope="module")
def worlds(tmp_path_factory):
    return build_worlds(tmp_path_factory.mktemp("matrix"))


@pytest.fixture(scope="module")
def server():
    with FakeOpenAIServer(seed=7, fixed={"action": "move"}) as srv:
        yield srv


@pytest.fixture(scope="module")
def faulty():
    with FakeOpenAIServer(seed=11, fixed={"action": "move"}, **FAULTS) as srv:
        yield srv


def _check_ran(cell, world: str, roles: str) -> None:
    assert cell.episodes == 1 and cell.errored == 0, [r["error"] for r in cell.records]
    (rec,) = cell.records
    assert len(rec["steps"]) >= 2  # at least two decisions, end to end
    baseline = cell.agent in ("navgpt", "mapgpt")  # they bring their own observation: no scanner call
    if roles == "offline":
        assert cell.model_calls == 0 and scanner_models(cell.records) == (set() if baseline else {"offline"})
        return
    assert cell.model_calls > 0 and all(
        ref.split("/")[0] in ("scanner", "orchestrator", "perceiver", "decider") for ref in rec["prompt_refs"]
    )
    decider = {
        "navgpt": "decider/navgpt",
        "mapgpt": "decider/mapgpt",
        "profocus-no-bdmcts": "decider/all_candidates",
    }.get(cell.agent, "decider/decide")
    assert any(ref.startswith(decider + "@") for ref in rec["prompt_refs"]), rec["prompt_refs"]
    perceiver = [ref for ref in rec["prompt_refs"] if ref.startswith("perceiver/")]
    if world in PIXELS:
        scanner = set() if baseline else {"openai:Qwen/Qwen2.5-VL-7B-Instruct"}
        assert scanner_models(cell.records) == scanner and cell.images > 0
        assert all("_text@" not in ref for ref in perceiver)
    else:
        assert scanner_models(cell.records) == (set() if baseline else {ANNOTATIONS_MODEL}) and cell.images == 0
        assert all("_text@" in ref for ref in perceiver)


@pytest.mark.parametrize("world, agent, roles", list(itertools.product(WORLDS, AGENTS, ROLE_KINDS)))
def test_every_world_agent_and_role_kind_runs_end_to_end(worlds, server, tmp_path, world, agent, roles):
    cell = run_cell(world, worlds[world], agent, roles, tmp_path, server=server)
    _check_ran(cell, world, roles)
    if roles == "llm":
        assert cell.fallbacks == 0 and cell.requests == cell.model_calls  # every request is a recorded call


@pytest.mark.parametrize("world, agent", list(itertools.product(WORLDS, AGENTS)))
def test_with_faults_no_episode_errors_and_the_fallbacks_are_what_could_not_be_repaired(
    worlds, faulty, tmp_path, world, agent
):
    cell = run_cell(world, worlds[world], agent, "llm", tmp_path, server=faulty)
    _check_ran(cell, world, "llm")
    assert cell.fallbacks == cell.unrepaired
    # the faults cost retries and repair turns: every request the server saw is in a record
    calls = [c for r in cell.records for c in r["calls"] if c.get("prompt_ref") and not c.get("cache_hit")]
    assert cell.requests == sum(1 + c["retries"] + c["repair_turns"] for c in calls)


@pytest.mark.parametrize("concurrency", [1, 8])
def test_a_cached_rerun_is_an_exact_replay_at_any_concurrency(worlds, tmp_path, concurrency):
    """Three episodes share a start viewpoint and make the same scanner calls at once; the server
    answers identical requests differently (a sampling model). Single flight makes those calls once,
    so a rerun from the cache makes no call and reproduces every trajectory."""
    world = worlds["bundled"]
    eps = episodes_of("bundled", world)
    assert len(eps) == 3 and len({e.start for e in eps}) == 1
    with FakeOpenAIServer(seed=3, fixed={"action": "move"}, vary=True) as srv:
        models = llm_models(srv.url, tmp_path / "cache.sqlite")

        def run(name: str, conc: int) -> tuple[dict, int]:
            agent = make_agent("profocus", models=models, **{**CONTEXT, "max_steps": 3})
            before = len(srv.log)
            run_eval(world, agent, eps, tmp_path / name, concurrency=conc, preflight=True)
            return {r["instr_id"]: r for r in read_results(tmp_path / name / "episodes.jsonl")}, len(srv.log) - before

        first, made = run("first", 8)
        again, new_calls = run("again", concurrency)
    assert made > 0 and new_calls == 0
    assert {k: r["trajectory"] for k, r in again.items()} == {k: r["trajectory"] for k, r in first.items()}
    coalesced = [c for r in first.values() for c in r["calls"] if any("single flight" in n for n in c["notes"])]
    assert coalesced and all(c["role"] == "scanner" or c["cache_hit"] for c in coalesced)
    assert all(c["cache_hit"] for r in again.values() for c in r["calls"] if c.get("prompt_ref"))
