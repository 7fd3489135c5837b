"""What a real (weak, slow) model did in a run: per role and call, and against the offline roles.

Reads ``episodes.jsonl`` of run folders made with ``--models local-llama`` (or any LLM models) and of
the same episodes with the offline roles, and prints, in Markdown:

* per role/call: calls, prompt and completion tokens (what the server's ``usage`` said), median and
  90th-percentile seconds, and how each reply ended up — valid at once, valid after a repair (json-repair
  of a cut or broken reply, or a repair turn), fallen back — plus replies cut at ``max_tokens`` and
  structured-method switches;
* per run: episodes, errored episodes, NE / SR / OSR / SPL / nDTW against the offline run of the same
  episodes, and the fallbacks by reason: a call's (its structured output failed past the repair turn)
  and the roles' own (a decision naming no candidate, a missing semantic value: the reply was valid JSON,
  its content was not usable).

    python evals/perf/local_model_report.py --local runs/local/mp3d-profocus --offline runs/offline/mp3d-profocus
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

TRUNCATED = "reply truncated at max_tokens"
REPAIRED = ("broken JSON repaired", "the truncated reply was repaired")
CALL_FALLBACK = (
    "invalid output after",
    "model failed after",
    "model declined",
)  # a call's own fallback, as a role records it
SWITCHES = ("switched to ", "negotiated for this endpoint")


def records(folder: Path) -> list[dict[str, Any]]:
    path = folder / "episodes.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def outcome(call: dict[str, Any]) -> str:
    """``fallback``, ``repaired`` (json-repair or a repair turn) or ``valid`` (valid at once)."""
    if call.get("fallback"):
        return "fallback"
    if call.get("repair_turns") or any(n.startswith(REPAIRED) for n in call.get("notes", [])):
        return "repaired"
    return "valid"


def pct(n: int, d: int) -> str:
    return f"{100 * n / d:.0f} %" if d else "–"


def role_table(runs: dict[str, list[dict[str, Any]]]) -> list[str]:
    """One row per role/call of the model calls that reached the server (cache hits are counted apart:
    their tokens and seconds are not this run's), and a total row."""
    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    hits: Counter[str] = Counter()
    unusable: Counter[str] = Counter()
    for recs in runs.values():
        for r in recs:
            for c in r.get("calls", []):
                if c.get("model", "offline") == "offline":
                    continue
                key = f"{c['role']}/{c['call']}"
                if c.get("cache_hit"):
                    hits[key] += 1
                else:
                    by[key].append(c)
            for f in r.get("fallbacks") or []:
                if isinstance(f, dict) and not str(f.get("reason", "")).startswith(CALL_FALLBACK):
                    unusable[_call_key(f, r)] += 1
    head = (
        "| role/call | calls | prompt tokens | completion tokens | median s | p90 s | valid at once | "
        "after repair | fallen back (call) | cut at max_tokens | method notes | content unusable | cache hits |"
    )
    out = [head, "|" + "---|" * 13]
    total: list[dict[str, Any]] = []
    for key in sorted(by):
        out.append(_row(key, by[key], unusable[key], hits[key]))
        total += by[key]
    if total:
        out.append(_row("**all**", total, sum(unusable[k] for k in by), sum(hits.values())))
    return out


def _call_key(fallback: dict[str, Any], record: dict[str, Any]) -> str:
    """The role/call a role's fallback belongs to: its own, or the one model call of that role in the
    episode when the names differ (records written before the NavGPT-style decider's fallbacks were filed
    under its ``navgpt`` calls named them ``decide``)."""
    key = f"{fallback.get('role')}/{fallback.get('call')}"
    mine = {f"{c['role']}/{c['call']}" for c in record.get("calls", []) if c["role"] == fallback.get("role")}
    mine = {k for k in mine if k != f"{fallback.get('role')}/detect"}
    return next(iter(mine)) if key not in mine and len(mine) == 1 else key


def _row(key: str, calls: list[dict[str, Any]], unusable: int, hits: int) -> str:
    secs = sorted(c["seconds"] for c in calls)
    kinds = Counter(outcome(c) for c in calls)
    cut = sum(n.startswith(TRUNCATED) for c in calls for n in c.get("notes", []))
    switches = sum(any(s in n for s in SWITCHES) for c in calls for n in c.get("notes", []))
    p90 = secs[min(len(secs) - 1, int(0.9 * len(secs)))]
    n = len(calls)
    return (
        f"| {key} | {n} | {sum(c['input_tokens'] for c in calls)} | {sum(c['output_tokens'] for c in calls)} "
        f"| {statistics.median(secs):.1f} | {p90:.1f} | {pct(kinds['valid'], n)} "
        f"| {pct(kinds['repaired'], n)} | {pct(kinds['fallback'], n)} | {cut} | {switches} | {unusable} | {hits} |"
    )


def metrics_table(pairs: list[tuple[str, list[dict[str, Any]], list[dict[str, Any]]]]) -> list[str]:
    out = [
        "| run | roles | episodes | errored | NE | SR | OSR | SPL | nDTW | fallbacks/episode | seconds/episode |",
        "|" + "---|" * 11,
    ]
    for name, local, offline in pairs:
        ids = {r["instr_id"] for r in local}
        off = [r for r in offline if r["instr_id"] in ids]
        for label, recs in (("local", local), ("offline", off)):
            out.append(_metrics_row(name, label, recs))
    return out


def _metrics_row(name: str, label: str, recs: list[dict[str, Any]]) -> str:
    if not recs:
        return f"| {name} | {label} | 0 | | | | | | | | |"

    def mean(k: str, scale: float = 1.0) -> str:
        vals = [r["metrics"][k] for r in recs if r["metrics"].get(k) is not None]
        return f"{scale * statistics.fmean(vals):.2f}" if vals else "–"

    errors = sum(bool(r.get("error")) for r in recs)
    falls = statistics.fmean(len(r.get("fallbacks") or []) for r in recs)
    secs = statistics.fmean(r["seconds"] for r in recs)
    return (
        f"| {name} | {label} | {len(recs)} | {errors} | {mean('NE')} | {mean('SR', 100)} | {mean('OSR', 100)} "
        f"| {mean('SPL', 100)} | {mean('nDTW', 100)} | {falls:.1f} | {secs:.0f} |"
    )


def reason_kind(reason: str) -> str:
    """A fallback's reason with its particulars (quoted names, waypoint labels, numbers, the
    validation details) taken out, so that like reasons count together."""
    kind = reason.split(": ValidationError", 1)[0]
    kind = re.sub(r"\"[^\"]*\"|'[^']*'", "'…'", kind)  # a repr quotes with " when the text has a '"
    kind = re.sub(r"\bW\d+\b", "W#", kind)
    kind = re.sub(r"\d+(\.\d+)?", "#", kind)
    return kind[:100]


def fallback_reasons(runs: dict[str, list[dict[str, Any]]]) -> list[str]:
    """The recorded fallbacks by role/call and kind of reason: a call's (its structured output failed
    past the repair turn: the role then takes its fallback, recorded again among the episode's
    fallbacks) and the roles' own (the reply was valid JSON, its content was not usable)."""
    reasons: Counter[str] = Counter()
    for recs in runs.values():
        for r in recs:
            for c in r.get("calls", []):
                if c.get("fallback"):
                    reasons[f"call {c['role']}/{c['call']}: {reason_kind(c['fallback'])}"] += 1
            for f in r.get("fallbacks") or []:
                if isinstance(f, dict):
                    reasons[f"role {f.get('role')}/{f.get('call')}: {reason_kind(str(f.get('reason', '')))}"] += 1
                else:
                    reasons[f"role: {reason_kind(str(f))}"] += 1
    return [f"- {n} × {k}" for k, n in sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--local", nargs="+", type=Path, required=True, help="run folders made with an LLM models config")
    ap.add_argument("--offline", nargs="*", type=Path, default=[], help="the same runs with offline roles (same order)")
    args = ap.parse_args()
    runs = {str(p): records(p) for p in args.local}
    offline = [records(p) for p in args.offline] + [[] for _ in range(len(args.local) - len(args.offline))]
    print("\n".join(role_table(runs)), "\n")
    pairs = [(p.name, runs[str(p)], off) for p, off in zip(args.local, offline)]
    print("\n".join(metrics_table(pairs)), "\n")
    print("Fallbacks by reason (calls whose structured output failed, then the roles' recorded fallbacks):")
    print("\n".join(fallback_reasons(runs)))


if __name__ == "__main__":
    main()
