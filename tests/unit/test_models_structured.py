"""The structured-output layer: methods, parsing and repair, retries, fallbacks (scripted model)."""

from __future__ import annotations

import asyncio

import pytest
from langchain_core.exceptions import ModelAPIError, ModelAuthenticationError, ModelRateLimitError, ModelTimeoutError
from langchain_core.messages import AIMessage, HumanMessage, SystemMessage

from profocus_graph.contracts import CallRecord, Sufficiency, VisualQuery
from profocus_graph.errors import ModelError
from profocus_graph.models import ModelSpec, StructuredCaller, parse_reply
from profocus_graph.testing import ScriptedChatModel

MSGS = [SystemMessage(content="Judge sufficiency."), HumanMessage(content="Is it enough?")]


def spec(**kw) -> ModelSpec:
    return ModelSpec(model="openai:test", backoff=0.0, backoff_max=0.0, **kw)


def call(model, schema=Sufficiency, fallback=None, **kw):
    caller = StructuredCaller(model, spec(**kw))
    out, rec = asyncio.run(
        caller.acall(MSGS, schema, record=CallRecord(role="orchestrator", call="sufficiency"), fallback=fallback)
    )
    return out, rec, caller


@pytest.mark.parametrize("method", ["json_schema", "function_calling", "json_mode", "prompt"])
def test_every_method_yields_the_validated_object(method):
    m = ScriptedChatModel(script=['{"sufficient": true, "reason": "door seen"}'])
    out, rec, _ = call(m, structured=method)
    assert out == Sufficiency(sufficient=True, reason="door seen") and rec.fallback is None
    if method in ("json_mode", "prompt"):  # the schema travels in the system message
        assert '"sufficient"' in m.requests[0][0].content


@pytest.mark.parametrize(
    "text",
    [
        '<think>hmm</think>{"sufficient": false}',
        'Sure! ```json\n{"sufficient": false}\n```',
        '<|begin_of_box|>{"sufficient": false}<|end_of_box|>',
        'The answer is {"sufficient": false} as asked.',
    ],
)
def test_reply_wrappers_are_stripped(text):
    assert parse_reply(text, Sufficiency)[0] == Sufficiency(sufficient=False)


def test_broken_json_is_repaired_without_a_second_call():
    m = ScriptedChatModel(script=['{"sufficient": true, "reason": "ok",'])
    out, rec, _ = call(m, structured="prompt")
    assert out.sufficient is True and m.calls == 1 and rec.repair_turns == 0
    assert any("json_repair" in n for n in rec.notes)


def test_one_repair_turn_carries_the_validation_error_back():
    m = ScriptedChatModel(script=['{"reason": "forgot the field"}', '{"sufficient": false}'])
    out, rec, _ = call(m, structured="json_mode")
    assert out.sufficient is False and rec.repair_turns == 1 and m.calls == 2
    repair = m.requests[1]
    assert isinstance(repair[-2], AIMessage) and "sufficient" in repair[-1].content and "missing" in repair[-1].content


def test_failure_after_the_repair_turn_is_a_recorded_fallback_never_a_silent_one():
    m = ScriptedChatModel(script=["nope", "still nope"])
    out, rec, _ = call(m, fallback=lambda why: Sufficiency(sufficient=True, reason=why))
    assert out.sufficient is True and rec.fallback.startswith("invalid output after 1 repair turn")
    with pytest.raises(ModelError, match="orchestrator/sufficiency"):
        call(ScriptedChatModel(script=["nope", "still nope"]))


def test_transient_errors_are_retried_and_counted():
    m = ScriptedChatModel(script=[ModelRateLimitError("429"), ModelTimeoutError("slow"), '{"sufficient": true}'])
    out, rec, _ = call(m, max_retries=3)
    assert out.sufficient and rec.retries == 2 and m.calls == 3


def test_retries_past_the_limit_fall_back_or_raise():
    errors = [ModelAPIError("500")] * 3
    out, rec, _ = call(
        ScriptedChatModel(script=list(errors)), max_retries=2, fallback=Sufficiency(sufficient=True, reason="fb")
    )
    assert out.reason == "fb" and rec.retries == 2 and "model failed after 2 retries" in rec.fallback
    with pytest.raises(ModelError, match="after 2 retries"):
        call(ScriptedChatModel(script=list(errors)), max_retries=2)


def test_errors_no_retry_can_fix_raise_even_with_a_fallback():
    m = ScriptedChatModel(script=[ModelAuthenticationError("401 bad key")])
    with pytest.raises(ModelError, match="ModelAuthenticationError"):
        call(m, fallback=Sufficiency(sufficient=True))
    assert m.calls == 1


def test_auto_moves_past_methods_the_provider_rejects_and_remembers():
    class NoStructured(ScriptedChatModel):
        def with_structured_output(self, schema, *, method="function_calling", include_raw=False, **kw):
            raise NotImplementedError("no structured output here")

    m = NoStructured(script=['{"sufficient": true}', '{"sufficient": false}'])
    out, rec, caller = call(m, structured="auto")
    # json_schema needs with_structured_output; JSON mode with the schema is a bound response_format
    assert out.sufficient and caller.method == "json_mode_schema" and m.calls == 1
    assert [n for n in rec.notes if "refused" in n] == [
        "structured method json_schema refused by openai:test at its default URL "
        "(NotImplementedError: no structured output here); switched to json_mode_schema for this endpoint"
    ]
    assert m.request_kwargs[0]["response_format"]["type"] == "json_object"
    assert m.request_kwargs[0]["response_format"]["schema"]["title"] == "Sufficiency"
    out, rec, caller = call(m, structured="auto")  # a new caller of the same endpoint: no second refusal,
    assert not out.sufficient and m.calls == 2  # and its first record says which method and why
    assert rec.notes == [
        "structured method json_mode_schema, negotiated for this endpoint "
        "(json_schema refused: NotImplementedError: no structured output here)"
    ]


def test_missing_usage_counts_zero_and_says_so():
    out, rec, _ = call(ScriptedChatModel(script=['{"sufficient": true}'], usage=None))
    assert rec.input_tokens == rec.output_tokens == 0 and any("no usage metadata" in n for n in rec.notes)


def test_usage_sums_over_the_repair_turn_and_reads_cache_reads():
    usage = {"input_tokens": 100, "output_tokens": 10, "input_token_details": {"cache_read": 40}}
    m = ScriptedChatModel(script=["bad", '{"query": null}'], usage=usage)
    out, rec, _ = call(m, schema=VisualQuery)
    assert out.query is None and rec.input_tokens == 200 and rec.output_tokens == 20 and rec.cached_input_tokens == 80


def test_a_refusal_falls_back_with_its_reason():
    from langchain_core.exceptions import ModelRefusalError

    out, rec, _ = call(ScriptedChatModel(script=[ModelRefusalError("no")]), fallback=Sufficiency(sufficient=True))
    assert out.sufficient and rec.fallback.startswith("model declined: ModelRefusalError")
