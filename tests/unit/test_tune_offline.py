"""evals/tune_offline.py: its rows, its grids and its refusal to tune on a held-out split (no data read)."""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

import pytest

from profocus_graph.roles.offline import DEFAULT

SCRIPT = Path(__file__).resolve().parents[2] / "evals" / "tune_offline.py"
spec = importlib.util.spec_from_file_location("tune_offline", SCRIPT)
tune = importlib.util.module_from_spec(spec)
spec.loader.exec_module(tune)


def test_each_sweep_row_changes_one_knob_from_the_defaults_and_the_first_row_is_the_defaults():
    for dataset in tune.SWEEPS:
        rows = tune.sweep_rows(dataset)
        assert rows[0] == ("defaults", DEFAULT, "")
        for label, settings, _ in rows[1:]:
            name, value = label.split("=")
            changed = [f for f in type(DEFAULT).__dataclass_fields__ if getattr(settings, f) != getattr(DEFAULT, f)]
            assert changed == [name], label
            assert str(getattr(settings, name)) == value


def test_every_swept_knob_is_a_settings_field_and_its_default_is_among_the_values_tried():
    for dataset, sweeps in tune.SWEEPS.items():
        for name, values in sweeps:
            assert getattr(DEFAULT, name) in values, f"{dataset}: {name}'s default is not in the sweep"


def test_a_grid_crosses_the_values_of_every_swept_knob():
    grid = tune._grid(DEFAULT, [("overrun", [1.0, 2.0]), ("stale", [0.05, 0.25])])
    assert [label for label, _ in grid] == [
        "overrun=1.0, stale=0.05",
        "overrun=1.0, stale=0.25",
        "overrun=2.0, stale=0.05",
        "overrun=2.0, stale=0.25",
    ]
    assert (grid[-1][1].overrun, grid[-1][1].stale) == (2.0, 0.25)


def test_command_line_values_are_typed_and_unknown_fields_are_refused():
    assert tune._value("3") == 3 and tune._value("0.5") == 0.5 and tune._value("None") is None
    assert tune._value("true") is True
    assert tune._pair("overrun=2") == ("overrun", "2")
    with pytest.raises(SystemExit, match="OfflineSettings field"):
        tune._pair("no_such_knob=1")


@pytest.mark.parametrize("split", ["val_seen", "val_unseen", "val", "test"])
def test_a_held_out_split_is_refused_for_tuning(split):
    with pytest.raises(argparse.ArgumentTypeError, match="held out"):
        tune._training_split(split)
    assert tune._training_split("train") == "train"
