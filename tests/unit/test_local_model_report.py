"""evals/perf/local_model_report.py: per role/call outcomes, the paired metrics and the fallback reasons,
on hand-made episode records (the shape ``profocus eval`` writes)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "evals" / "perf" / "local_model_report.py"
spec = importlib.util.spec_from_file_location("local_model_report", SCRIPT)
report = importlib.util.module_from_spec(spec)
spec.loader.exec_module(report)


def call(role: str, name: str, seconds: float, tin: int, tout: int, **extra) -> dict:
    return {
        "role": role,
        "call": name,
        "model": "openai:gemma-3-270m",
        "seconds": seconds,
        "input_tokens": tin,
        "output_tokens": tout,
        "notes": [],
        "repair_turns": 0,
        "fallback": None,
        **extra,
    }


CUT = "reply truncated at max_tokens (finish_reason=length) after 64 tokens (max_tokens=64)"
LOCAL = [
    {
        "instr_id": "e1",
        "metrics": {"NE": 4.0, "SR": 1.0, "OSR": 1.0, "SPL": 0.5, "nDTW": 0.6},
        "seconds": 100.0,
        "error": None,
        "calls": [
            {"role": "scanner", "call": "detect", "model": "offline", "seconds": 0.0},
            call("decider", "navgpt", 10.0, 900, 20),
            call("decider", "navgpt", 30.0, 950, 64, notes=[CUT, "broken JSON repaired with json_repair"]),
            call(
                "orchestrator",
                "value",
                50.0,
                1000,
                128,
                repair_turns=1,
                fallback="invalid output after 1 repair turn: X",
            ),
            call("orchestrator", "value", 0.0, 0, 0, cache_hit=True),
        ],
        "fallbacks": [
            {"role": "decider", "call": "decide", "reason": "named 'W9 far' twice, not a candidate; took W1"},
            {"role": "orchestrator", "call": "value", "reason": "invalid output after 1 repair turn: X"},
        ],
    },
    {
        "instr_id": "e2",
        "metrics": {"NE": 8.0, "SR": 0.0, "OSR": 0.0, "SPL": 0.0, "nDTW": 0.2},
        "seconds": 50.0,
        "error": None,
        "calls": [call("decider", "navgpt", 20.0, 1000, 30)],
        "fallbacks": [
            {
                "role": "decider",
                "call": "decide",
                "reason": 'named "when action is \'move" twice, not a candidate; took W3',
            }
        ],
    },
]
OFFLINE = [
    {
        "instr_id": i,
        "metrics": {"NE": ne, "SR": 0.0, "OSR": 1.0, "SPL": 0.0, "nDTW": 0.3},
        "seconds": 1.0,
        "error": None,
    }
    for i, ne in (("e1", 6.0), ("e2", 7.0), ("e3", 1.0))
]


def rows(lines: list[str]) -> dict[str, list[str]]:
    return {cells[0]: cells for cells in ([c.strip() for c in ln.strip("|").split("|")] for ln in lines[2:])}


def test_role_table_counts_server_calls_and_their_outcomes_and_keeps_cache_hits_apart():
    table = rows(report.role_table({"run": LOCAL}))
    navgpt = table["decider/navgpt"]
    # calls, prompt/completion tokens, median and p90 seconds
    assert navgpt[1:6] == ["3", "2850", "114", "20.0", "30.0"]
    # valid at once, after repair, fallen back; cut; method notes; the role's own fallbacks; cache hits
    assert navgpt[6:] == ["67 %", "33 %", "0 %", "1", "0", "2", "0"]
    value = table["orchestrator/value"]
    assert value[1:4] == ["1", "1000", "128"] and value[6:9] == ["0 %", "0 %", "100 %"]
    assert value[11:] == ["0", "1"]  # its fallback is the call's, not the content's; one cache hit
    assert table["**all**"][1] == "4" and "scanner/detect" not in table


def test_metrics_are_compared_on_the_same_episodes():
    table = report.metrics_table([("run", LOCAL, OFFLINE)])
    local, offline = (r.strip("|").split("|") for r in table[2:])
    assert [c.strip() for c in local[1:9]] == ["local", "2", "0", "6.00", "50.00", "50.00", "25.00", "40.00"]
    # e3 is not among the local episodes: the offline row averages e1 and e2 only
    assert [c.strip() for c in offline[1:5]] == ["offline", "2", "0", "6.50"]


def test_fallback_reasons_count_like_reasons_together():
    lines = report.fallback_reasons({"run": LOCAL})
    assert lines[0] == "- 2 × role decider/decide: named '…' twice, not a candidate; took W#"
    assert "- 1 × call orchestrator/value: invalid output after # repair turn: X" in lines
    assert "- 1 × role orchestrator/value: invalid output after # repair turn: X" in lines
    assert len(lines) == 3


def test_the_script_reads_run_folders(tmp_path, capsys, monkeypatch):
    for name, recs in (("local", LOCAL), ("offline", OFFLINE)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    monkeypatch.setattr(
        "sys.argv", ["report", "--local", str(tmp_path / "local"), "--offline", str(tmp_path / "offline")]
    )
    report.main()
    out = capsys.readouterr().out
    assert "| decider/navgpt | 3 |" in out and "| local | local | 2 | 0 | 6.00 |" in out
