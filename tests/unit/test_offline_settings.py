"""The offline roles' knobs: one frozen, documented settings object that every role reads."""

from __future__ import annotations

import ast
import dataclasses
import inspect
from pathlib import Path

import pytest

import profocus_graph.roles.offline as offline
from profocus_graph.contracts import DecideInput, DecisionCandidate, StepSummary
from profocus_graph.roles.offline import DEFAULT, OfflineSettings, offline_roles
from profocus_graph.roles.offline.decider import decide, rank_candidates, should_stop
from profocus_graph.roles.offline.situation import situation

PACKAGE = Path(offline.__file__).parent


def test_settings_are_frozen_hashable_and_changed_by_name():
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULT.margin = 1.0  # type: ignore[misc]
    assert hash(DEFAULT) == hash(OfflineSettings())
    changed = DEFAULT.with_(margin=0.2)
    assert changed.margin == 0.2 and DEFAULT.margin != 0.2
    with pytest.raises(ValueError, match="unknown OfflineSettings field"):
        DEFAULT.with_(no_such_knob=1)
    with pytest.raises(ValueError, match="margin"):
        OfflineSettings(margin=-1.0)


def test_every_field_is_documented_where_it_is_declared():
    tree = ast.parse((PACKAGE / "settings.py").read_text())
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "OfflineSettings")
    body = cls.body
    undocumented = []
    for i, node in enumerate(body):
        if isinstance(node, ast.AnnAssign):
            nxt = body[i + 1] if i + 1 < len(body) else None
            doc = isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str)
            if not doc:
                undocumented.append(node.target.id)
    assert not undocumented
    assert len([n for n in body if isinstance(n, ast.AnnAssign)]) == len(dataclasses.fields(OfflineSettings))


def test_offline_roles_share_one_settings_object():
    s = DEFAULT.with_(overrun=3.0)
    roles = offline_roles(s)
    assert all(r.settings is s for r in roles.values())
    assert offline_roles(overrun=3.0)["decider"].settings == s
    with pytest.raises(ValueError):
        offline_roles(describe_max_pixels=0)


def test_no_role_module_hides_a_tuning_number_in_a_signature():
    # knobs live in OfflineSettings; functions take a settings object, not loose numeric defaults
    for path in sorted(PACKAGE.glob("*.py")):
        if path.name in ("settings.py", "colour.py"):
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                defaults = [*node.args.defaults, *(d for d in node.args.kw_defaults if d is not None)]
                numbers = [d.value for d in defaults if isinstance(d, ast.Constant) and isinstance(d.value, float)]
                assert not numbers, f"{path.name}:{node.name} has numeric defaults {numbers}"


def test_decision_is_should_stop_then_rank_candidates():
    inp = DecideInput(
        instruction="Walk forward and stop at the sofa.",
        trajectory_caption="",
        current_context="",
        candidates=(
            DecisionCandidate(waypoint="a", label="W1", heading=0.0, distance=2.0),
            DecisionCandidate(waypoint="b", label="W2", heading=170.0, distance=2.0),
        ),
        step=1,
        trajectory=(StepSummary(step=0, waypoint="s", label="W0", turn=0.0),),
    )
    sit = situation(inp.instruction, inp.objects, inp.answers, inp.trajectory, inp.step)
    ranked = rank_candidates(inp, sit)
    assert [c.label for _, c in ranked] == ["W1", "W2"] and ranked[0][0] > ranked[1][0]
    assert should_stop(inp, sit, ranked) is None
    assert decide(inp).waypoint == "W1"
    assert len(inspect.signature(decide).parameters) <= 3
