"""The real ChatOpenAI client over HTTP against the fake OpenAI-compatible server (all offline)."""

from __future__ import annotations

import asyncio
import base64
import json
import logging
import time

import pytest
from langchain_core.messages import HumanMessage

from profocus_graph.contracts import CallRecord, Sufficiency
from profocus_graph.errors import ModelError
from profocus_graph.models import ResponseCache, StructuredCaller, load_chat_model, load_models_config
from profocus_graph.prompts import PromptLibrary
from profocus_graph.roles.llm import LLM_CALLS, llm_roles
from tests.fakes.inputs import REPLIES, inputs
from tests.fakes.openai_server import FakeOpenAIServer, Reply

SECRET = "sk-test-SECRET-7f3a9c1e5b"
KEY_ENV = "PROFOCUS_TEST_API_KEY"


@pytest.fixture
def server(monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)
    with FakeOpenAIServer() as srv:
        yield srv


@pytest.fixture(scope="module")
def lib() -> PromptLibrary:
    return PromptLibrary()


def config(srv: FakeOpenAIServer, *extra: str):
    return load_models_config(
        preset="gpt-4o",
        overrides=[
            f"*.base_url={srv.url}",
            f"*.api_key_env={KEY_ENV}",
            "*.model=openai:fake-model",
            "*.timeout=2",
            "*.backoff=0.01",
            "*.backoff_max=0.02",
            "*.max_retries=2",
            "*.structured=json_schema",
            *extra,
        ],
    )


def roles(srv, lib, *extra, cache=None):
    return llm_roles(config(srv, *extra), prompts=lib, cache=cache)


def run(coro):
    return asyncio.run(coro)


@pytest.mark.parametrize("method", ["json_schema", "function_calling"])
@pytest.mark.parametrize("key", list(LLM_CALLS))
def test_structured_output_for_every_call_kind(server, lib, key, method):
    server.enqueue(json.dumps(REPLIES[key]))
    out, rec = run(roles(server, lib, f"*.structured={method}")[key].acall(inputs()[key]))
    assert isinstance(out, LLM_CALLS[key][3]) and rec.fallback is None and server.hits == 1
    assert rec.model == "openai:fake-model" and rec.input_tokens > 0 and rec.output_tokens > 0
    body = server.requests[0]
    if method == "function_calling":
        assert body["tools"][0]["function"]["name"] == LLM_CALLS[key][3].__name__
    else:
        assert body["response_format"]["type"] == "json_schema"


@pytest.mark.parametrize("method", ["json_mode", "prompt"])
def test_json_mode_and_prompt_and_parse(server, lib, method):
    server.enqueue(
        "Here you go: " + json.dumps(REPLIES["decider"]) if method == "prompt" else json.dumps(REPLIES["decider"])
    )
    out, rec = run(roles(server, lib, f"*.structured={method}")["decider"].acall(inputs()["decider"]))
    assert out.waypoint == "W1" and rec.fallback is None
    body = server.requests[0]
    assert ("response_format" in body) == (method == "json_mode")
    assert "JSON schema" in body["messages"][0]["content"]


def test_image_blocks_arrive_as_jpeg_data_urls(server, lib):
    server.enqueue(json.dumps(REPLIES["describe"]))
    _, rec = run(roles(server, lib, "perceiver.max_image_side=512")["describe"].acall(inputs()["describe"]))
    parts = server.requests[0]["messages"][1]["content"]
    urls = [p["image_url"]["url"] for p in parts if p["type"] == "image_url"]
    assert len(urls) == 1 and urls[0].startswith("data:image/jpeg;base64,")
    jpeg = base64.b64decode(urls[0].split(",", 1)[1])
    assert jpeg[:2] == b"\xff\xd8" and rec.images == 1 and rec.pixels == 512 * 128  # 1024×256 panorama halved


def test_rate_limit_then_success_is_one_counted_retry(server, lib):
    server.enqueue(Reply.error(429, "slow down"), json.dumps(REPLIES["sufficiency"]))
    out, rec = run(roles(server, lib)["sufficiency"].acall(inputs()["sufficiency"]))
    assert out.sufficient is False and rec.retries == 1 and server.hits == 2 and rec.fallback is None


def test_server_errors_past_the_limit_fall_back_or_raise(server, lib):
    server.enqueue(*[Reply.error(500)] * 3)
    out, rec = run(roles(server, lib)["decider"].acall(inputs()["decider"]))
    assert server.hits == 3 and rec.retries == 2
    assert out.waypoint == "W1" and "model failed after 2 retries" in rec.fallback
    server.enqueue(*[Reply.error(503)] * 3)
    spec = config(server).orchestrator
    caller = StructuredCaller(load_chat_model(spec), spec)
    with pytest.raises(ModelError, match="after 2 retries"):
        run(caller.acall([HumanMessage(content="x")], Sufficiency, record=CallRecord(role="o", call="s")))
    assert server.hits == 6


def test_a_request_past_the_timeout_is_retried(server, lib):
    server.enqueue(Reply.timeout(1.5), json.dumps(REPLIES["perceiver"]))
    out, rec = run(roles(server, lib, "*.timeout=0.3")["perceiver"].acall(inputs()["perceiver"]))
    # the first request was abandoned at the client's timeout (had the client waited 1.5 s for it,
    # that reply would have been used: no retry, one hit)
    assert out.answer == "red" and rec.retries == 1 and server.hits == 2


def test_broken_json_is_repaired_locally_without_another_request(server, lib):
    server.enqueue(Reply.malformed('{"sufficient": true, "reason": "door seen"'))
    out, rec = run(roles(server, lib)["sufficiency"].acall(inputs()["sufficiency"]))
    assert out.sufficient is True and server.hits == 1 and any("json_repair" in n for n in rec.notes)


def test_unusable_json_gets_one_repair_turn_with_the_error(server, lib):
    server.enqueue(Reply.malformed('{"sufficient": "perhaps"}'), json.dumps(REPLIES["sufficiency"]))
    out, rec = run(roles(server, lib)["sufficiency"].acall(inputs()["sufficiency"]))
    assert out.sufficient is False and rec.repair_turns == 1 and server.hits == 2
    last = server.requests[1]["messages"]
    assert last[-2]["role"] == "assistant" and "sufficient" in last[-1]["content"]


def test_missing_usage_is_zero_tokens_and_a_note(server, lib):
    server.enqueue(Reply.no_usage(json.dumps(REPLIES["query"])))
    out, rec = run(roles(server, lib)["query"].acall(inputs()["query"]))
    assert out.query and rec.input_tokens == rec.output_tokens == 0
    assert any("no usage metadata" in n for n in rec.notes)


def test_provider_cache_reads_are_recorded(server, lib):
    server.enqueue(
        Reply(
            content=json.dumps(REPLIES["sufficiency"]),
            usage={"prompt_tokens": 900, "completion_tokens": 12, "prompt_tokens_details": {"cached_tokens": 512}},
        )
    )
    _, rec = run(roles(server, lib)["sufficiency"].acall(inputs()["sufficiency"]))
    assert (rec.input_tokens, rec.output_tokens, rec.cached_input_tokens) == (900, 12, 512)


def test_second_identical_call_is_a_cache_hit_with_no_request(server, lib, tmp_path):
    server.enqueue(json.dumps(REPLIES["scanner"]))
    cache = ResponseCache(tmp_path / "cache.sqlite")
    r = roles(server, lib, cache=cache)
    first, rec1 = run(r["scanner"].acall(inputs()["scanner"]))
    second, rec2 = run(
        roles(server, lib, cache=ResponseCache(tmp_path / "cache.sqlite"))["scanner"].acall(inputs()["scanner"])
    )
    assert first == second and server.hits == 1
    assert not rec1.cache_hit and rec2.cache_hit and rec2.input_tokens == 0 and rec2.output_tokens == 0
    assert f"input={rec1.input_tokens}" in rec2.notes[0]


def test_auto_moves_past_a_rejected_method_over_http(server, lib):
    def reply(body):
        if "response_format" in body:
            return Reply.error(400, "response_format json_schema is not supported")
        return Reply(content=json.dumps(REPLIES["sufficiency"]))

    server.script, server.repeat_last = [reply], True
    r = roles(server, lib, "*.structured=auto")
    out, rec = run(r["sufficiency"].acall(inputs()["sufficiency"]))
    # json_schema, then JSON mode with the schema, both refused (each once), then a tool call
    assert out.sufficient is False and server.hits == 3 and "tools" in server.requests[2]
    assert [b["response_format"]["type"] for b in server.requests[:2]] == ["json_schema", "json_object"]
    assert r["sufficiency"].caller.method == "function_calling"
    assert sum("refused by" in n for n in rec.notes) == 2 and rec.retries == 0
    out, _ = run(r["sufficiency"].acall(inputs()["sufficiency"]))
    assert server.hits == 4  # remembered: no second rejected request


def test_client_side_rate_limit_spaces_requests(server, lib):
    server.script, server.repeat_last = [json.dumps(REPLIES["perceiver"])], True
    r = roles(server, lib, "perceiver.rpm=300")  # one request per 0.2 s
    t0 = time.perf_counter()
    for _ in range(3):
        run(r["perceiver"].acall(inputs()["perceiver"]))
    assert time.perf_counter() - t0 >= 0.35 and server.hits == 3


def test_the_api_key_never_reaches_records_logs_or_the_cache(server, lib, tmp_path, caplog):
    caplog.set_level(logging.DEBUG)
    server.enqueue(Reply.error(429), json.dumps(REPLIES["decider"]), Reply.malformed("nope"), "still nope")
    db = tmp_path / "secret.sqlite"
    r = roles(server, lib, cache=ResponseCache(db))
    _, rec1 = run(r["decider"].acall(inputs()["decider"]))
    _, rec2 = run(r["query"].acall(inputs()["query"]))
    assert rec1.retries == 1 and rec2.fallback
    assert server.headers[0].get("authorization") == f"Bearer {SECRET}"  # the key was really used
    assert SECRET not in caplog.text
    assert SECRET not in rec1.model_dump_json() + rec2.model_dump_json()
    blob = b"".join(p.read_bytes() for p in tmp_path.iterdir() if p.name.startswith("secret.sqlite"))
    assert blob and SECRET.encode() not in blob
    assert SECRET not in repr(r["decider"].caller.model) and SECRET not in str(config(server).model_dump())


def test_roles_with_the_same_spec_share_one_model(server, lib):
    r = roles(server, lib, "perceiver.max_image_side=512")
    assert r["query"].caller is r["decider"].caller  # orchestrator and decider specs are equal
    assert r["perceiver"].caller is not r["scanner"].caller
