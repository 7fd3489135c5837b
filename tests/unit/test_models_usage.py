"""Usage and cost: per call from usage_metadata, aggregated by role and in total."""

from __future__ import annotations

import pytest
from langchain_core.messages import AIMessage

from profocus_graph.contracts import CallRecord
from profocus_graph.models import Price, call_cost, load_models_config, summarize, usage_of
from profocus_graph.models.usage import NO_USAGE_NOTE


def test_usage_of_reads_tokens_and_cache_reads():
    msg = AIMessage(
        content="x",
        usage_metadata={
            "input_tokens": 120,
            "output_tokens": 30,
            "total_tokens": 150,
            "input_token_details": {"cache_read": 100},
        },
    )
    u = usage_of(msg)
    assert (u.input_tokens, u.output_tokens, u.cached_input_tokens, u.missing) == (120, 30, 100, 0)


def test_missing_usage_is_zero_never_a_crash():
    u = usage_of(AIMessage(content="x"))
    assert (u.input_tokens, u.output_tokens, u.missing) == (0, 0, 1)
    assert usage_of(object()).missing == 1


def test_cost_discounts_cached_input():
    rec = CallRecord(
        role="decider",
        call="decide",
        model="openai:m",
        input_tokens=1_000_000,
        output_tokens=500_000,
        cached_input_tokens=400_000,
    )
    assert call_cost(rec, Price(input=2.0, output=8.0, cached_input=0.5)) == pytest.approx(1.2 + 0.2 + 4.0)
    assert call_cost(rec, Price(input=2.0, output=8.0)) == pytest.approx(2.0 + 4.0)
    assert call_cost(rec, None) == 0.0


def test_summarize_by_role_call_and_total_with_prices():
    cfg = load_models_config(preset="gpt-4o")
    recs = [
        CallRecord(
            role="orchestrator",
            call="query",
            model="openai:gpt-4o",
            input_tokens=1000,
            output_tokens=100,
            retries=1,
            seconds=0.5,
        ),
        CallRecord(
            role="orchestrator",
            call="sufficiency",
            model="openai:gpt-4o",
            cache_hit=True,
            notes=["cache hit: original usage input=900 output=90 cached_input=0"],
        ),
        CallRecord(
            role="perceiver",
            call="answer",
            model="openai:gpt-4o",
            input_tokens=2000,
            output_tokens=50,
            images=1,
            pixels=1024 * 512,
            fallback="invalid output",
            notes=[NO_USAGE_NOTE],
        ).model_dump(),
    ]
    s = summarize(recs, prices=cfg)
    t = s["total"]
    assert (t["calls"], t["input_tokens"], t["output_tokens"], t["images"], t["pixels"]) == (3, 3000, 150, 1, 524288)
    assert (t["retries"], t["cache_hits"], t["fallbacks"], t["missing_usage"]) == (1, 1, 1, 1)
    assert t["cost_usd"] == pytest.approx((3000 * 2.5 + 150 * 10.0) / 1e6)
    assert s["by_role"]["orchestrator"]["calls"] == 2 and s["by_call"]["perceiver/answer"]["fallbacks"] == 1
    assert summarize([])["total"]["calls"] == 0


def test_cached_tokens_are_read_from_openai_and_deepseek_usage():
    from langchain_core.messages import AIMessage

    from profocus_graph.models.usage import cached_tokens_of, usage_of

    openai = AIMessage(
        content="{}",
        usage_metadata={
            "input_tokens": 2000,
            "output_tokens": 5,
            "total_tokens": 2005,
            "input_token_details": {"cache_read": 1536},
        },
    )
    deepseek = AIMessage(
        content="{}",
        usage_metadata={"input_tokens": 2000, "output_tokens": 5, "total_tokens": 2005},
        response_metadata={
            "token_usage": {"prompt_tokens": 2000, "prompt_cache_hit_tokens": 1920, "prompt_cache_miss_tokens": 80}
        },
    )
    assert cached_tokens_of(openai) == 1536 and usage_of(openai).cached_input_tokens == 1536
    assert cached_tokens_of(deepseek) == 1920 and usage_of(deepseek).cached_input_tokens == 1920
    assert cached_tokens_of(AIMessage(content="")) == 0


def test_a_deepseek_reply_over_http_is_priced_at_the_cached_rate():
    from profocus_graph.contracts import CallRecord
    from profocus_graph.models.config import Price
    from profocus_graph.models.usage import call_cost

    rec = CallRecord(role="orchestrator", call="query", input_tokens=2000, cached_input_tokens=1920, output_tokens=10)
    price = Price(input=0.28, output=0.42, cached_input=0.028)
    assert call_cost(rec, price) == pytest.approx((80 * 0.28 + 1920 * 0.028 + 10 * 0.42) / 1e6)
