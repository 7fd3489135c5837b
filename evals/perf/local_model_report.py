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
import statistics
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

TRUNCATED = "reply truncated at max_tokens"
REPAIRED = ("broken JSON repaired", "the truncated reply was repaired")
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
    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for recs in runs.values():
        for r in recs:
            for c in r.get("calls", []):
                if c.get("model", "offline") != "offline" and not c.get("cache_hit"):
                    by[f"{c['role']}/{c['call']}"].append(c)
    head = (
        "| role/call | calls | prompt tokens | completion tokens | median s | p90 s | valid at once | "
        "after repair | fallen back (call) | cut at max_tokens | method notes |"
    )
    out = [head, "|" + "---|" * 11]
    total: list[dict[str, Any]] = []
    for key in sorted(by):
        out.append(_row(key, by[key]))
        total += by[key]
    if total:
        out.append(_row("**all**", total))
    return out


def _row(key: str, calls: list[dict[str, Any]]) -> str:
    secs = sorted(c["seconds"] for c in calls)
    kinds = Counter(outcome(c) for c in calls)
    cut = sum(n.startswith(TRUNCATED) for c in calls for n in c.get("notes", []))
    switches = sum(any(s in n for s in SWITCHES) for c in calls for n in c.get("notes", []))
    p90 = secs[min(len(secs) - 1, int(0.9 * len(secs)))]
    return (
        f"| {key} | {len(calls)} | {sum(c['input_tokens'] for c in calls)} | {sum(c['output_tokens'] for c in calls)} "
        f"| {statistics.median(secs):.1f} | {p90:.1f} | {pct(kinds['valid'], len(calls))} "
        f"| {pct(kinds['repaired'], len(calls))} | {pct(kinds['fallback'], len(calls))} | {cut} | {switches} |"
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


def fallback_reasons(runs: dict[str, list[dict[str, Any]]]) -> list[str]:
    reasons: Counter[str] = Counter()
    for recs in runs.values():
        for r in recs:
            for c in r.get("calls", []):
                if c.get("fallback"):
                    reasons[f"{c['role']}/{c['call']}: " + c["fallback"].split(":", 1)[0]] += 1
            for f in r.get("fallbacks") or []:
                if isinstance(f, dict):
                    why = str(f.get("reason", "")).split(";", 1)[0]
                    reasons[
                        f"role {f.get('role')}/{f.get('call')}: {f.get('id', '').rsplit(':', 1)[-1]} ({why[:60]})"
                    ] += 1
                else:
                    reasons[f"role: {str(f)[:70]}"] += 1
    return [f"- {n} × {k}" for k, n in reasons.most_common()]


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
