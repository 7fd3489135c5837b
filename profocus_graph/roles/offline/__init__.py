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
``perceiver``       :class:`OfflinePerceiver`      eq. 5: colour from the crop's pixels
``describe``        :class:`OfflineDescriber`      w/o PP: passive panorama description
``decider``         :class:`OfflineDecider`        eq. 13 over the BD-MCTS top-k
``all_candidates_   the same decider               w/o BD-MCTS: over every discovered waypoint
decider``
``navgpt_decider``  ``OfflineDecider("navgpt")``   adjacent candidates, values of its own
``mapgpt_decider``  ``OfflineDecider("mapgpt")``   every node seen, semantic values
==================  ============================  ===============================================
"""

from __future__ import annotations

from langchain_core.runnables import Runnable

from profocus_graph.roles.offline.decider import OfflineDecider
from profocus_graph.roles.offline.instructions import parse_instruction
from profocus_graph.roles.offline.orchestrator import OfflineQuery, OfflineSufficiency, OfflineValue
from profocus_graph.roles.offline.perceiver import DESCRIBE_MAX_PIXELS, OfflineDescriber, OfflinePerceiver
from profocus_graph.roles.offline.scanner import OfflineScanner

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


def offline_roles(
    *,
    captions: bool = True,
    describe_max_pixels: int = DESCRIBE_MAX_PIXELS,
    margin: float = 0.05,
    overrun: float = 1.5,
    promising: float = 0.0,
    revisit: float = 0.3,
    length_prior: float | None = 5.0,
    length_shrink: float = 0.4,
) -> dict[str, Runnable]:
    """Every offline role, by the key the graph looks it up with.

    ``captions``: the scanner also reports caption nouns in text worlds. ``describe_max_pixels``:
    the passive describer's pixel budget. ``margin``, ``overrun``, ``promising``, ``revisit``: the
    decider's tie-break margin, allowed overrun in moves past the instruction's expected length,
    value below which a candidate is not worth going on for, and penalty for a visited waypoint
    (see :mod:`.decider`).
    """
    if describe_max_pixels < 1:
        raise ValueError(f"offline_roles: describe_max_pixels must be ≥ 1, got {describe_max_pixels}")
    dec = dict(
        margin=margin,
        overrun=overrun,
        promising=promising,
        revisit=revisit,
        length_prior=length_prior,
        length_shrink=length_shrink,
    )
    return {
        "scanner": OfflineScanner(captions=captions),
        "query": OfflineQuery(),
        "sufficiency": OfflineSufficiency(),
        "value": OfflineValue(),
        "perceiver": OfflinePerceiver(),
        "describe": OfflineDescriber(max_pixels=describe_max_pixels),
        "decider": OfflineDecider(style="profocus", **dec),
        "all_candidates_decider": OfflineDecider(style="profocus", **dec),
        "navgpt_decider": OfflineDecider(style="navgpt", **dec),
        "mapgpt_decider": OfflineDecider(style="mapgpt", **dec),
    }
