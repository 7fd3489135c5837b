"""evals/target_names.py: its table of target names and misses, on hand-made episodes (no data read)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from profocus_graph.datasets.episode import Episode

SCRIPT = Path(__file__).resolve().parents[2] / "evals" / "target_names.py"
spec = importlib.util.spec_from_file_location("target_names", SCRIPT)
names = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = names  # its dataclass looks its module up there
spec.loader.exec_module(names)


def _ep(i: int, instruction: str, name: str | None) -> Episode:
    return Episode(
        instr_id=f"{i}_0",
        dataset="reverie",
        scan="s",
        path_id=str(i),
        instruction=instruction,
        path=("a", "b"),
        heading=0.0,
        object_name=name,
    )


EPISODES = [
    _ep(1, "Go to the bathroom and clean the sink", "sink"),
    _ep(2, "Go to the bathroom and turn on the water in the sink", "sink"),  # its whole matches
    _ep(3, "Go to the living room and bring me the book on the day bed", "pillow"),
    _ep(4, "Go to the den and bring me the book on the sofa", "pillow"),
    _ep(5, "Walk down the hall and make a sharp left.", "lamp"),  # no target read
    _ep(6, "Go to the kitchen and wipe the counter", None),  # no named target: skipped
    _ep(7, "Go to the office and dust the lamp", "vase"),
]


def test_each_episode_with_a_named_target_gets_a_row_and_its_match():
    table = names.rows(EPISODES)
    assert [r.instr_id for r in table] == ["1_0", "2_0", "3_0", "4_0", "5_0", "7_0"]
    by = {r.instr_id: r for r in table}
    assert by["1_0"].match == 1.0 and by["2_0"].match == 1.0
    assert by["3_0"].match == 0.0 and by["3_0"].phrase == "book"
    assert by["5_0"].phrase == names.NO_TARGET and by["5_0"].match == 0.0


def test_misses_are_counted_by_phrase_and_name_commonest_first_with_their_first_instruction():
    out = names.misses(names.rows(EPISODES), 0.5)
    assert [(k, n) for k, n, _ in out] == [
        (("book", "pillow"), 2),
        (("<no target>", "lamp"), 1),
        (("lamp", "vase"), 1),
    ]
    assert out[0][2].startswith("Go to the living room")
    assert names.misses(names.rows(EPISODES), 0.0) == []  # every match is at least 0


def test_a_held_out_split_is_refused_before_any_data_is_read(capsys):
    with pytest.raises(SystemExit) as e:
        names.main(["--split", "val_unseen", "--data", "/nonexistent"])
    assert e.value.code == 2 and "held out" in capsys.readouterr().err
