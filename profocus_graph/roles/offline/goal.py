"""The goal of an object-finding instruction (REVERIE style): the target object, its attributes, its room.

REVERIE instructions name a task on an object somewhere in the house rather than a route: *Go to
the bathroom on level 2 and clean the sink*, *Bring me the picture that is laying flat on the
dresser from the bedroom*. :func:`parse_goal` reads, without any dataset vocabulary:

* ``target`` — the noun phrase the task verb acts on (:data:`TASK_VERBS`: *clean*, *bring me*,
  *turn off*, *water* …): determiners, size and position words (*the rightmost*, *right-most*,
  *furthest*) dropped, colour and material words kept as attributes (two colours joined by *and*,
  *the grey and white box*, name none: the object is of no one colour; on REVERIE v2 train the 28
  instructions this changes went from 1 success to 7, none lost), and the phrase cut at the first
  preposition, relative word, adverb or verb (*the towel closest to the sink*, *the picture atop the
  dresser*, *the table completely*, *the toilet wait …* → ``towel``, ``picture``, ``table``,
  ``toilet``). Its ``head`` is the phrase's last word (singular), ``modifiers`` the words before it
  (*toilet paper* → head ``paper``, modifier ``toilet``). A possessive (*the sink's stopper*) or a
  part word (:data:`PART_WORDS`: *the castors on the chair*, *the top row of shoes*, *the water in
  the sink*, *the picture frame*, *the lid to the toilet*) makes the object it belongs to the
  ``whole`` — the object to look for when the part itself is not annotated; the whole is never a
  room nor a position word (*the top drawer of the dresser* → ``dresser``). A corner (*top*,
  *bottom*, *far* … then *left* / *right*: *the top left picture*) is a position, neither the object
  nor a turn. On REVERIE v2 train these three readings change 118 instructions: SR 22.0 → 28.0 %,
  9 won, 2 lost; 54 R2R train goals change and walk the same;
* ``references`` — the other objects the instruction names (*on the dresser*, *next to the toilet*):
  seeing them beside a candidate target makes it more likely the one meant;
* ``room`` — the canonical room the target is in (the last room the instruction names before or
  after the target, *the bedroom* in *bring me the picture … from the bedroom*);
* ``vertical`` — ``up``/``down`` when the instruction says *upstairs*, *downstairs*, *go up …*.

A verb of checking takes a clause rather than an object (*make sure that the light is on*, *check if
the toilet needs flushing*, *tell me what the thermostat reads*, :data:`_CHECKS`): its target is the
first object noun after it, past a quantity read off it (*the time on the wall clock* → ``clock``);
*make sure to stop …* is an order, not a check. *Turn*, *switch* and *cut* act on an object when
*on* / *off* follows the verb or the object (*turn the sink on*; *turn back, walk past the vase on
…* is a route). On REVERIE v2 train these readings and a few more task verbs (*activate*, *test*,
*reset*, *answer* …) change 300 of the 10,290 instructions: 126 read as routes become searches (SR
7.1 → 30.2 %), 170 searches get another target (24.1 → 30.0 %); in all 45 episodes won and 6 lost.
R2R annotators write *Locate the stairs. Travel …* as a route, so *locate* is not a task verb; 4 R2R
train instructions change their goal and walk the same, and no instruction of the bundled world
changes.

A task verb counts where a clause starts (first word, after *and*, *then*, *please* …); when no verb
does, one in the middle of a sentence counts if a determiner and a noun of the vocabulary follow it:
REVERIE annotators often write nothing between the room and the task (*… on the second floor clean
the picture closest to the door*, *… shoals picture Remove the chair …*), which was read as naming
the last noun (*door*, *table*). On REVERIE v2 train this changes 151 of the 10,290 instructions
(14 become searches): SR 18.5 → 23.2 %, 14 episodes won, 7 lost; 41 R2R train instructions change
their goal and walk the same but one, with the same success; no instruction of the bundled world
changes.

An instruction with no task verb (*Go to the lounge with the blue chair*) has no ``target``, unless
*there is / are* introduces an object (*… there is a picture on the countertop … Put it in the
living room*) or its last object noun of the hand-written vocabulary gives one (``fallback=True``
both). On REVERIE v2 train that reading, *bring me the …* mid-sentence and three more task verbs
(*select*, *choose*, *pickup*) change 81 instructions: SR 19.8 → 25.9 %, 10 won, 5 lost; 23 R2R
train goals change and walk the same; 91 bundled-world goals gain the colour or material of their
*there is a white chair*, and its 200 REVERIE-style train episodes walk the same.

:func:`name_match` says how well an annotation name (``office chair``, ``bath cabinet``,
``toilet paper``, ``bottle of soap``) is the target, in [0, 1] — see its docstring.

Measured on REVERIE v2 train (stable 1,000-episode samples, seeds 3 / 1 / 2), the annotated name of
the episode's target object matched the phrase read here (at least 0.5, the target or its whole) in
782 / 779 / 780 episodes before the position words, cuts, part words, verbs, spelling slips,
compounds and *of* names above, 805 / 812 / 809 after (the misses were read on seed 1; seeds 2 and 3
moved as much); the search's SR went 24.4 → 24.6, 23.5 → 24.0, 24.0 → 25.2 (23 episodes won, 4 lost),
R2R train: 5 of 3,000 routes change (1 won, 2 lost).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from profocus_graph.roles.offline.settings import DEFAULT, OfflineSettings
from profocus_graph.roles.offline.vocabulary import (
    COLOURS,
    MATERIALS,
    RELATED,
    find_nouns,
    is_room,
    tokens,
)

__all__ = [
    "Phrase",
    "Goal",
    "parse_goal",
    "name_match",
    "singular",
    "TASK_VERBS",
    "PART_WORDS",
]

TASK_VERBS: frozenset[str] = frozenset(
    """clean wipe dust bring get grab take pick fetch open close shut fix water empty remove
    move push pull adjust straighten fluff fold refold polish wash scrub flush lift put place
    check touch find admire spray disinfect replace arrange organize organise sit lie lay vacuum
    sweep mop use plug unplug hang rearrange tidy feed kick knock ring play sanitize sanitise
    inspect examine store throw collect carry shake flip rotate tighten fill refill clear
    relocate rinse dry tuck unlock lock lower raise roll sort switch turn blow make look
    restock dispose discard pour squeeze hug smell read count photograph reposition retrieve
    deliver return swap steady dim brighten repair unload load unpack pack unstack prop tilt
    lean flatten smooth spin cover uncover borrow slide replenish drain change gaze wipe level
    remake press scour rehang flick cut activate deactivate test paint reset answer unscrew
    screw destroy erase iron unclog break feel select choose pickup""".split()
)
"""Verbs that act on the target object (hand-written; *turn*, *switch* and *cut* count with on/off)."""

_PARTICLES = frozenset("up down on off out away back over in me us them it".split())
_DETERMINERS = frozenset(
    """the a an all some any that those these this my your its their our both each every one two
    three four five several few many other another same single only lone""".split()
)
_SIZE_WORDS = frozenset(
    """large small big little tiny huge long short tall round square wide narrow open closed
    double single nearest closest farthest furthest first second third fourth last middle left
    right upper lower main new old giant mini extra framed""".split()
)
_BOUNDARIES = frozenset(
    """of in on at by from near next beside behind between under underneath below above over to
    into onto with for that which who where located closest nearest furthest farthest sitting
    hanging lying laying placed situated standing resting and then so is are was were as along
    against inside outside across around opposite facing just directly right left up down off
    you it there here that's thats what if whether higher lower immediate immediately directly
    closer atop beneath upon within towards toward wait forward forwards backward backwards""".split()
)
PART_WORDS: frozenset[str] = frozenset(
    """row set pair pile stack top bottom side front back corner edge middle end piece handle
    knob castor leg seat surface lid stopper glass screen door drawer shelf arm base face content
    item dust bulb button faucet tap water roll frame""".split()
)
"""Nouns that name a part of another object (*the castors on the chair*): the whole is looked for too."""
_CORNERS = frozenset("top bottom far upper lower middle center centre back front".split())
"""Words that with *left* / *right* after them name a position (*the top left picture*, *the far
right sink*), neither the object nor a turn."""
_VERB_CUES = frozenset("and then please to kindly also now can could you i want need would like go".split())
_NON_OBJECTS = frozenset(
    "way path room floor level area spot place thing things stuff left right turn sharp step few branch look seat".split()
)
_LEADING = _BOUNDARIES & _SIZE_WORDS
"""Words that end a phrase after its noun (*the towel closest to …*) but may also start one (*the
furthest towel*, *the lower picture*, *the left sink*) — but *left* / *right* without *the* is a
turn (*take a right past …*, *make another right*)."""
_POSITION = re.compile(r"(?:right|left|middle|top|bottom|upper|lower|inner|outer|front|back|far|near)?-?most")
"""Position superlatives (*the rightmost cushion*, *the right-most towel*, *bottom most*): like size words, not part of the name."""
_VERTICAL_UP = re.compile(r"\b(upstairs|go(ing)? up|climb|ascend|walk up|head up|up the stairs|up one level)\b")
_FLOOR = re.compile(
    r"\b(?:level|floor|lvl) (?:\d|one|two|three|four)\b"
    r"|\b(?:1st|2nd|3rd|first|second|third|fourth|ground|top|bottom) (?:level|floor)\b"
)
_VERTICAL_DOWN = re.compile(r"\b(downstairs|go(ing)? down the stairs|descend|walk down the stairs|down one level)\b")


def singular(word: str) -> str:
    """A plain singular of an English noun (``toiletries`` → ``toiletry``, ``shelves`` → ``shelf``)."""
    w = word.lower().removesuffix("'s").removesuffix("'")
    if len(w) <= 3 or w.endswith(("ss", "us", "is")):
        return w
    if w.endswith("ies"):
        return w[:-3] + "y"
    if w.endswith("ves") and w not in ("stoves", "gloves"):
        return w[:-3] + "f"
    if w.endswith(("ches", "shes", "xes", "sses", "zes")):
        return w[:-2]
    if w.endswith("s") and w not in ("clothes", "scissors", "stairs", "pants", "shorts"):
        return w[:-1]
    return w


@dataclass(frozen=True, slots=True)
class Phrase:
    """An object phrase of the instruction."""

    text: str
    """As written, determiners dropped (``blue leather chair``)."""
    head: str
    """Its last noun, singular (``chair``)."""
    modifiers: tuple[str, ...] = ()
    """Singular words before the head that are not attributes (``office`` in *office chair*)."""
    colour: str | None = None
    material: str | None = None

    @property
    def category(self) -> str | None:
        """The vocabulary's canonical category of the phrase, when its head is a known noun."""
        return _head_category(" ".join((*self.modifiers, self.head)))

    @property
    def attributes(self) -> tuple[str, ...]:
        return tuple(a for a in (self.colour, self.material) if a)


@dataclass(frozen=True, slots=True)
class Goal:
    """What an object-finding instruction asks for (see module doc)."""

    target: Phrase | None = None
    whole: Phrase | None = None
    """The object the target is part of, when the target names a part (*castors on the chair*)."""
    references: tuple[Phrase, ...] = ()
    room: str | None = None
    vertical: str | None = None
    floor: bool = False
    """The instruction names a floor (*on level 2*, *the second floor*): it says where a goal is."""
    task: str | None = None
    """The task verb (``clean``), or None when the target is the fallback noun."""
    fallback: bool = False
    """No task verb was found; ``target`` is the instruction's last object noun."""

    @property
    def empty(self) -> bool:
        return self.target is None


@lru_cache(maxsize=4096)
def _head_category(name: str) -> str | None:
    """The canonical category of a name whose *last* word ends a vocabulary noun, else None.

    ``toilet paper`` gives None (the vocabulary knows *toilet*, but the name's head is *paper*),
    ``bath cabinet`` gives ``cabinet``.
    """
    words = [singular(w) for w in tokens(name)]
    if not words:
        return None
    found = find_nouns(words)
    if found and found[-1][1] == len(words):
        return found[-1][2]
    raw = tokens(name)
    found = find_nouns(raw)
    if found and found[-1][1] == len(raw):
        return found[-1][2]
    return None


def _phrase(words: list[str], start: int) -> tuple[Phrase | None, int]:
    """The noun phrase starting at ``words[start]`` and the index just after it (None if it starts
    with a boundary word: *look behind the door* names no object of *look*)."""
    i = start
    colour = material = None
    mixed = False
    kept: list[str] = []
    while i < len(words):
        w = words[i]
        nxt = words[i + 1] if i + 1 < len(words) else ""
        if w == "of" and not kept and i > start and words[i - 1] in _DETERMINERS:
            i += 1
            continue  # all of the shoes
        if w == "and" and not kept and (colour or material) and (nxt in COLOURS or nxt in MATERIALS):
            mixed = mixed or (colour is not None and nxt in COLOURS)
            i += 1
            continue  # the grey and white box: a box, of no one colour
        if w in _CORNERS and nxt in ("left", "right"):
            i += 1
            continue  # the top left picture: a position, not the object
        # the left sink, the top left picture; take a right
        turn = w in ("left", "right") and (i == 0 or (words[i - 1] != "the" and words[i - 1] not in _CORNERS))
        if (w in _BOUNDARIES and (kept or turn or (w not in _PARTICLES and w not in _LEADING))) or (
            kept and w in _PARTICLES
        ):
            break
        if w in ("light", "dark") and nxt in COLOURS:
            pass  # light blue
        elif w in COLOURS:
            colour = colour or COLOURS[w]
        elif w in MATERIALS:
            material = material or MATERIALS[w]
        elif w in _DETERMINERS or w in _SIZE_WORDS or _POSITION.fullmatch(w) or (w in _PARTICLES and not kept):
            pass
        elif ((w.endswith("ed") and len(w) > 4) or (w.endswith("ly") and len(w) > 6)) and _head_category(w) is None:
            if kept:
                break  # the hat mounted on …, the table completely
        elif re.fullmatch(r"[a-z][a-z'\-]*", w):
            kept.append(w)
        else:
            break
        i += 1
    if not kept:
        return None, i
    head = singular(kept[-1])
    mods = tuple(singular(w) for w in kept[:-1])
    colour = None if mixed else colour
    text = " ".join(x for x in (colour, material, *kept) if x)
    return Phrase(text=text, head=head, modifiers=mods, colour=colour, material=material), i


def _verb_position(words: list[str], k: int) -> bool:
    """``words[k]`` starts a clause: first word, or after *and*, *then*, *please*, *to* …"""
    return k == 0 or words[k - 1] in _VERB_CUES


_CHECKS = {
    "make": ("sure", "certain"),
    "check": ("if", "whether", "that", "to", "for", "on", "the"),
    "see": ("if", "whether"),
    "tell": ("me", "us"),
    "determine": ("if", "whether", "the", "what", "how"),
    "verify": ("if", "whether", "that", "the"),
    "ensure": ("that", "the"),
    "find": ("out",),
}
"""Verbs of checking that take a clause (*make sure that the light is on*, *check if the tap drips*,
*tell me what temperature the thermostat shows*): the object checked is the first object noun
after the verb."""


_CLAUSE_OPENERS = frozenset(
    """sure certain if whether that to see for on out me us there is are was were what which how many
    much any whats the a an make about""".split()
)


_QUANTITIES = frozenset(
    """time temperature leak noise sound dimension size colour color condition status setting brightness
    damage anything something everything item""".split()
)
"""What a check reads off a thing rather than the thing (*the time on the clock*, *anything on the shelf*)."""


def _names_thing(phrase: Phrase | None) -> bool:
    """A phrase that names an object: not a room, not a way or a place (:data:`_NON_OBJECTS`)."""
    return phrase is not None and phrase.head not in _NON_OBJECTS and not is_room(_head_category(phrase.head) or "")


def _checked_object(words: list[str], k: int) -> tuple[Phrase, int] | None:
    """The object of a checking verb at ``words[k]`` (see :data:`_CHECKS`) and the index after it:
    the first object noun of the vocabulary after it (past a quantity read off it, *the time on the
    wall clock*), else the phrase right after the verb's opening words if it is short (*the
    extractor is off*)."""
    follow = _CHECKS.get(words[k])
    if follow is None or k + 1 >= len(words) or words[k + 1] not in follow:
        return None
    i = k + 1
    while i < len(words) and words[i] in _CLAUSE_OPENERS:
        if words[i] == "to" and (i + 1 >= len(words) or words[i + 1] not in _CHECKS):
            return None  # *make sure to stop at the door*: an order, not a check
        i += 1
    for a, b, cat in find_nouns(words[i:]):
        head = singular(words[i + b - 1])
        if is_room(cat) or head in _NON_OBJECTS or head in _QUANTITIES:
            continue
        phrase, _ = _phrase(words[: i + b], i + a)
        return (phrase or Phrase(text=" ".join(words[i + a : i + b]), head=head)), i + b
    phrase, end = _phrase(words, i) if i < len(words) else (None, i)
    if not _names_thing(phrase) or phrase.head in _QUANTITIES or len(phrase.text.split()) > 2:
        return None
    return phrase, end


_OBJECT_OPENERS = frozenset("the a an that this those these all some".split())
"""Words that open an object phrase: a task verb in the middle of a sentence acts on one only then."""


def _task_target(words: list[str]) -> tuple[str | None, Phrase | None, int]:
    """The first task verb whose object phrase names a thing: (verb, phrase, index after it).

    A verb counts where a clause starts (:func:`_verb_position`); failing that anywhere, if an
    object phrase with a determiner follows it. REVERIE annotators often write no stop or *and*
    between a room and the task (*on the second floor clean the picture …*, *… shoals picture
    Remove the chair …*), and the instruction was otherwise read as naming its last noun."""
    found = _task_target_at(words, strict=True)
    return found if found[1] is not None else _task_target_at(words, strict=False)


def _task_target_at(words: list[str], *, strict: bool) -> tuple[str | None, Phrase | None, int]:
    for k, w in enumerate(words):
        if strict and w in _CHECKS and _verb_position(words, k):
            checked = _checked_object(words, k)
            if checked is not None:
                return w, checked[0], checked[1]
        if w not in TASK_VERBS or (strict and not _verb_position(words, k)):
            continue
        nxt = words[k + 1] if k + 1 < len(words) else ""
        if w in ("turn", "switch", "cut") and nxt not in ("on", "off"):
            # *turn the sink on*: the particle after the object
            if nxt not in _DETERMINERS:
                continue
            phrase, end = _phrase(words, k + 1)
            if _names_thing(phrase) and end < len(words) and words[end] in ("on", "off"):
                return w, phrase, end
            continue
        if (w in ("make", "find") and nxt in ("your", "my", "our", "sure", "certain", "way")) or nxt == "sure":
            continue
        start = (
            k + 2
            if w in ("look", "sit", "lie", "knock", "lean", "gaze") and nxt in ("at", "on", "in", "into", "down")
            else k + 1
        )
        opens = start + (start < len(words) and words[start] in ("me", "us"))  # bring me the …
        if not strict and (opens >= len(words) or words[opens] not in _OBJECT_OPENERS):
            continue
        phrase, end = _phrase(words, start)
        if not _names_thing(phrase) or (not strict and phrase.category is None):
            continue  # mid-sentence, only a noun of the vocabulary (*make a slight right* names none)
        return w, phrase, end
    return None, None, 0


def _introduced(words: list[str]) -> tuple[Phrase | None, int]:
    """The object *there is / are* introduces (*… there is a picture on the countertop … Put it in
    the living room*) and the index after it, for an instruction with no task verb."""
    for k in range(len(words) - 2):
        if words[k] == "there" and words[k + 1] in ("is", "are") and words[k + 2] in _DETERMINERS:
            phrase, end = _phrase(words, k + 2)
            if _names_thing(phrase) and phrase.category is not None:
                return phrase, end
    return None, 0


def _whole(words: list[str], target: Phrase, end: int) -> Phrase | None:
    """The object the target belongs to: a possessive (*the sink's stopper*), or for a part word the
    word before it (*toilet lid*, but not a corner: *top drawer*) or the phrase after *of / on / in /
    from / inside / to* (*the top drawer of the dresser*, *the lid to the toilet*), never a room."""
    poss = [w for w in target.text.split() if w.endswith("'s")]
    if poss:
        w = singular(poss[-1])
        return Phrase(text=w, head=w)
    if target.head not in PART_WORDS:
        return None
    mods = [m for m in target.modifiers if m not in _CORNERS]  # the top drawer of the dresser
    if mods:
        return Phrase(text=mods[-1], head=mods[-1], modifiers=tuple(mods[:-1]))
    if end < len(words) and words[end] in ("of", "on", "in", "from", "inside", "to"):
        whole, _ = _phrase(words, end + 1)
        if not _names_thing(whole) or (words[end] == "to" and whole.category is None):
            return None  # never a room; after *to* a known noun (*the lid to the toilet*, not *the door to go*)
        return whole
    return None


def _rooms(words: list[str]) -> list[tuple[int, str]]:
    return [(i, cat) for i, _j, cat in find_nouns(words) if is_room(cat)]


def _references(words: list[str], target: Phrase | None, whole: Phrase | None) -> tuple[Phrase, ...]:
    out: list[Phrase] = []
    skip = {p.head for p in (target, whole) if p is not None}
    for _i, _j, cat in find_nouns(words):
        if is_room(cat) or cat in skip or any(p.head == cat for p in out):
            continue
        out.append(Phrase(text=cat, head=cat))
    return tuple(out)


@lru_cache(maxsize=4096)
def parse_goal(text: str) -> Goal:
    """The goal of an object-finding instruction (see module doc). Pure and cached."""
    words = [w for w in tokens(text or "")]
    if not words:
        return Goal()
    low = " ".join(words)
    vertical = "up" if _VERTICAL_UP.search(low) else "down" if _VERTICAL_DOWN.search(low) else None
    verb, target, end = _task_target(words)
    fallback = False
    if target is None:
        target, end = _introduced(words)
        fallback = target is not None
    if target is None:
        nouns = [(i, j, c) for i, j, c in find_nouns(words) if not is_room(c)]
        if nouns:
            i, j, cat = nouns[-1]
            target = Phrase(text=" ".join(words[i:j]), head=singular(words[j - 1]))
            fallback, end = True, j
    whole = _whole(words, target, end) if target is not None else None
    rooms = _rooms(words)
    room = rooms[0][1] if rooms else None  # the room gone to first: later ones only qualify it
    return Goal(
        target=target,
        whole=whole,
        references=_references(words, target, whole),
        room=room,
        vertical=vertical,
        floor=bool(_FLOOR.search(low)),
        task=verb,
        fallback=fallback,
    )


def _joined(words) -> str:
    """A compound written as one word: ``("light", "switch")`` and ``light-switch`` both give ``lightswitch``."""
    return "".join(words).replace("-", "")


def _slips(a: str, b: str) -> int:
    """Typing slips between two words (insert, delete, substitute, swap two neighbours), capped at 3."""
    if abs(len(a) - len(b)) > 2:
        return 3
    prev2, prev = None, list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        cur = [i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ca != cb))
            if prev2 is not None and i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                cur[j] = min(cur[j], prev2[j - 2] + 1)
        prev2, prev = prev, cur
    return min(prev[-1], 3)


def _same_word(a: str, b: str) -> bool:
    """The same word, allowing one slip in a word of six letters or more and two in one of eight or more."""
    if a == b:
        return True
    n = min(len(a), len(b))
    if n < 6 or not (a.isalpha() and b.isalpha()):
        return False
    return _slips(a, b) <= (2 if n >= 8 else 1)


def _stems(name: str) -> list[str]:
    """The singular words of an annotation name, up to an *of* (``bottle of soap`` is a bottle)."""
    words = tokens(name)
    if "of" in words[1:]:
        words = words[: words.index("of", 1)]
    return [singular(w) for w in words]


def name_match(phrase: Phrase, name: str, settings: OfflineSettings = DEFAULT) -> float:
    """How well an annotated object called ``name`` is the object ``phrase`` names, in [0, 1].

    Same head word (singular forms; a word of six letters or more may differ by one typing slip, of
    eight or more by two — *celling* / ``ceiling``, *baracade* / ``barricade`` — and a compound
    matches however it is spaced — *lightswitch*, *light-switch* / ``light switch``): 1.0, or
    ``match_modifier_miss`` when the phrase's own modifiers all miss the name (*dining chair*
    against ``office chair``); an annotation name is read up to an *of* (``bottle of soap`` is a
    bottle); same canonical category in the
    vocabulary (*couch* / ``sofa``, *photo* / ``picture``): ``match_same_category``; a related
    category (:data:`~.vocabulary.RELATED`): ``match_related``; the phrase's head is only a modifier
    of the name (*toilet* against ``toilet paper``): 0.
    """
    s = settings
    stems = _stems(name)
    if not stems:
        return 0.0
    if _same_word(stems[-1], phrase.head) or _joined(stems) == _joined((*phrase.modifiers, phrase.head)):
        if phrase.modifiers and not set(phrase.modifiers) & set(stems[:-1]) and len(stems) > 1:
            return s.match_modifier_miss
        return 1.0
    mine = phrase.category
    theirs = _head_category(name)
    if mine is None or theirs is None:
        return 0.0
    if mine == theirs:
        return s.match_same_category
    if theirs in RELATED.get(mine, ()):
        return s.match_related
    return 0.0
