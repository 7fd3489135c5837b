"""The offline roles' words: indoor object and room nouns, colours, materials, direction cues.

Written by hand for this package (no dataset was read to build it), so the offline roles behave the
same on any benchmark. Every noun maps to a *canonical category* (``couch`` → ``sofa``); matching
compares canonical categories, and :data:`RELATED` lets a near-synonym count for less (an
``armchair`` is a weak match for a ``chair``).
"""

from __future__ import annotations

import re
from functools import lru_cache

__all__ = [
    "OBJECTS",
    "ROOMS",
    "COLOURS",
    "MATERIALS",
    "RELATED",
    "ROOM_OBJECTS",
    "NEXT_ROOMS",
    "ORDINALS",
    "canonical",
    "is_room",
    "find_nouns",
    "tokens",
]

# surface form → canonical category
OBJECTS: dict[str, str] = {
    **{
        w: w
        for w in (
            "chair",
            "armchair",
            "stool",
            "sofa",
            "table",
            "desk",
            "bed",
            "lamp",
            "vase",
            "cabinet",
            "wardrobe",
            "bookshelf",
            "mirror",
            "painting",
            "rug",
            "plant",
            "window",
            "door",
            "stairs",
            "railing",
            "fireplace",
            "sink",
            "toilet",
            "bathtub",
            "shower",
            "counter",
            "island",
            "refrigerator",
            "stove",
            "oven",
            "microwave",
            "dishwasher",
            "towel",
            "curtain",
            "pillow",
            "bench",
            "piano",
            "fan",
            "chandelier",
            "light",
            "column",
            "statue",
            "clock",
            "basket",
            "tv",
            "dresser",
            "nightstand",
            "ottoman",
            "shelf",
            "closet",
            "sculpture",
            "washer",
            "dryer",
            "pool",
            "bar",
            "fountain",
            "banister",
            "blinds",
            "drawer",
            "cushion",
            "candle",
            "computer",
            "monitor",
            "printer",
            "speaker",
            "radiator",
            "heater",
            "trash can",
            "elevator",
            "arch",
        )
    },
    "armchairs": "armchair",
    "chairs": "chair",
    "stools": "stool",
    "couch": "sofa",
    "couches": "sofa",
    "sofas": "sofa",
    "loveseat": "sofa",
    "tables": "table",
    "coffee table": "table",
    "dining table": "table",
    "end table": "table",
    "side table": "table",
    "desks": "desk",
    "beds": "bed",
    "lamps": "lamp",
    "floor lamp": "lamp",
    "vases": "vase",
    "cabinets": "cabinet",
    "cupboard": "cabinet",
    "cupboards": "cabinet",
    "wardrobes": "wardrobe",
    "bookcase": "bookshelf",
    "bookshelves": "bookshelf",
    "book shelf": "bookshelf",
    "mirrors": "mirror",
    "paintings": "painting",
    "picture": "painting",
    "pictures": "painting",
    "portrait": "painting",
    "poster": "painting",
    "artwork": "painting",
    "photo": "painting",
    "carpet": "rug",
    "rugs": "rug",
    "mat": "rug",
    "plants": "plant",
    "potted plant": "plant",
    "flowers": "plant",
    "tree": "plant",
    "windows": "window",
    "doors": "door",
    "doorway": "door",
    "doorways": "door",
    "entrance": "door",
    "archway": "arch",
    "staircase": "stairs",
    "stair": "stairs",
    "steps": "stairs",
    "stairway": "stairs",
    "stairwell": "stairs",
    "railings": "railing",
    "banisters": "banister",
    "handrail": "railing",
    "sinks": "sink",
    "toilets": "toilet",
    "tub": "bathtub",
    "bath tub": "bathtub",
    "showers": "shower",
    "countertop": "counter",
    "counters": "counter",
    "kitchen island": "island",
    "fridge": "refrigerator",
    "refrigerators": "refrigerator",
    "oven range": "stove",
    "towels": "towel",
    "curtains": "curtain",
    "drapes": "curtain",
    "pillows": "pillow",
    "benches": "bench",
    "ceiling fan": "fan",
    "lights": "light",
    "pillar": "column",
    "pillars": "column",
    "columns": "column",
    "statues": "statue",
    "television": "tv",
    "tv stand": "tv",
    "dressers": "dresser",
    "night stand": "nightstand",
    "bedside table": "nightstand",
    "shelves": "shelf",
    "closets": "closet",
    "trash bin": "trash can",
    "garbage can": "trash can",
    "bin": "trash can",
    "wastebasket": "trash can",
    "trashcan": "trash can",
    "glass door": "door",
    "sliding door": "door",
    "french doors": "door",
    "double doors": "door",
    "gate": "door",
    "elevators": "elevator",
    "lift": "elevator",
    "washing machine": "washer",
    "washbasin": "sink",
    "wash basin": "sink",
    "basin": "sink",
}

ROOMS: dict[str, str] = {
    **{
        w: w
        for w in (
            "bedroom",
            "bathroom",
            "kitchen",
            "living room",
            "dining room",
            "office",
            "hallway",
            "lobby",
            "foyer",
            "laundry room",
            "garage",
            "patio",
            "balcony",
            "porch",
            "deck",
            "lounge",
            "family room",
            "study",
            "library",
            "gym",
            "landing",
            "basement",
            "nursery",
            "pantry",
            "terrace",
            "garden",
            "yard",
            "den",
            "entryway",
            "spa",
            "closet room",
            "media room",
            "game room",
            "theater",
            "bar room",
            "attic",
            "sauna",
            "workshop",
            "courtyard",
            "conference room",
            "corridor",
        )
    },
    "bedrooms": "bedroom",
    "master bedroom": "bedroom",
    "guest room": "bedroom",
    "bathrooms": "bathroom",
    "restroom": "bathroom",
    "washroom": "bathroom",
    "toilet room": "bathroom",
    "powder room": "bathroom",
    "kitchens": "kitchen",
    "living area": "living room",
    "sitting room": "living room",
    "lounge area": "lounge",
    "dining area": "dining room",
    "hall": "hallway",
    "halls": "hallway",
    "hallways": "hallway",
    "corridors": "hallway",
    "passage": "hallway",
    "passageway": "hallway",
    "entry": "entryway",
    "entrance hall": "foyer",
    "laundry": "laundry room",
    "utility room": "laundry room",
    "offices": "office",
    "studio": "office",
    "outside": "patio",
    "outdoors": "patio",
    "terrace area": "terrace",
    "backyard": "yard",
    "balconies": "balcony",
    "tv room": "family room",
    "exercise room": "gym",
    "workout room": "gym",
    "walk-in closet": "closet room",
    "game area": "game room",
}
ROOMS["corridor"] = "hallway"

COLOURS: dict[str, str] = {
    **{
        w: w
        for w in (
            "red",
            "blue",
            "green",
            "yellow",
            "white",
            "black",
            "brown",
            "grey",
            "orange",
            "purple",
            "pink",
            "beige",
            "gold",
            "silver",
            "tan",
            "cream",
            "maroon",
            "teal",
            "turquoise",
        )
    },
    "gray": "grey",
    "golden": "gold",
    "violet": "purple",
    "navy": "blue",
    "dark": "dark",
    "light": "light",
}
COLOURS.pop("dark")
COLOURS.pop("light")

MATERIALS: dict[str, str] = {
    **{
        w: w
        for w in (
            "wooden",
            "metal",
            "fabric",
            "plastic",
            "glass",
            "leather",
            "ceramic",
            "marble",
            "stone",
            "brick",
            "tile",
            "tiled",
            "concrete",
            "wicker",
            "velvet",
            "steel",
            "iron",
            "granite",
            "porcelain",
        )
    },
    "wood": "wooden",
    "metallic": "metal",
    "cloth": "fabric",
    "upholstered": "fabric",
    "steel": "metal",
    "iron": "metal",
    "chrome": "metal",
    "brass": "metal",
    "porcelain": "ceramic",
    "tiled": "tile",
}

RELATED: dict[str, tuple[str, ...]] = {
    "chair": ("armchair", "stool", "sofa"),
    "armchair": ("chair", "sofa"),
    "sofa": ("armchair", "chair"),
    "table": ("desk", "counter", "island", "nightstand"),
    "desk": ("table",),
    "cabinet": ("dresser", "wardrobe", "shelf", "drawer", "nightstand", "closet"),
    "dresser": ("cabinet", "nightstand", "drawer"),
    "wardrobe": ("closet", "cabinet"),
    "closet": ("wardrobe", "closet room"),
    "counter": ("island", "table", "bar"),
    "island": ("counter",),
    "stairs": ("railing", "banister", "landing"),
    "railing": ("stairs", "banister"),
    "banister": ("stairs", "railing"),
    "door": ("arch",),
    "arch": ("door",),
    "painting": ("mirror",),
    "lamp": ("light", "chandelier"),
    "light": ("lamp", "chandelier"),
    "chandelier": ("light", "lamp"),
    "bathtub": ("shower",),
    "shower": ("bathtub",),
    "tv": ("monitor",),
    "shelf": ("bookshelf", "cabinet"),
    "bookshelf": ("shelf",),
    "nightstand": ("table", "dresser"),
    "hallway": ("corridor", "landing", "foyer", "lobby"),
    "foyer": ("entryway", "lobby", "hallway"),
    "entryway": ("foyer", "lobby"),
    "lobby": ("foyer", "hallway"),
    "living room": ("family room", "lounge"),
    "family room": ("living room", "lounge"),
    "lounge": ("living room", "family room"),
    "patio": ("balcony", "porch", "deck", "terrace", "yard"),
    "balcony": ("patio", "deck", "terrace"),
    "porch": ("patio", "deck"),
    "deck": ("patio", "balcony", "porch"),
    "landing": ("stairs", "hallway"),
    "pillow": ("cushion",),
    "cushion": ("pillow",),
}

ROOM_OBJECTS: dict[str, tuple[str, ...]] = {
    "toilet": ("bathroom",),
    "bathtub": ("bathroom",),
    "shower": ("bathroom",),
    "towel": ("bathroom",),
    "sink": ("bathroom", "kitchen"),
    "mirror": ("bathroom", "bedroom"),
    "bed": ("bedroom",),
    "nightstand": ("bedroom",),
    "dresser": ("bedroom",),
    "wardrobe": ("bedroom", "closet room"),
    "pillow": ("bedroom", "living room"),
    "refrigerator": ("kitchen",),
    "stove": ("kitchen",),
    "oven": ("kitchen",),
    "microwave": ("kitchen",),
    "dishwasher": ("kitchen",),
    "island": ("kitchen",),
    "counter": ("kitchen", "bathroom"),
    "washer": ("laundry room",),
    "dryer": ("laundry room",),
    "desk": ("office",),
    "computer": ("office",),
    "monitor": ("office",),
    "printer": ("office",),
    "sofa": ("living room", "family room", "lounge"),
    "tv": ("living room", "family room", "bedroom"),
    "fireplace": ("living room", "family room", "lounge"),
    "piano": ("living room", "lounge"),
    "stairs": ("hallway", "landing"),
    "railing": ("hallway", "landing", "balcony"),
    "pool": ("patio",),
    "bookshelf": ("library", "office"),
}
"""Rooms an object category is typical of (hand-written), for telling a room from its furniture."""

NEXT_ROOMS: dict[str, tuple[str, ...]] = {
    "bathroom": ("bedroom", "hallway"),
    "bedroom": ("hallway", "landing", "bathroom", "closet room"),
    "closet room": ("bedroom",),
    "nursery": ("hallway", "bedroom"),
    "laundry room": ("kitchen", "hallway", "garage"),
    "office": ("hallway", "library"),
    "study": ("hallway", "library"),
    "kitchen": ("dining room", "living room", "family room", "pantry"),
    "pantry": ("kitchen",),
    "dining room": ("kitchen", "living room"),
    "living room": ("dining room", "kitchen", "entryway", "foyer"),
    "family room": ("kitchen", "dining room"),
    "lounge": ("dining room", "kitchen", "bar room"),
    "entryway": ("living room", "hallway", "foyer"),
    "foyer": ("living room", "hallway", "entryway"),
    "balcony": ("bedroom", "living room"),
    "patio": ("living room", "family room", "kitchen"),
    "porch": ("entryway", "living room"),
    "deck": ("living room", "family room", "kitchen"),
    "sauna": ("spa", "bathroom"),
    "spa": ("bathroom", "sauna"),
}
"""Rooms a room is usually entered from (hand-written: a bathroom off a bedroom or a hall, a
dining room next to the kitchen), for searching towards a room no caption names yet."""

ORDINALS = {"first": 1, "second": 2, "third": 3, "fourth": 4, "fifth": 5, "last": -1}

_ALL: dict[str, str] = {**OBJECTS, **ROOMS}
_ROOM_CATEGORIES = frozenset(ROOMS.values())
_MAX_WORDS = max(len(k.split()) for k in _ALL)


def tokens(text: str) -> list[str]:
    """Lower-case word tokens (letters, digits, apostrophes, hyphens)."""
    return re.findall(r"[a-z0-9][a-z0-9'\-]*", text.lower().replace("#", " ").replace("_", " "))


def is_room(category: str) -> bool:
    return category in _ROOM_CATEGORIES


def find_nouns(words: list[str]) -> list[tuple[int, int, str]]:
    """Non-overlapping ``(start, end, canonical)`` noun matches in a token list, longest first, left to right."""
    out: list[tuple[int, int, str]] = []
    i = 0
    while i < len(words):
        for n in range(min(_MAX_WORDS, len(words) - i), 0, -1):
            phrase = " ".join(words[i : i + n])
            cat = _ALL.get(phrase)
            if cat is not None:
                out.append((i, i + n, cat))
                i += n
                break
        else:
            i += 1
    return out


@lru_cache(maxsize=4096)
def canonical(label: str) -> str | None:
    """The canonical category of a detector label (``bath cabinet`` → ``cabinet``), or None if unknown.

    The head noun of an English compound is its last word, so the last match wins; a room word that
    only qualifies an object (``kitchen counter``) therefore gives the object.
    """
    words = tokens(label)
    found = find_nouns(words)
    if not found:
        return None
    objects = [f for f in found if not is_room(f[2])]
    return (objects or found)[-1][2]
