"""Instruction parsing for the offline roles: R2R-style text → ordered clauses with landmarks.

An instruction is cut into sentences (``.``, ``!``, ``?``, ``;``), each sentence at commas and at
``then`` / ``and`` / ``before`` / ``after`` when a navigation verb follows, giving ordered
:class:`Clause` s. Each clause carries:

* ``direction`` — the turn it asks for (``left``, ``right``, ``slight left``, ``slight right``,
  ``straight``, ``around``) from cues such as *turn left*, *make a right*, *bear left*, *go
  straight*, *turn around*; a landmark's side (*the door on your left*) counts as a weaker cue
  (``side``);
* ``vertical`` — ``up`` / ``down`` for stairs (*go up the stairs*, *downstairs*); *down the hall*
  is not vertical;
* ``landmarks`` — nouns of the hand-written vocabulary (:mod:`.vocabulary`) with the colour and
  material words right before them (*the blue wooden chair*), an ordinal (*the second door*) and
  the room words that qualify them (*the bathroom door*);
* ``relation`` — how the landmark is used: ``past`` (walk past it: do not stop there),
  ``exit`` (leave the room), ``enter`` (into / through), ``towards``, ``at`` (stop at / next to);
* ``stop`` — the clause ends the route (*stop*, *wait*, *you are done*); a stop clause followed
  by clauses that move is a waypoint instead (``stop`` false: two routes joined, as in R4R);
* ``budget`` — the number of moves the clause is expected to take (see :func:`clause_budget`).

:attr:`ParsedInstruction.stop_target` is the landmark the route ends at: the stop clause's own
landmark, else the last landmark before it that is not passed.

An instruction may open by saying which way the agent faces (*Facing the sink, go left*, *With the
windows on your left, walk …*, *With your back to the bed, …*, *Stand so the patio is behind you
and …*): that opening is not a clause but an :class:`Anchor`, the frame in which the first clauses'
*left*, *right* and *forward* are meant (``facing_frame``; 295 of R2R train's 14,039 instructions
open so). A first clause that walks *away from* a landmark (*Walk away from the bookshelf and …*; 112
more) keeps its clause and gives the same frame, the landmark behind; a landmark walked away from
is never one to go to.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from functools import lru_cache

from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.vocabulary import COLOURS, MATERIALS, ORDINALS, find_nouns, is_room, tokens

__all__ = [
    "Landmark",
    "Clause",
    "Anchor",
    "ParsedInstruction",
    "parse_instruction",
    "clause_budget",
    "DIRECTION_HEADINGS",
]

DIRECTION_HEADINGS: dict[str, float] = {
    "straight": 0.0,
    "slight left": -45.0,
    "slight right": 45.0,
    "left": -90.0,
    "right": 90.0,
    "around": 180.0,
}
"""The heading (degrees relative) each direction cue points at."""

_VERBS = {
    "walk",
    "go",
    "head",
    "turn",
    "take",
    "make",
    "enter",
    "exit",
    "leave",
    "continue",
    "proceed",
    "stop",
    "wait",
    "move",
    "pass",
    "cross",
    "climb",
    "follow",
    "keep",
    "veer",
    "bear",
    "stand",
    "descend",
    "ascend",
    "stay",
    "travel",
    "step",
    "come",
    "get",
    "use",
    "halt",
    "reach",
    "approach",
    "circle",
    "navigate",
    "face",
}
_STOP_WORDS = ("stop", "wait", "halt", "stand", "stay", "you are done", "you're done", "you will be done", "end ")
_MOTION = {
    "walk",
    "go",
    "head",
    "enter",
    "exit",
    "leave",
    "continue",
    "proceed",
    "move",
    "pass",
    "cross",
    "climb",
    "follow",
    "keep",
    "travel",
    "step",
    "come",
    "get",
    "reach",
    "approach",
    "descend",
    "ascend",
    "navigate",
}
_MODIFIERS = frozenset(
    """the a an your large small big little open closed long round tall short dark light double
    other next nearest far same two""".split()
)
"""Words that may stand between a landmark noun and its colour / material / ordinal."""
_SPLIT = re.compile(r"[.!?;]+")
_SUBSPLIT = re.compile(r",|\b(?:and then|then|and|once|when)\b(?=\s+(?:you\s+)?(\w+))")


@dataclass(frozen=True, slots=True)
class Landmark:
    """A thing the instruction names."""

    category: str
    """Canonical category (``sofa`` for *couch*)."""
    text: str
    """The phrase as written, modifiers included (``blue wooden chair``)."""
    room: bool = False
    """A room (``kitchen``) rather than an object."""
    colour: str | None = None
    material: str | None = None
    qualifiers: tuple[str, ...] = ()
    """Room words qualifying an object (``bathroom`` in *the bathroom door*)."""
    ordinal: int | None = None
    side: str | None = None
    """``left`` / ``right`` when the text places it (*on your left*)."""
    passed: bool = False
    """Named after *past* / *pass* (walked by, not gone to)."""

    @property
    def attributes(self) -> tuple[str, ...]:
        return tuple(a for a in (self.colour, self.material) if a)


@dataclass(frozen=True, slots=True)
class Clause:
    index: int
    text: str
    direction: str | None = None
    """Turn cue: a key of :data:`DIRECTION_HEADINGS`, or None."""
    side: str | None = None
    """Weaker cue: the side a landmark is on (``left``/``right``)."""
    vertical: str | None = None
    landmarks: tuple[Landmark, ...] = ()
    relation: str | None = None
    stop: bool = False
    motion: bool = False
    """The clause has a motion verb (walk, go, enter …), not only a turn or a stop."""
    budget: float = 0.0

    @property
    def targets(self) -> tuple[Landmark, ...]:
        """Landmarks the clause moves to (not those it only passes)."""
        return tuple(lm for lm in self.landmarks if not lm.passed)

    @property
    def left_room(self) -> Landmark | None:
        """The room an *exit* clause leaves: its first room (*leave the kitchen for the hallway*,
        *walk out of the office into the bathroom*); the rooms after it are where it goes."""
        if self.relation != "exit":
            return None
        return next((lm for lm in self.landmarks if lm.room), None)


@dataclass(frozen=True, slots=True)
class Anchor:
    """The way the agent faces when the instruction begins, told by a landmark."""

    landmark: Landmark
    forward: float
    """Where *forward* is, in degrees from the landmark's heading: 0 facing it, 180 with it behind
    (*your back to the bed*), +90 with it on the left, −90 on the right."""


@dataclass(frozen=True, slots=True)
class ParsedInstruction:
    text: str
    clauses: tuple[Clause, ...] = field(default=())
    anchor: Anchor | None = None
    """The opening's frame (*Facing the sink, …*), when there is one (see module doc)."""

    @property
    def empty(self) -> bool:
        return not self.clauses

    @property
    def stop_target(self) -> Landmark | None:
        """The landmark the route ends at, or None (see module doc)."""
        if not self.clauses:
            return None
        last = self.clauses[-1]
        if last.stop and last.targets:
            return last.targets[-1]
        for c in reversed(self.clauses):
            if c.relation == "exit":
                continue
            if c.targets:
                objects = [lm for lm in c.targets if not lm.room]
                return (objects or list(c.targets))[-1]
        return None

    @property
    def expected_moves(self) -> float:
        return sum(c.budget for c in self.clauses)

    @property
    def landmarks(self) -> tuple[Landmark, ...]:
        return tuple(lm for c in self.clauses for lm in c.landmarks)

    @property
    def turn_cues(self) -> int:
        """Clauses that turn (left, right, around, slight) or take stairs: how much route the text gives."""
        return sum(1 for c in self.clauses if (c.direction and c.direction != "straight") or c.vertical)


def _split(text: str) -> list[str]:
    out = []
    for sentence in _SPLIT.split(text.lower()):
        start = 0
        parts = []
        for m in _SUBSPLIT.finditer(sentence):
            nxt = m.group(1)
            if m.group(0) == "," or (nxt and nxt in _VERBS):
                parts.append(sentence[start : m.start()])
                start = m.end()
        parts.append(sentence[start:])
        out.extend(p.strip(" ,") for p in parts if tokens(p))
    return out


def _direction(s: str) -> tuple[str | None, str | None]:
    """(turn cue, side cue) of a clause text."""
    if re.search(r"\b(turn(ing)? around|turn back|u-?turn|180|reverse direction|opposite direction)\b", s):
        return "around", None
    slight = re.search(r"\b(slight(ly)?|bear|veer|angle|diagonal(ly)?|half)\b", s)
    m = re.search(
        r"\b(turn(ing)?|make|take|go|head|walk|veer|bear|hang|swing|curve|continue|move|bank)\b[\w\s]{0,12}?\b(left|right)\b",
        s,
    )
    if m is None:
        m = re.search(r"\b(to|towards|toward) (the|your) (left|right)\b", s)
    if m is not None:
        side = m.group(m.lastindex)
        # "… on your left" after a landmark names the landmark's side, not a turn
        if not re.search(r"\bon (the|your) " + side, s[m.start() : m.end() + 1]) or re.search(
            r"\b(turn|make|take|veer|bear)\b", s
        ):
            return (f"slight {side}" if slight else side), None
    side = re.search(r"\b(on|to|at) (the|your) (left|right)\b", s) or re.search(r"\b(left|right)[- ]hand\b", s)
    side_cue = side.group(side.lastindex) if side else None
    if re.search(r"\b(straight|forward|ahead|continue|keep going|proceed)\b", s):
        return "straight", side_cue
    return None, side_cue


def _vertical(s: str) -> str | None:
    if re.search(
        r"\b(up|climb|ascend)\b[\w\s]{0,20}\b(stairs?|steps|staircase|stairway|stairwell|flight)\b|\bupstairs\b", s
    ):
        return "up"
    if re.search(
        r"\b(down|descend)\b[\w\s]{0,20}\b(stairs?|steps|staircase|stairway|stairwell|flight)\b|\bdownstairs\b", s
    ):
        return "down"
    return None


def _relation(s: str, stop: bool) -> str | None:
    if re.search(r"\b(past|pass|passing|by-?pass)\b", s):
        return "past"
    if re.search(r"\b(exit|leave|leaving|exiting) (the|this|that|your|out)\b|\bout of\b|^(exit|leave)\b", s):
        return "exit"
    if stop:
        return "at"
    if re.search(r"\b(into|enter|entering|through|inside|in to|onto|out to)\b", s):
        return "enter"
    if re.search(r"\b(until|reach|at the|next to|beside|in front of|near)\b", s):
        return "at"
    if re.search(r"\b(toward|towards|to the|to a|for the|down the|along)\b", s):
        return "towards"
    return None


def _landmarks(words: list[str], side: str | None) -> tuple[Landmark, ...]:
    out = []
    found = find_nouns(words)
    consumed_rooms: set[int] = set()
    for n, (_i, j, cat) in enumerate(found):
        # a room word directly before an object qualifies it ("bathroom door")
        if is_room(cat) and n + 1 < len(found) and found[n + 1][0] == j and not is_room(found[n + 1][2]):
            consumed_rooms.add(n)
    for n, (i, j, cat) in enumerate(found):
        if n in consumed_rooms:
            continue
        colour = material = None
        ordinal = None
        k = i - 1
        qualifiers = []
        if n - 1 in consumed_rooms:
            qualifiers.append(found[n - 1][2])
            k = found[n - 1][0] - 1
        while k >= 0 and i - k <= 4:
            w = words[k]
            if w in COLOURS and colour is None:
                colour = COLOURS[w]
            elif w in MATERIALS and material is None:
                material = MATERIALS[w]
            elif w in ORDINALS and ordinal is None:
                ordinal = ORDINALS[w]
            elif w in _MODIFIERS:
                pass
            else:
                break
            k -= 1
        if k >= 1 and words[k - 1 : k + 1] == ["away", "from"]:
            continue  # walked away from, not to: it places the agent (see _anchor)
        start = k + 1
        while start < i and words[start] in ("the", "a", "an", "your"):
            start += 1
        text = " ".join(words[start:j])
        before = words[(found[n - 1][1] if n > 0 else 0) : i]
        passed = any(w in ("past", "pass", "passing", "passed") for w in before)
        after = " ".join(words[j : j + 4])
        lm_side = None
        m = re.match(r"(on|to) (the|your) (left|right)", after)
        if m:
            lm_side = m.group(3)
        out.append(Landmark(cat, text, is_room(cat), colour, material, tuple(qualifiers), ordinal, lm_side, passed))
    return tuple(out)


def clause_budget(clause: Clause, settings: OfflineSettings = DEFAULT) -> float:
    """Moves a clause is expected to take (the ``budget_*`` settings, tuned on the training splits).

    A stop clause without motion takes none; a turn-only clause ``budget_turn`` (its turn applies
    to the next move), a clause with neither ``budget_idle``; a motion clause ``budget_motion``,
    *walk past* ``budget_past`` (one passes a landmark while moving on), plus ``budget_length`` for
    a hallway or a *down / along* the length of something, plus ``budget_stairs`` for stairs; a
    motion clause that also stops half a move less, at most ``budget_stop_cap``.
    """
    s = settings
    if clause.stop and not clause.motion:
        return 0.0
    if not clause.motion:
        return s.budget_turn if clause.direction or clause.vertical else s.budget_idle
    b = s.budget_past if clause.relation == "past" else s.budget_motion
    cats = {lm.category for lm in clause.landmarks}
    if "hallway" in cats or re.search(r"\b(down|along|length of|end of)\b", clause.text):
        b += s.budget_length
    if clause.vertical or "stairs" in cats:
        b += s.budget_stairs
    if clause.stop:
        b = min(b - 0.5, s.budget_stop_cap)
    return b


_FACING = re.compile(
    r"^\s*(?:(?:while|when|by|start(?:ing)?|stand(?:ing)?|turn(?:ing)?(?: around)?(?: to| and)?)\s+)*(?:facing|face)\s+(?:towards?\s+)?"
)
_WITH = re.compile(r"^\s*(?:(?:stand|standing)\s+)?with\s+")
_SO = re.compile(
    r"^\s*(?:stand|turn(?:\s+around)?|position yourself|orient yourself)\s+so\s+(?:that\s+)?(?P<np>.+?)\s+(?:is|are)\s+"
    r"(?:directly\s+)?(?:(?P<behind>behind you|at your back)|(?:on|to)\s+your\s+(?P<side>left|right))[\s,]*(?:and\s+|then\s+)?"
)
_ON_SIDE = re.compile(r"^(?P<np>.+?)\s+(?:on|to|at)\s+(?:your|the)\s+(?P<side>left|right)\b")
_BEHIND = re.compile(r"^(?:your\s+back\s+(?:to|towards?|against)\s+(?P<np>.+)|(?P<np2>.+?)\s+behind\s+you\b)")
_NP_END = re.compile(r",|\b(?:and|then|so|while|until|with)\b")
_AWAY = re.compile(r"\baway from\s+(?P<np>.+)$")


def _phrase_words(text: str) -> list[str]:
    """The words of a noun phrase up to the first comma, conjunction or navigation verb."""
    cut = _NP_END.search(text)
    words = tokens(text[: cut.start()] if cut else text)
    for i, w in enumerate(words):
        if w in _VERBS and i > 0:
            return words[:i]
    return words


def _anchor(text: str) -> tuple[Anchor | None, str]:
    """The opening's :class:`Anchor` and the text left after it (the whole text when there is none)."""
    low = text.lower()
    so = _SO.match(low)
    if so:
        # "stand so the patio is behind you and walk …"
        found = _landmarks(tokens(so.group("np")), None)
        if not found:
            return None, text
        forward = 180.0 if so.group("behind") else 90.0 if so.group("side") == "left" else -90.0
        return Anchor(found[0], forward), low[so.end() :]
    m = _FACING.match(low)
    away = _AWAY.search(re.split(r"[.,;!?]", low, maxsplit=1)[0])
    if not m and not _WITH.match(low) and away:
        # "walk away from the bookshelf": the first clause stays, the bookshelf is behind
        found = _landmarks(_phrase_words(away.group("np")), None)
        return (Anchor(found[0], 180.0), text) if found else (None, text)
    if m:
        rest = low[m.end() :]
        words, forward = _phrase_words(rest), 0.0
    else:
        m = _WITH.match(low)
        if not m:
            return None, text
        rest = low[m.end() :]
        clause = rest[: _NP_END.search(rest).start()] if _NP_END.search(rest) else rest
        side, behind = _ON_SIDE.match(clause), _BEHIND.match(clause)
        if behind:
            words, forward = tokens(behind.group("np") or behind.group("np2")), 180.0
        elif side:
            words, forward = tokens(side.group("np")), 90.0 if side.group("side") == "left" else -90.0
        else:
            return None, text
    found = _landmarks(words, None)
    if not found:
        return None, text
    # the rest of the text starts after the phrase that placed the landmark
    tail = rest
    for w in words:
        k = tail.find(w)
        tail = tail[k + len(w) :] if k >= 0 else tail
    tail = re.sub(r"^\s*(?:(?:on|to|at)\s+(?:your|the)\s+(?:left|right)|behind\s+you)?[\s,]*", "", tail)
    # a second landmark placing the agent (*… behind you and a wall to your right*) is part of it
    more = re.match(r"^and\s+([^,]*?\s+(?:(?:on|to|at)\s+(?:your|the)\s+(?:left|right)|behind\s+you))\b[\s,]*", tail)
    if more and not set(tokens(more.group(1))) & _VERBS:
        tail = tail[more.end() :]
    tail = re.sub(r"^(?:and\s+|then\s+)", "", tail)
    return Anchor(found[0], forward), tail


@lru_cache(maxsize=4096)
def parse_instruction(text: str, settings: OfflineSettings = DEFAULT) -> ParsedInstruction:
    """Parse an instruction into ordered clauses (see module doc); ``settings`` give the budgets. Pure and cached."""
    clauses = []
    anchor, body = _anchor(text or "") if settings.facing_frame else (None, text or "")
    for idx, part in enumerate(_split(body)):
        words = tokens(part)
        s = " ".join(words)
        stop = any(re.search(r"\b" + w.strip() + r"\b", s) for w in _STOP_WORDS)
        motion = bool(set(words) & _MOTION) or bool(re.search(r"\b(into|through|out of|down|up|past|towards?)\b", s))
        direction, side = _direction(s)
        vertical = _vertical(s)
        relation = _relation(s, stop)
        c = Clause(
            index=idx,
            text=s,
            direction=direction,
            side=side,
            vertical=vertical,
            landmarks=_landmarks(words, side),
            relation=relation,
            stop=stop,
            motion=motion,
        )
        clauses.append(replace(c, budget=clause_budget(c, settings)))
    return ParsedInstruction(text=text, clauses=tuple(_waypoint_stops(clauses, settings)), anchor=anchor)


def _waypoint_stops(clauses: list[Clause], settings: OfflineSettings) -> list[Clause]:
    """A stop clause with moving clauses after it is a waypoint of the route, not its end.

    Two routes told one after the other (R4R joins R2R instructions end to start: *… stop at the
    door. Turn left and walk …*), or a pause mid-route (*wait at the top of the stairs, then turn
    right*): the stop is where the next part begins. Kept as a stop, a stop clause that does not
    move takes no moves and the route's progress would stay in it for good.
    """
    last_move = max((c.index for c in clauses if c.budget > 0), default=-1)  # a moving stop clause too
    out = []
    for c in clauses:
        if c.stop and c.index < last_move:
            c = replace(c, stop=False)
            c = replace(c, budget=clause_budget(c, settings))
        out.append(c)
    return out
