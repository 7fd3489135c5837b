"""The public fake model server: schema-driven random replies that validate, faults, counters, the CLI."""

from __future__ import annotations

import asyncio
import json
import random
import signal
import subprocess
import sys
import threading
import urllib.error
import urllib.request

import jsonschema
import pytest
from langchain_core.messages import HumanMessage, SystemMessage

from profocus_graph.contracts import (
    CallRecord,
    Decision,
    Perception,
    ScanResult,
    SemanticValues,
    Sufficiency,
    VisualQuery,
)
from profocus_graph.fake_server import FakeOpenAIServer, request_schema, unusable_calls
from profocus_graph.fake_values import labels_in, malformed, random_value
from profocus_graph.models import StructuredCaller, load_chat_model, load_models_config, parse_reply

CONTRACTS = (ScanResult, VisualQuery, SemanticValues, Decision, Perception, Sufficiency)
RICH = {
    "$defs": {
        "Leaf": {
            "type": "object",
            "properties": {"kind": {"enum": ["a", "b", "c"]}, "n": {"type": "integer", "exclusiveMinimum": 3}},
            "required": ["kind", "n"],
            "additionalProperties": False,
        },
        "Node": {
            "type": "object",
            "properties": {
                "leaf": {"$ref": "#/$defs/Leaf"},
                "maybe": {"anyOf": [{"type": "string"}, {"type": "null"}]},
            },
            "required": ["leaf", "maybe"],
        },
    },
    "type": "object",
    "properties": {
        "pair": {"type": "array", "prefixItems": [{"type": "number"}, {"type": "boolean"}], "items": False},
        "box": {"type": "array", "prefixItems": [{"type": "integer"}] * 4, "minItems": 4, "maxItems": 4},
        "tags": {
            "type": "array",
            "items": {"type": "string", "minLength": 3, "maxLength": 8},
            "minItems": 2,
            "maxItems": 3,
        },
        "nodes": {"type": "array", "items": {"$ref": "#/$defs/Node"}, "minItems": 1},
        "ratio": {"type": "number", "minimum": -2.5, "maximum": -1.0},
        "flag": {"type": ["boolean", "null"]},
        "fixed": {"const": 42},
        "mixed": {"allOf": [{"$ref": "#/$defs/Leaf"}]},
        "waypoint": {"type": "string"},
    },
    "required": ["pair", "box", "tags", "nodes", "ratio", "flag", "fixed", "mixed", "waypoint"],
    "additionalProperties": False,
}


@pytest.mark.parametrize("contract", CONTRACTS, ids=lambda c: c.__name__)
def test_random_values_validate_against_every_contract_schema(contract):
    schema = contract.model_json_schema()
    rng = random.Random(1)
    for _ in range(200):
        value = random_value(schema, rng, labels=["W1", "W2"])
        jsonschema.Draft202012Validator(schema).validate(value)
        contract.model_validate(value)


def test_random_values_cover_enums_tuples_bounds_nested_defs_and_nullable_fields():
    rng = random.Random(2)
    seen = {"kinds": set(), "maybe": set(), "flag": set(), "waypoint": set()}
    for _ in range(300):
        v = random_value(RICH, rng, labels=["W3", "W7"])
        jsonschema.Draft202012Validator(RICH).validate(v)
        assert len(v["pair"]) <= 2 and len(v["box"]) == 4 and all(isinstance(x, int) for x in v["box"])
        seen["kinds"].add(v["mixed"]["kind"])
        seen["maybe"].add(type(v["nodes"][0]["maybe"]).__name__)
        seen["flag"].add(type(v["flag"]).__name__)
        seen["waypoint"].add(v["waypoint"])
    assert seen["kinds"] == {"a", "b", "c"} and seen["maybe"] == {"str", "NoneType"}
    assert seen["flag"] == {"bool", "NoneType"} and seen["waypoint"] == {
        "W3",
        "W7",
    }  # named waypoints take prompt labels


def test_fixed_values_apply_where_they_validate_only():
    schema = Decision.model_json_schema()
    rng = random.Random(3)
    assert all(random_value(schema, rng, fixed={"action": "move"})["action"] == "move" for _ in range(50))
    # a value that does not fit the enum is ignored rather than sent invalid
    assert {random_value(schema, rng, fixed={"action": "fly"})["action"] for _ in range(50)} == {"move", "stop"}


@pytest.mark.parametrize("contract", CONTRACTS, ids=lambda c: c.__name__)
def test_repairable_replies_parse_back_and_unusable_ones_do_not(contract):
    rng = random.Random(4)
    for _ in range(30):
        text = json.dumps(random_value(contract.model_json_schema(), rng))
        out, _ = parse_reply(malformed(text, "repairable", rng), contract)
        assert out == contract.model_validate_json(text)
        with pytest.raises(ValueError):
            parse_reply(malformed(text, "unusable", rng), contract)


def test_the_schema_is_read_from_every_request_shape():
    s = {"type": "object", "properties": {"ok": {"type": "boolean"}}, "required": ["ok"]}
    msgs = [{"role": "system", "content": "It must validate against this JSON schema:\n" + json.dumps(s)}]
    assert request_schema({"response_format": {"type": "json_schema", "json_schema": {"name": "x", "schema": s}}}) == (
        s,
        None,
    )
    assert request_schema({"response_format": {"type": "json_object", "schema": s}}) == (s, None)  # llama.cpp
    assert request_schema({"guided_json": s}) == (s, None)  # vLLM
    tool = {"type": "function", "function": {"name": "Ping", "parameters": s}}
    assert request_schema({"tools": [tool]}) == (s, "Ping")
    assert request_schema({"messages": msgs, "response_format": {"type": "json_object"}}) == (s, None)
    assert request_schema({"messages": msgs}) == (s, None)  # prompt-and-parse
    assert request_schema({"messages": [{"role": "user", "content": "hi"}]}) == (None, None)


def _caller(url: str, method: str, **extra) -> StructuredCaller:
    cfg = load_models_config(
        preset="local-vllm",
        overrides=[
            f"*.base_url={url}",
            "*.model=openai:fake",
            f"*.structured={method}",
            "*.timeout=5",
            "*.backoff=0.01",
        ]
        + [f"*.{k}={v}" for k, v in extra.items()],
    )
    return StructuredCaller(load_chat_model(cfg.decider, role="decider"), cfg.decider, roles=("decider",))


def _ask(caller: StructuredCaller, schema, text: str = "Choose W1 or W2."):
    msgs = [SystemMessage(content="You decide."), HumanMessage(content=text)]
    return asyncio.run(caller.acall(msgs, schema, record=CallRecord(role="decider", call="decide"), fallback=None))


@pytest.mark.parametrize("method", ["json_schema", "function_calling", "json_mode", "prompt"])
def test_every_structured_method_gets_a_valid_reply_over_http(method):
    with FakeOpenAIServer(seed=5, fixed={"action": "move"}) as srv:
        out, rec = _ask(_caller(srv.url, method), Decision)
        assert out.action == "move" and out.waypoint in ("W1", "W2", None)
        assert rec.fallback is None and rec.input_tokens > 0 and rec.repair_turns == 0
        assert srv.stats()["tool_replies"] == (1 if method == "function_calling" else 0)


def test_replies_depend_on_the_request_only_so_concurrency_never_changes_them():
    bodies = [
        {
            "model": "m",
            "messages": [{"role": "user", "content": f"q{i}"}],
            "guided_json": SemanticValues.model_json_schema(),
        }
        for i in range(6)
    ]

    def replies(order):
        with FakeOpenAIServer(seed=9) as srv:
            return {i: _post(srv.url, bodies[i])["choices"][0]["message"]["content"] for i in order}

    assert replies(range(6)) == replies(reversed(range(6)))


def _post(url: str, body: dict, headers: dict | None = None) -> dict:
    req = urllib.request.Request(
        url + "/chat/completions",
        data=json.dumps(body).encode(),
        headers={"content-type": "application/json", **(headers or {})},
    )
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def _status(url: str, body: dict, headers: dict | None = None) -> tuple[int, dict]:
    try:
        return 200, _post(url, body, headers)
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_faults_are_drawn_per_attempt_and_counted():
    body = {
        "model": "m",
        "messages": [{"role": "user", "content": "x"}],
        "guided_json": Sufficiency.model_json_schema(),
    }
    with FakeOpenAIServer(seed=1, p_429=0.3, p_500=0.3, p_malformed=0.4) as srv:
        codes = [_status(srv.url, body)[0] for _ in range(200)]
        stats = srv.stats()
    assert set(codes) == {200, 429, 500}
    assert stats["chat_requests"] == 200 and sum(stats["outcomes"].values()) == 200
    assert stats["faults"]["429"] == codes.count(429) and stats["faults"]["500"] == codes.count(500)
    assert stats["faults"]["repairable"] > 0 and stats["faults"]["unusable"] > 0


def test_unknown_model_is_404_and_a_wrong_key_is_401_quoting_the_header():
    body = {"model": "nope", "messages": [{"role": "user", "content": "x"}]}
    with FakeOpenAIServer(models=("served",), api_key="sk-right-key-123456") as srv:
        code, err = _status(srv.url, body, {"authorization": "Bearer sk-wrong-key-987654"})
        assert code == 401 and "Bearer sk-wrong-key-987654" in err["error"]["message"]
        code, err = _status(srv.url, body, {"authorization": "Bearer sk-right-key-123456"})
        assert code == 404 and err["error"]["code"] == "model_not_found"
        with urllib.request.urlopen(srv.url + "/models") as r:
            assert [m["id"] for m in json.loads(r.read())["data"]] == ["served"]


def test_serves_64_requests_at_once():
    body = {"model": "m", "messages": [{"role": "user", "content": "x"}], "guided_json": Perception.model_json_schema()}
    results: list[int] = []
    with FakeOpenAIServer(latency=0.3) as srv:
        threads = [threading.Thread(target=lambda: results.append(_status(srv.url, body)[0])) for _ in range(64)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(30)
        assert results == [200] * 64 and srv.stats()["chat_requests"] == 64


def test_unusable_calls_counts_exactly_the_fallbacks_a_client_takes():
    """Over many calls with every fault on, the client's fallbacks equal what the server's log says
    could not be repaired (retries exhausted, or unusable twice)."""
    rounds = 120
    with FakeOpenAIServer(seed=3, p_malformed=0.45, p_429=0.25, p_500=0.25) as srv:
        caller = _caller(srv.url, "json_schema", max_retries=2, backoff_max=0.01, down_after=1000)

        async def many():
            out = []
            for i in range(rounds):
                msgs = [SystemMessage(content="s"), HumanMessage(content=f"question {i}")]
                rec = CallRecord(role="decider", call="decide")
                _, rec = await caller.acall(msgs, Sufficiency, record=rec, fallback=Sufficiency(sufficient=True))
                out.append(rec)
            return out

        records = asyncio.run(many())
        log = list(srv.log)
    fallbacks = sum(r.fallback is not None for r in records)
    assert fallbacks > 0 and fallbacks == unusable_calls(log, max_retries=2)
    assert len(log) == sum(1 + r.retries + r.repair_turns for r in records)  # every request accounted for


def test_labels_in_finds_waypoint_labels_once_in_order():
    assert labels_in("W2 at ... W10, then W2 again; not XW3") == ["W2", "W10"]


def test_labels_in_prefers_the_labels_a_prompt_lists_as_choices():
    prompt = "Step 0: at W0, then W1.\nCandidates:\nW4 (id abc): heading 30\nW2 (id def): heading -10\nW4 again"
    assert labels_in(prompt) == ["W4", "W2"]


def test_the_cli_serves_until_terminated_and_prints_its_counters():
    proc = subprocess.Popen(
        [sys.executable, "-m", "profocus_graph.cli", "models", "fake-server", "--port", "0", "--fix", "action=move"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        first = proc.stdout.readline()
        url = first.split(" at ", 1)[1].split(" ", 1)[0]
        body = {
            "model": "m",
            "messages": [{"role": "user", "content": "x"}],
            "guided_json": Decision.model_json_schema(),
        }
        reply = json.loads(_post(url, body)["choices"][0]["message"]["content"])
        assert reply["action"] == "move"
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0 and '"chat_requests": 1' in err


def _chat(url: str, messages: list[dict], model: str = "m") -> dict:
    import json as _json
    import urllib.request as _req

    body = _json.dumps({"model": model, "messages": messages}).encode()
    request = _req.Request(url + "/chat/completions", data=body, headers={"content-type": "application/json"})
    return _json.loads(_req.urlopen(request, timeout=10).read())["usage"]


def test_the_prompt_cache_counts_a_shared_prefix_in_openai_blocks():
    system = {"role": "system", "content": "x" * 6000}  # 1,500 tokens at 4 characters a token
    with FakeOpenAIServer() as srv:
        first = _chat(srv.url, [system, {"role": "user", "content": "one"}])
        second = _chat(srv.url, [system, {"role": "user", "content": "two"}])
        other = _chat(srv.url, [system, {"role": "user", "content": "two"}], model="other")
        short = _chat(srv.url, [{"role": "system", "content": "x" * 800}, {"role": "user", "content": "a"}])
        again = _chat(srv.url, [{"role": "system", "content": "x" * 800}, {"role": "user", "content": "a"}])
        stats = srv.stats()
    assert first["prompt_tokens_details"]["cached_tokens"] == 0
    cached = second["prompt_tokens_details"]["cached_tokens"]
    assert (
        cached % 128 == 0 and 1024 <= cached <= second["prompt_tokens"] and second["prompt_tokens"] - cached < 128 + 8
    )
    assert other["prompt_tokens_details"]["cached_tokens"] == 0  # caches are per model
    assert short["prompt_tokens_details"]["cached_tokens"] == again["prompt_tokens_details"]["cached_tokens"] == 0
    assert stats["cached_tokens"] == cached and stats["prompt_tokens"] > 3 * 1500


def test_the_prompt_cache_in_deepseek_style_and_switched_off():
    system = {"role": "system", "content": "y" * 2000}
    with FakeOpenAIServer(cache_style="deepseek") as srv:
        _chat(srv.url, [system, {"role": "user", "content": "one"}])
        u = _chat(srv.url, [system, {"role": "user", "content": "two"}])
    assert u["prompt_cache_hit_tokens"] % 64 == 0 and u["prompt_cache_hit_tokens"] >= 448
    assert u["prompt_cache_hit_tokens"] + u["prompt_cache_miss_tokens"] == u["prompt_tokens"]
    with FakeOpenAIServer(prefix_cache=False) as srv:
        _chat(srv.url, [system, {"role": "user", "content": "one"}])
        u = _chat(srv.url, [system, {"role": "user", "content": "two"}])
    assert "prompt_tokens_details" not in u and "prompt_cache_hit_tokens" not in u
    with pytest.raises(ValueError, match="cache_style"):
        FakeOpenAIServer(cache_style="anthropic")


def test_a_random_decision_always_names_one_of_the_listed_labels():
    import random as _random

    from profocus_graph.contracts import Decision
    from profocus_graph.fake_values import random_value

    schema = Decision.model_json_schema()
    picks = [random_value(schema, _random.Random(i), labels=["W1", "W2"], fixed={"action": "move"}) for i in range(40)]
    assert all(p["action"] == "move" and p["waypoint"] in ("W1", "W2") for p in picks)


def test_replies_by_order_do_not_depend_on_the_prompt_text():
    def ask(srv, text):
        import json as _json
        import urllib.request as _req

        body = {
            "model": "m",
            "messages": [{"role": "user", "content": text}],
            "response_format": {
                "type": "json_schema",
                "json_schema": {
                    "name": "S",
                    "schema": {"type": "object", "properties": {"x": {"type": "number"}}, "required": ["x"]},
                },
            },
        }
        req = _req.Request(
            srv.url + "/chat/completions", data=_json.dumps(body).encode(), headers={"content-type": "application/json"}
        )
        return _json.loads(_req.urlopen(req, timeout=10).read())["choices"][0]["message"]["content"]

    with FakeOpenAIServer(by_order=True) as a, FakeOpenAIServer(by_order=True) as b:
        assert [ask(a, "one"), ask(a, "two")] == [ask(b, "uno"), ask(b, "dos")]
    with FakeOpenAIServer() as c:
        assert ask(c, "one") != ask(c, "uno") or ask(c, "two") != ask(c, "dos")
