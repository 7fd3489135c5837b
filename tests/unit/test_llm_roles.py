"""LLM roles over the scripted chat model: prompts, images, normalisation, fallbacks, records."""

from __future__ import annotations

import asyncio
import json

import pytest

from profocus_graph.contracts import (
    DecideInput,
    Decision,
    PlannedDecision,
    ScanResult,
    SemanticValues,
    VisualQuery,
    resolve_waypoint,
)
from profocus_graph.errors import ConfigError
from profocus_graph.models import ResponseCache, load_models_config
from profocus_graph.prompts import PromptLibrary
from profocus_graph.roles.base import call_role
from profocus_graph.roles.llm import LLM_CALLS, format_region, llm_roles
from profocus_graph.testing import ScriptedChatModel
from tests.fakes.inputs import DCANDS, REGION, REPLIES, inputs

ALL = ("orchestrator", "perceiver", "scanner", "decider")


def run(coro):
    return asyncio.run(coro)


def scripted(**kw) -> dict[str, ScriptedChatModel]:
    return {r: ScriptedChatModel(script=kw.get(r, []), model_name=f"fake-{r}") for r in ALL}


@pytest.fixture(scope="module")
def lib() -> PromptLibrary:
    return PromptLibrary()


def roles_with(lib, chats, **kw):
    return llm_roles(load_models_config(preset="offline"), prompts=lib, chat_models=chats, cache=None, **kw)


def test_llm_roles_returns_every_call_kind_the_graph_takes(lib):
    roles = roles_with(lib, scripted())
    assert set(roles) >= {
        "scanner",
        "query",
        "sufficiency",
        "value",
        "perceiver",
        "describe",
        "decider",
        "all_candidates_decider",
        "navgpt_decider",
        "mapgpt_decider",
    }
    assert roles["query"].role == "orchestrator" and roles["decider"].call_name == "decide"


def test_offline_roles_without_a_model_are_left_out_for_the_offline_agents(lib):
    roles = roles_with(lib, {"decider": ScriptedChatModel()})
    assert set(roles) == {"decider", "all_candidates_decider", "navgpt_decider"}  # mapgpt runs on the VLM


@pytest.mark.parametrize("key", list(LLM_CALLS))
def test_each_call_kind_returns_its_contract_output_and_a_full_record(lib, key):
    model_role = "perceiver" if key == "mapgpt_decider" else LLM_CALLS[key][4]
    chats = scripted(**{model_role: [json.dumps(REPLIES[key])]})
    roles = roles_with(lib, chats)
    out, rec = run(roles[key].acall(inputs()[key]))
    assert isinstance(out, LLM_CALLS[key][3])
    assert rec.fallback is None and rec.role == LLM_CALLS[key][0]
    assert rec.prompt_ref == lib.get(LLM_CALLS[key][2]).ref
    assert rec.model == f"scripted:fake-{model_role}"
    assert rec.input_tokens > 0 and rec.output_tokens > 0
    sent = chats[model_role].requests[0]
    assert [m.type for m in sent] == ["system", "human"]
    n_images = {"scanner": 1, "perceiver": 1, "describe": 1, "mapgpt_decider": 2}.get(key, 0)
    assert rec.images == n_images
    if n_images:
        blocks = [b for b in sent[1].content if b.get("type") == "image"]
        assert len(blocks) == n_images and blocks[0]["mime_type"] == "image/jpeg" and rec.pixels > 0


def test_call_role_uses_the_records_of_llm_roles(lib):
    roles = roles_with(lib, scripted(orchestrator=[json.dumps(REPLIES["sufficiency"])]))
    out, rec = run(call_role(roles["sufficiency"], inputs()["sufficiency"], role="orchestrator", call="sufficiency"))
    assert out.sufficient is False and rec.prompt_ref.startswith("orchestrator/sufficiency@")


def test_prompt_receives_formatted_lists_and_regions(lib):
    chats = scripted(orchestrator=[json.dumps(REPLIES["query"])])
    run(roles_with(lib, chats)["query"].acall(inputs()["query"]))
    human = chats["orchestrator"].requests[0][1].content
    assert "W1 (id vp_a1): heading -30 deg, distance 2.1 m" in human
    assert "W2 (id vp_b2): heading 95 deg, distance 3.4 m" in human
    assert "heading -30..30 deg, elevation -45..45 deg" in human
    assert format_region(REGION) == "heading -30..30 deg, elevation -45..45 deg"


def test_decider_fallback_moves_to_the_first_candidate_and_says_why(lib):
    chats = scripted(decider=["no json here", "still no json"])
    out, rec = run(roles_with(lib, chats)["decider"].acall(inputs()["decider"]))
    assert out == Decision(action="move", waypoint="W1", reason=out.reason)
    assert rec.fallback and "repair turn" in rec.fallback and rec.repair_turns == 1
    assert chats["decider"].calls == 2


def test_decider_fallback_stops_only_without_candidates_and_can_be_supplied(lib):
    empty = DecideInput(instruction="i", trajectory_caption="", current_context="", candidates=())
    out, rec = run(roles_with(lib, scripted(decider=["x", "y"]))["decider"].acall(empty))
    assert out.action == "stop" and rec.fallback
    mine = roles_with(
        lib,
        scripted(decider=["x", "y"]),
        decider_fallback=lambda i, why: Decision(action="move", waypoint=i.candidates[-1].label),
    )
    out, _ = run(mine["decider"].acall(inputs()["decider"]))
    assert out.waypoint == "W2"


@pytest.mark.parametrize(
    "key, expected",
    [
        ("query", VisualQuery(query=None, reason="")),
        ("sufficiency", None),
        ("value", SemanticValues()),
        ("scanner", ScanResult(view_index=2)),
    ],
)
def test_fallbacks_per_call_kind(lib, key, expected):
    chats = {r: ScriptedChatModel(script=["garbage", "garbage"]) for r in ALL}
    out, rec = run(roles_with(lib, chats)[key].acall(inputs()[key]))
    assert rec.fallback is not None
    if key == "sufficiency":
        assert out.sufficient is True
    elif key == "query":
        assert out.query is None and out.reason.startswith("fallback")
    else:
        assert out == expected


@pytest.mark.parametrize(
    "raw, label",
    [
        ("w1", "W1"),
        ("'W1'", "W1"),
        ("[W1]", "W1"),
        ("<vp_a1>", "W1"),
        ("Waypoint W2", "W2"),
        ('"(w2)"', "W2"),
        ("W2.", "W2"),
        ("W9", None),
        ("", None),
    ],
)
def test_waypoint_names_resolve_by_the_one_rule(raw, label):
    ids = {c.label: c.waypoint for c in DCANDS}
    assert resolve_waypoint(raw, [(c.label, c.waypoint) for c in DCANDS]) == ids.get(label)


def test_decision_and_value_names_are_normalised_with_notes(lib):
    chats = scripted(
        decider=['{"action": "move", "waypoint": "[w2]"}'],
        orchestrator=['{"values": [{"waypoint": "\'w1\'", "value": 1.7}, {"waypoint": "W7", "value": 0.4}]}'],
    )
    roles = roles_with(lib, chats)
    out, _ = run(roles["decider"].acall(inputs()["decider"]))
    assert out.waypoint == "W2"
    vals, rec = run(roles["value"].acall(inputs()["value"]))
    # the value node makes values valid (one home for that rule): the role passes 1.7 through
    assert [(v.waypoint, v.value) for v in vals.values] == [("W1", 1.7), ("W7", 0.4)]
    assert any("unknown waypoint 'W7'" in n for n in rec.notes)


def test_scanner_boxes_return_to_view_pixels_after_downscaling(lib):
    chats = scripted(scanner=['{"view_index": 5, "detections": [{"label": "sofa", "box": [10, 20, 110, 90]}]}'])
    roles = llm_roles(
        load_models_config(preset="offline", overrides=["scanner.max_image_side=160"]),
        prompts=lib,
        chat_models=chats,
        cache=None,
    )
    out, rec = run(roles["scanner"].acall(inputs()["scanner"]))  # a 320×240 view sent as 160×120
    assert out.view_index == 2 and out.detections[0].box == (20, 40, 220, 180)
    assert rec.pixels == 160 * 120
    assert "160 x 120 pixels" in chats["scanner"].requests[0][1].content[0]["text"]


def test_mapgpt_attaches_its_place_views_in_order_and_returns_its_plan(lib):
    chats = scripted(perceiver=[json.dumps(REPLIES["mapgpt_decider"])])
    out, rec = run(roles_with(lib, chats)["mapgpt_decider"].acall(inputs()["mapgpt_decider"]))
    blocks = chats["perceiver"].requests[0][1].content
    text = blocks[0]["text"]
    assert "Image 1: attached image 1\nImage 2: attached image 2" in text and "Place 0 connects to Places 1, 2." in text
    assert [b["type"] for b in blocks] == ["text", "image", "image"]
    assert isinstance(out, PlannedDecision) and out.action == "stop" and out.plan == "stop here" and rec.images == 2


def test_navgpt_reply_may_name_an_explored_viewpoint_beyond_the_candidates(lib):
    chats = scripted(decider=[json.dumps({"action": "move", "waypoint": "[W5]", "reason": "back"})])
    out, rec = run(roles_with(lib, chats)["navgpt_decider"].acall(inputs()["navgpt_decider"]))
    assert out.waypoint == "W5" and not rec.notes


def test_override_prompt_with_fewer_variables_gets_only_those(tmp_path):
    d = tmp_path / "decider"
    d.mkdir()
    (d / "decide.v3.jinja").write_text(
        "---\nid: decider/decide\nversion: 3\ndescription: short\nvariables: [instruction, candidates]\n"
        "output: Decision\n---\n{# system #}\nChoose.\n{# human #}\n{{ instruction }}\n{{ candidates }}\n"
    )
    lib = PromptLibrary(override_dir=tmp_path)
    chats = scripted(decider=['{"action": "stop"}'])
    roles = roles_with(lib, chats)
    _, rec = run(roles["decider"].acall(inputs()["decider"]))
    assert rec.prompt_ref.startswith("decider/decide@3#")
    pinned = roles_with(lib, scripted(decider=['{"action": "stop"}']), prompt_keys={"decider": "decider/decide@1"})
    _, rec1 = run(pinned["decider"].acall(inputs()["decider"]))
    assert rec1.prompt_ref.startswith("decider/decide@1#")


def test_cache_hit_costs_no_model_call_and_is_counted(lib):
    cache = ResponseCache(":memory:")
    chats = scripted(orchestrator=[json.dumps(REPLIES["sufficiency"])])
    roles = llm_roles(load_models_config(preset="offline"), prompts=lib, chat_models=chats, cache=cache)
    first, r1 = run(roles["sufficiency"].acall(inputs()["sufficiency"]))
    second, r2 = run(roles["sufficiency"].acall(inputs()["sufficiency"]))
    assert first == second and chats["orchestrator"].calls == 1
    assert not r1.cache_hit and r2.cache_hit and r2.input_tokens == 0 and r2.output_tokens == 0
    assert any(n.startswith("cache hit: original usage input=") for n in r2.notes)


def test_unknown_keys_and_model_roles_are_config_errors(lib):
    with pytest.raises(ConfigError, match="unknown call kind 'decide'"):
        roles_with(lib, scripted(), keys=["decide"])
    with pytest.raises(ConfigError, match="unknown model roles"):
        roles_with(lib, {"planner": ScriptedChatModel()})


def test_scanner_boxes_in_0_1000_are_mapped_to_view_pixels(lib):
    chats = scripted(scanner=['{"view_index": 2, "detections": [{"label": "door", "box": [500, 250, 750, 1000]}]}'])
    cfg = load_models_config(preset="offline", overrides=["scanner.box_coords=norm1000"])
    out, _ = run(llm_roles(cfg, prompts=lib, chat_models=chats, cache=None)["scanner"].acall(inputs()["scanner"]))
    assert out.detections[0].box == (160, 60, 240, 240)  # a 320×240 view


def test_paper_vision_models_ground_in_0_1000():
    assert load_models_config(preset="q3-q3vl").scanner.box_coords == "norm1000"
    assert load_models_config(preset="ds3-glm").scanner.box_coords == "norm1000"
    assert load_models_config(preset="gpt-4o").scanner.box_coords == "pixels"


def test_decider_fallback_takes_the_best_scored_candidate(lib):
    scored = inputs()["decider"].model_copy(
        update={
            "candidates": (DCANDS[0].model_copy(update={"score": 0.2}), DCANDS[1].model_copy(update={"score": 0.6}))
        }
    )
    out, rec = run(roles_with(lib, scripted(decider=["x", "y"]))["decider"].acall(scored))
    assert out.waypoint == "W2" and rec.fallback


def test_repair_note_reaches_the_model_and_bypasses_the_cache(lib):
    chats = scripted(decider=['{"action": "move", "waypoint": "W7"}', '{"action": "move", "waypoint": "W2"}'])
    roles = llm_roles(
        load_models_config(preset="offline"), prompts=lib, chat_models=chats, cache=ResponseCache(":memory:")
    )
    inp = inputs()["decider"]
    first, _ = run(roles["decider"].acall(inp))
    noted = inp.model_copy(update={"note": "W7 is not a candidate; answer with W1 or W2."})
    second, rec = run(roles["decider"].acall(noted))
    assert (first.waypoint, second.waypoint) == ("W7", "W2") and not rec.cache_hit
    assert chats["decider"].requests[1][1].content.endswith("answer with W1 or W2.")


def test_a_prompt_declaring_another_output_type_is_refused(tmp_path):
    d = tmp_path / "orchestrator"
    d.mkdir()
    (d / "sufficiency.v9.jinja").write_text(
        "---\nid: orchestrator/sufficiency\nversion: 9\ndescription: wrong type\nvariables: [instruction]\n"
        "output: Decision\n---\n{# system #}\nJudge.\n{# human #}\n{{ instruction }}\n"
    )
    with pytest.raises(ConfigError, match="declares output Decision"):
        roles_with(PromptLibrary(override_dir=tmp_path), scripted())


def test_cache_from_config_opens_only_when_a_model_role_exists(lib, tmp_path):
    path = tmp_path / "cache" / "m.sqlite"
    offline = load_models_config(preset="offline", overrides=[f"cache.path={path}"])
    assert llm_roles(offline, prompts=lib) == {} and not path.exists()
    roles = llm_roles(offline, prompts=lib, chat_models={"decider": ScriptedChatModel(script=['{"action": "stop"}'])})
    run(roles["decider"].acall(inputs()["decider"]))
    assert path.exists() and roles["decider"].caller.cache is not None
