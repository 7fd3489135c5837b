"""Random values that validate against a JSON schema, and the malformed replies a fake model sends.

What :mod:`profocus_graph.fake_server` answers with. :func:`random_value` draws an instance of a
JSON schema (the subset structured-output schemas use: ``type`` (also as a list), ``enum``, ``const``,
``anyOf``/``oneOf``/``allOf``, ``$ref`` into ``$defs``/``definitions``, object ``properties`` and
``required``, arrays with ``items``, ``prefixItems`` (tuples), ``minItems``/``maxItems``, strings with
``minLength``/``maxLength``, numbers with ``minimum``/``maximum`` and their exclusive forms, ``null``).
``pattern`` and ``format`` are not generated (a plain word is drawn). Unbounded numbers are drawn in
[0, 1] and unbounded integers in [0, 1000], so values and boxes look like what a model writes.

Two conveniences make a dry run walk like a real one: a string property whose name contains
``waypoint`` takes one of the ``W<n>`` labels of the prompt when it lists any (so decisions and values
name real candidates), and ``fixed`` values (``{"action": "move"}``) are used for every property of that
name whenever they validate.

:func:`malformed` turns a valid JSON text into a reply a client must repair (``repairable``: prose around
the object, a code fence, a trailing comma — each read back by ``parse_reply``) or cannot use
(``unusable``: prose with no JSON in it).
"""

from __future__ import annotations

import json
import math
import random
import re
from collections.abc import Mapping
from typing import Any, Literal

__all__ = ["random_value", "malformed", "labels_in", "WORDS", "Malformation"]

WORDS = (
    "door",
    "sofa",
    "table",
    "chair",
    "stairs",
    "window",
    "kitchen",
    "hallway",
    "bedroom",
    "lamp",
    "rug",
    "painting",
    "counter",
    "plant",
    "wooden",
    "white",
    "red",
    "open",
    "left",
    "ahead",
)
"""Words strings are made of (indoor nouns and attributes, so a semantic map reads like one)."""

_LISTED = re.compile(r"\b(W\d+) \(id ")
_LABEL = re.compile(r"\bW\d+\b")
Malformation = Literal["repairable", "unusable"]


def labels_in(text: str) -> list[str]:
    """The distinct ``W<n>`` waypoint labels of a prompt, in order of appearance — those listed as choices
    (``W3 (id …)``, how prompts list candidates) when there are any, so a decision names a real candidate."""
    listed = list(dict.fromkeys(_LISTED.findall(text)))
    return listed or list(dict.fromkeys(_LABEL.findall(text)))


class _Draw:
    """One draw of an instance: the root schema (for ``$ref``), the RNG and the hints."""

    def __init__(self, root: Mapping[str, Any], rng: random.Random, labels: list[str], fixed: Mapping[str, Any]):
        self.root, self.rng, self.labels, self.fixed = root, rng, labels, fixed

    def ref(self, ref: str) -> Mapping[str, Any]:
        if not ref.startswith("#/"):
            raise ValueError(f"only local $ref are supported, got {ref!r}")
        node: Any = self.root
        for part in ref[2:].split("/"):
            node = node[part.replace("~1", "/").replace("~0", "~")]
        return node

    def value(self, schema: Any, name: str | None = None, depth: int = 0) -> Any:
        if schema is True or schema is None or schema == {}:
            return self.word()
        if depth > 12:  # a recursive schema: stop where null or an empty container is allowed
            return None
        if "$ref" in schema:
            return self.value(
                {**self.ref(schema["$ref"]), **{k: v for k, v in schema.items() if k != "$ref"}}, name, depth + 1
            )
        if name is not None and name in self.fixed and _valid_const(schema, self.fixed[name]):
            return self.fixed[name]
        if "const" in schema:
            return schema["const"]
        if "enum" in schema:
            return self.rng.choice(list(schema["enum"]))
        for key in ("anyOf", "oneOf"):
            if key in schema:
                options = list(schema[key])
                if name is not None and name in self.fixed:  # a fixed value picks the branch it fits
                    fits = [
                        o for o in options if _valid_const(self.ref(o["$ref"]) if "$ref" in o else o, self.fixed[name])
                    ]
                    options = fits or options
                elif name is not None and "waypoint" in name.lower() and self.labels:  # name a label, not null
                    options = [o for o in options if o.get("type") != "null"] or options
                return self.value(self.rng.choice(options), name, depth + 1)
        if "allOf" in schema:
            merged: dict[str, Any] = {}
            for part in schema["allOf"]:
                part = self.ref(part["$ref"]) if "$ref" in part else part
                for k, v in part.items():
                    merged[k] = {**merged.get(k, {}), **v} if isinstance(v, dict) and k == "properties" else v
            return self.value(merged, name, depth + 1)
        kind = schema.get("type")
        if isinstance(kind, list):
            kind = self.rng.choice(kind)
        if kind is None:
            kind = "object" if "properties" in schema else "array" if "items" in schema else "string"
        return getattr(self, f"_{kind}")(schema, name, depth)

    # ............................................................ per type
    def _null(self, schema: Mapping[str, Any], name: str | None, depth: int) -> None:
        return None

    def _boolean(self, schema: Mapping[str, Any], name: str | None, depth: int) -> bool:
        return self.rng.random() < 0.5

    def _integer(self, schema: Mapping[str, Any], name: str | None, depth: int) -> int:
        lo, hi = _bounds(schema, 0, 1000)
        lo_i, hi_i = math.ceil(lo), math.floor(hi)
        if "exclusiveMinimum" in schema and lo_i == schema["exclusiveMinimum"]:
            lo_i += 1
        if "exclusiveMaximum" in schema and hi_i == schema["exclusiveMaximum"]:
            hi_i -= 1
        return self.rng.randint(lo_i, max(lo_i, hi_i))

    def _number(self, schema: Mapping[str, Any], name: str | None, depth: int) -> float:
        lo, hi = _bounds(schema, 0.0, 1.0)
        x = round(self.rng.uniform(lo, hi), 3)
        if "exclusiveMinimum" in schema and x <= schema["exclusiveMinimum"]:
            x = (lo + hi) / 2.0
        if "exclusiveMaximum" in schema and x >= schema["exclusiveMaximum"]:
            x = (lo + hi) / 2.0
        return x

    def _string(self, schema: Mapping[str, Any], name: str | None, depth: int) -> str:
        if name is not None and "waypoint" in name.lower() and self.labels:
            text = self.rng.choice(self.labels)
        else:
            text = " ".join(self.rng.choice(WORDS) for _ in range(self.rng.randint(1, 4)))
        lo, hi = int(schema.get("minLength", 0)), schema.get("maxLength")
        while len(text) < lo:
            text += " " + self.rng.choice(WORDS)
        return text[: int(hi)] if hi is not None else text

    def _array(self, schema: Mapping[str, Any], name: str | None, depth: int) -> list[Any]:
        prefix = list(schema.get("prefixItems") or [])
        lo = int(schema.get("minItems", 0))
        hi = int(schema.get("maxItems", max(lo, len(prefix)) + 3))
        items = schema.get("items", {} if not prefix else False)
        n = self.rng.randint(max(lo, 0), max(lo, hi))
        if items is False:
            n = min(n, len(prefix))
        n = max(n, min(lo, len(prefix))) if prefix else n
        item_name = name[:-1] if name and name.endswith("s") else name
        out = [self.value(prefix[i], item_name, depth + 1) for i in range(min(n, len(prefix)))]
        out += [self.value(items, item_name, depth + 1) for _ in range(n - len(out))]
        return out

    def _object(self, schema: Mapping[str, Any], name: str | None, depth: int) -> dict[str, Any]:
        props = schema.get("properties") or {}
        required = set(schema.get("required") or [])
        out = {}
        for key, sub in props.items():
            named = "waypoint" in key.lower() and bool(self.labels)  # a decision names one of the listed labels
            if key in required or key in self.fixed or named or self.rng.random() < 0.7:
                out[key] = self.value(sub, key, depth + 1)
        return out

    def word(self) -> str:
        return self.rng.choice(WORDS)


def _bounds(schema: Mapping[str, Any], lo: float, hi: float) -> tuple[float, float]:
    a = schema.get("minimum", schema.get("exclusiveMinimum"))
    b = schema.get("maximum", schema.get("exclusiveMaximum"))
    if a is not None and b is None:
        b = a + (hi - lo)
    if b is not None and a is None:
        a = b - (hi - lo)
    return (float(a), float(b)) if a is not None else (lo, hi)


def _valid_const(schema: Mapping[str, Any], value: Any) -> bool:
    """A cheap check that a fixed value fits where it is used (enum, const, type)."""
    if "enum" in schema:
        return value in schema["enum"]
    if "const" in schema:
        return value == schema["const"]
    types = {"string": str, "boolean": bool, "integer": int, "number": (int, float), "null": type(None)}
    kind = schema.get("type")
    if isinstance(kind, str) and kind in types:
        return isinstance(value, types[kind]) and not (kind in ("integer", "number") and isinstance(value, bool))
    return False


def random_value(
    schema: Mapping[str, Any],
    rng: random.Random,
    *,
    labels: list[str] | None = None,
    fixed: Mapping[str, Any] | None = None,
) -> Any:
    """A random instance of ``schema`` (see the module doc for the supported keywords and hints)."""
    return _Draw(schema, rng, list(labels or ()), dict(fixed or {})).value(schema)


def malformed(text: str, kind: Malformation, rng: random.Random) -> str:
    """A broken version of the JSON ``text``: ``repairable`` (the object survives a client's repairs)
    or ``unusable`` (no JSON at all)."""
    if kind == "unusable":
        return rng.choice(
            (
                "I'm sorry, but I can't help with that request.",
                "Let me think about the surroundings first and answer later.",
                "The answer depends on what is around the agent.",
            )
        )
    form = rng.choice(("prose", "fence", "trailing-comma"))
    if form == "prose":
        return f"Sure! Here is my answer:\n{text}\nI hope this helps."
    if form == "fence":
        return f"```json\n{text}\n```"
    data = json.loads(text)
    if isinstance(data, dict) and data:
        return text[:-1].rstrip() + ",}"
    return f"Answer: {text}"
