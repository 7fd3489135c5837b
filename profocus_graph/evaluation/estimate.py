"""What a run will cost, measured before it runs: a small sample against the fake model server.

:func:`aestimate` runs a stable sample of episodes per agent with the run's own models configuration
pointed at an in-process :class:`~profocus_graph.fake_server.FakeOpenAIServer` — same model names, same
prices, same prompts and structured methods, no key, no response cache — so every prompt is rendered and
sent exactly as in the real run, and the server's simulated prompt cache reports what a provider's would.
The decider is told to keep moving (``action: move``), so episodes run to the step cap: the projection is
an upper bound on steps. :func:`profile` reads the same numbers from any run's records (calls, requests,
sequential round trips from call timestamps, tokens with cached ones apart, discarded speculative calls,
images, pixels, dollars) per episode and per step; :class:`Estimate` scales them to the whole run.

No real model is called: the configuration is rewritten to the fake server's URL before any role is built.
"""

from __future__ import annotations

import asyncio
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from profocus_graph.models.config import MODEL_ROLES, ModelsConfig, load_models_config
from profocus_graph.models.usage import model_requests, round_trips

__all__ = ["Profile", "Estimate", "profile", "fake_models", "aestimate", "ESTIMATE_SAMPLE"]

ESTIMATE_SAMPLE = 3
"""Episodes per agent the estimate runs by default."""


@dataclass
class Profile:
    """Per-episode and per-step cost of a set of episode records."""

    episodes: int = 0
    steps: float = 0.0
    """Steps per episode (decisions made)."""
    calls: float = 0.0
    """Model requests per step (calls an LLM role sent; response-cache and single-flight hits apart)."""
    round_trips: float = 0.0
    """Sequential round trips per step (overlapping calls count once: :func:`~.usage.round_trips`)."""
    seconds: float = 0.0
    """Wall seconds per step."""
    input_tokens: float = 0.0
    cached_input_tokens: float = 0.0
    output_tokens: float = 0.0
    images: float = 0.0
    pixels: float = 0.0
    discarded_calls: float = 0.0
    discarded_tokens: float = 0.0
    cost_usd: float | None = None
    """Dollars per episode at the records' prices (None: no price known)."""
    by_model: dict[str, dict[str, float]] = field(default_factory=dict)
    """Per ``provider:model``, per episode: calls, input, cached input and output tokens."""

    def per_episode(self, key: str) -> float:
        return getattr(self, key) * self.steps

    @property
    def cached_share(self) -> float:
        return self.cached_input_tokens / self.input_tokens if self.input_tokens else 0.0


def profile(records: Sequence[Mapping[str, Any]]) -> Profile:
    """Means over episode records (as the runner writes them): per step, except ``cost_usd`` and ``steps``."""
    rows = [r for r in records if not r.get("error")]
    if not rows:
        return Profile()
    steps = [max(1, len(r.get("steps") or [])) for r in rows]
    total_steps = sum(steps)
    per_step_trips: list[int] = []
    sums: dict[str, float] = defaultdict(float)
    by_model: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    for r in rows:
        calls = r.get("calls") or []
        by_step: dict[Any, list[Mapping[str, Any]]] = defaultdict(list)
        for c in calls:
            by_step[c.get("step")].append(c)
        per_step_trips += [round_trips(cs) for cs in by_step.values()]
        for rec in model_requests(calls):
            sums["calls"] += 1
            for k in ("input_tokens", "cached_input_tokens", "output_tokens", "images", "pixels"):
                sums[k] += getattr(rec, k)
            m = by_model[rec.model]
            m["calls"] += 1
            m["input_tokens"] += rec.input_tokens
            m["cached_input_tokens"] += rec.cached_input_tokens
            m["output_tokens"] += rec.output_tokens
            if rec.discarded:
                sums["discarded_calls"] += 1
                sums["discarded_tokens"] += rec.input_tokens + rec.output_tokens
        sums["seconds"] += float(r.get("seconds") or 0.0)
    costs = [(r.get("usage") or {}).get("cost_usd") for r in rows]
    n = len(rows)
    trips = sum(per_step_trips) / total_steps if total_steps else 0.0
    return Profile(
        episodes=n,
        steps=total_steps / n,
        round_trips=trips,
        cost_usd=sum(costs) / n if all(c is not None for c in costs) else None,
        by_model={k: {f: v / n for f, v in m.items()} for k, m in by_model.items()},
        **{k: v / total_steps for k, v in sums.items()},
    )


def fake_models(models: ModelsConfig, url: str) -> ModelsConfig:
    """``models`` with every non-offline role sent to ``url``: same names, prices, prompts and structured
    methods; no key, no response cache, quick retries."""
    data = models.model_dump(mode="json")
    for role in MODEL_ROLES:
        spec = data[role]
        if spec["model"] == "offline":
            continue
        spec.update(base_url=url, api_key_env=None, rpm=None, timeout=30.0, backoff=0.01, backoff_max=0.05)
        spec["kwargs"] = {}
    data["cache"] = {"enabled": False, "path": data["cache"]["path"]}
    return load_models_config(data)


@dataclass
class Estimate:
    """One agent's sample and its projection to ``episodes`` episodes."""

    agent: str
    sample: Profile
    episodes: int
    """Episodes of the whole run."""

    def total(self, key: str) -> float:
        """``key`` (a per-step :class:`Profile` field) over the whole run."""
        return self.sample.per_episode(key) * self.episodes

    @property
    def cost_usd(self) -> float | None:
        c = self.sample.cost_usd
        return None if c is None else c * self.episodes


async def aestimate(
    world: Any,
    agents: Mapping[str, Any],
    sample: Mapping[str, Sequence[Any]],
    totals: Mapping[str, int],
    out_dir: Path,
    *,
    server: Any,
    prices: Mapping[str, Any] | None,
) -> list[Estimate]:
    """Run ``sample[name]`` with each agent of ``agents`` (built on :func:`fake_models`), one at a time,
    and project to ``totals[name]`` episodes."""
    from profocus_graph.evaluation.results import read_results
    from profocus_graph.evaluation.runner import arun_eval

    out = []
    for name, agent in agents.items():
        folder = out_dir / name
        await arun_eval(world, agent, sample[name], folder, concurrency=1, prices=prices, break_after=0)
        out.append(Estimate(agent=name, sample=profile(read_results(folder / "episodes.jsonl")), episodes=totals[name]))
    return out


def run_estimate(*args: Any, **kwargs: Any) -> list[Estimate]:
    """:func:`aestimate` outside an event loop."""
    return asyncio.run(aestimate(*args, **kwargs))
