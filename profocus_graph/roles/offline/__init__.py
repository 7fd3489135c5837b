"""Deterministic offline implementations of every ProFocus role.

They take and return exactly the role contracts (:mod:`profocus_graph.contracts`), call no
network, and see nothing but their inputs — never an episode's goal or reference path. They are the
embedded default, honest baselines, and the reference LLM runs are judged against.

==================  ============================  ===============================================
key                 class                          call
==================  ============================  ===============================================
``scanner``         :class:`OfflineScanner`        F_scan (eq. 1): categories and boxes
``query``           :class:`OfflineQuery`          eq. 4: one visual query + focus region, or none
``sufficiency``     :class:`OfflineSufficiency`    eq. 6
``value``           :class:`OfflineValue`          eq. 7: V_sem of every new waypoint
``perceiver``       :class:`OfflinePerceiver`      eq. 5: colour from the crop's pixels; object queries
                                                   from the annotations (text worlds)
``describe``        :class:`OfflineDescriber`      w/o PP: passive panorama description
``decider``         :class:`OfflineDecider`        eq. 13 over the BD-MCTS top-k
``all_candidates_   the same decider               w/o BD-MCTS: over every discovered waypoint
decider``
``navgpt_decider``  ``OfflineDecider("navgpt")``   adjacent candidates, values of its own
``mapgpt_decider``  ``OfflineDecider("mapgpt")``   every node seen, semantic values
==================  ============================  ===============================================

Every knob they have is a field of one frozen settings object, :class:`OfflineSettings`
(:mod:`.settings`); the modules hold the logic: :mod:`.instructions` (route clauses),
:mod:`.goal` (the target of an object search), :mod:`.grounding` (matches, rooms, progress),
:mod:`.situation` (the reading every role shares), :mod:`.semantic_value` and :mod:`.search`
(the value of a direction), :mod:`.decider` (stop, then rank).
"""

from __future__ import annotations

from typing import Any

from langchain_core.runnables import Runnable

from profocus_graph.roles.offline.decider import OfflineDecider
from profocus_graph.roles.offline.goal import parse_goal
from profocus_graph.roles.offline.instructions import parse_instruction
from profocus_graph.roles.offline.orchestrator import OfflineQuery, OfflineSufficiency, OfflineValue
from profocus_graph.roles.offline.perceiver import OfflineDescriber, OfflinePerceiver
from profocus_graph.roles.offline.scanner import OfflineScanner
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings

__all__ = [
    "OfflineScanner",
    "OfflineQuery",
    "OfflineSufficiency",
    "OfflineValue",
    "OfflinePerceiver",
    "OfflineDescriber",
    "OfflineDecider",
    "offline_roles",
    "parse_instruction",
    "parse_goal",
    "OfflineSettings",
    "DEFAULT",
    "ROLE_KEYS",
]

ROLE_KEYS = (
    "scanner",
    "query",
    "sufficiency",
    "value",
    "perceiver",
    "describe",
    "decider",
    "all_candidates_decider",
    "navgpt_decider",
    "mapgpt_decider",
)


def offline_roles(settings: OfflineSettings | None = None, **changes: Any) -> dict[str, Runnable]:
    """Every offline role, by the key the graph looks it up with, all reading one settings object.

    ``settings`` defaults to :data:`~.settings.DEFAULT` (tuned on the training splits); ``changes``
    override its fields by name (``offline_roles(margin=0.1)``); an unknown name or a bad value
    raises ``ValueError``.
    """
    s = (settings or DEFAULT).with_(**changes) if changes else (settings or DEFAULT)
    return {
        "scanner": OfflineScanner(settings=s),
        "query": OfflineQuery(settings=s),
        "sufficiency": OfflineSufficiency(settings=s),
        "value": OfflineValue(settings=s),
        "perceiver": OfflinePerceiver(settings=s),
        "describe": OfflineDescriber(settings=s),
        "decider": OfflineDecider(style="profocus", settings=s),
        "all_candidates_decider": OfflineDecider(style="profocus", settings=s),
        "navgpt_decider": OfflineDecider(style="navgpt", settings=s),
        "mapgpt_decider": OfflineDecider(style="mapgpt", settings=s),
    }
