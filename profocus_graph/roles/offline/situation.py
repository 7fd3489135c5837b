"""Where the agent stands in its instruction: the one reading every offline role shares.

:func:`situation` parses the instruction (route clauses, :mod:`.instructions`, and the goal of an
object search, :mod:`.goal`), gathers the current evidence (the map's objects with the perception
answers merged in, and the room — the role input's ``room`` when the environment knows it) and
finds the current clause (:func:`~.grounding.track_progress`). The orchestrator, the value call and
the decider all build it from their contract inputs, so they agree on where the agent is.

**Search or route.** An instruction is an *object search* (REVERIE style: *go to the bathroom and
clean the sink*) when it names an object to find (:func:`~.goal.parse_goal`), gives at most
``search_max_cues`` turn cues, and has either at most ``search_max_clauses`` clauses with a task
verb acting on the object, or a single clause naming a room (*go to the lounge with the blue
chair*), or at most ``search_max_clauses`` clauses that name a floor and never say stop (*go to the
bathroom on level 2 and climb on top of the toilet*); otherwise it is a *route* (R2R style) to follow
clause by clause. (On 1,000 training instructions of each: 99 % of REVERIE's are searches and 1 %
of R2R's.)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from profocus_graph.contracts import QueryAnswer, StepSummary, ViewObject
from profocus_graph.roles.offline.goal import Goal, parse_goal
from profocus_graph.roles.offline.grounding import Evidence, Progress, evidence_of, track_progress
from profocus_graph.roles.offline.instructions import ParsedInstruction, parse_instruction
from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings

__all__ = ["Situation", "situation", "current_room"]


@dataclass(frozen=True, slots=True)
class Situation:
    """The instruction, the evidence and the progress at one step (see module doc)."""

    parsed: ParsedInstruction
    goal: Goal
    evidence: Evidence
    progress: Progress
    step: int
    search: bool
    """An object search rather than a route."""
    answered: tuple[ViewObject, ...]
    """Objects the perception answers of this step reported (what proactive perception confirmed)."""
    asked: bool
    """Perception answered at least one query this step."""
    settings: OfflineSettings = DEFAULT


def current_room(room: str | None, trajectory: Sequence[StepSummary], step: int) -> str | None:
    """The room the environment says the agent is in now: the input's, else this step's summary's."""
    if room:
        return room
    return next((s.room for s in trajectory if s.step == step and s.room), None)


def situation(
    instruction: str,
    objects: Sequence[ViewObject],
    answers: Sequence[QueryAnswer],
    trajectory: Sequence[StepSummary],
    step: int,
    *,
    room: str | None = None,
    settings: OfflineSettings = DEFAULT,
) -> Situation:
    """Parse the instruction, gather the current evidence and find the current clause."""
    parsed = parse_instruction(instruction, settings)
    goal = parse_goal(instruction)
    ev = evidence_of(objects, answers, current_room(room, trajectory, step), settings)
    n = len(parsed.clauses)
    short = (goal.task is not None and n <= settings.search_max_clauses) or (n == 1 and goal.room is not None)
    # a floor named in a short instruction that never says stop: where a goal is, not a route
    floor = goal.floor and n <= settings.search_max_clauses and not any(c.stop for c in parsed.clauses)
    short = short or floor
    search = not goal.empty and short and parsed.turn_cues <= settings.search_max_cues
    return Situation(
        parsed=parsed,
        goal=goal,
        evidence=ev,
        progress=track_progress(parsed, trajectory, step, ev, settings),
        step=step,
        search=search,
        answered=tuple(o for a in answers for o in a.objects),
        asked=bool(answers),
        settings=settings,
    )
