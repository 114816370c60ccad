"""VLM answer text → typed answers: what is stated is read, what is left out takes a default.

Accepted forms, tried in this order:

1. **JSON**: a bare object, one inside a ```json code fence, or the first object embedded in
   prose. Keys may be the schema names (``switch_type`` ...), the authors' keys
   (``"button type"``, ``"button position (wrt. other button!)"`` ...) or plain names
   (``"Number of rockers"``); values are normalised like free text.
2. **Key-value lines** (``**Switch type:** push button`` ..., or ``. Key: value`` sentences on
   one line), two or more recognised fields; a field given twice with different values is refused.
3. **The authors' comma format**: four comma-separated fields in their prompt's order,
   ``push button switch, double, buttons side-by-side, top/bot push``.
4. **Free natural language**: every phrase that names a value is collected (negated mentions such
   as "not a toggle" are ignored; after a correction — "actually", "wait, no", "on closer
   inspection", "in fact" — only what follows counts); a field must end up with one value.

A field the answer leaves out takes a default and is recorded in ``SwitchAffordance.assumed``:
``switch_type`` → ``push_button`` (only when the answer describes buttons: a count or a layout);
``button_count`` → from the layout (grid 4, row or column 2, "several" 2, otherwise 1);
``arrangement`` of several buttons → ``stacked`` for left/right symbols, ``grid`` for four,
otherwise ``side_by_side``; ``symbol_hint`` → ``none`` (press the centre). Refused with
:class:`~spotlight.errors.VLMResponseError` (the message names the field and quotes the answer):
answers that name no switch (or say they cannot tell and give no layout), and answers that
contradict themselves (two types, counts, layouts or press directions; several buttons with a
"single" layout; a value outside the vocabulary).

An answer longer than :data:`MAX_ANSWER_CHARS` (65,536 characters) is refused before any parsing;
below it both parsers take time linear in the answer's length (bounded windows only, no
regular expression backtracks over unbounded runs, no scan is repeated per match;
``benchmarks/reliability.py`` measures it).
"""

from __future__ import annotations

import bisect
import json
import logging
import re
import reprlib
from collections.abc import Callable, Iterator
from typing import Any

from pydantic import ValidationError

from spotlight.affordance import _vocab as vocab
from spotlight.affordance._answers import StateChange, SwitchAffordance
from spotlight.errors import InvalidInputError, VLMResponseError

__all__ = ["MAX_ANSWER_CHARS", "fenced_blocks", "parse_affordance", "parse_state_change"]

logger = logging.getLogger(__name__)

#: The longest answer (in characters) the parsers read; a longer one is refused before parsing
#: with a :class:`~spotlight.errors.VLMResponseError`. Answers to the prompts here are well under
#: 2,000 characters; 64 Ki leaves room for verbose models while bounding the parse (about 0.1 s
#: for adversarial text of that length, see ``benchmarks/reliability.py``).
MAX_ANSWER_CHARS = 65_536

_MAX_JSON_STARTS = 64
_MAX_KEY_CHARS = 256  # longer keys are never one of the recognised names
_EXCERPT = 300
_TAG_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")
_brief = reprlib.Repr()
_brief.maxstring = _brief.maxother = 80

_FIELDS = ("switch_type", "button_count", "arrangement", "symbol_hint")
_KEY_ALIASES: dict[str, str] = {}
for _field, _names in {
    "switch_type": [
        "switch type",
        "type",
        "button type",
        "kind",
        "switch kind",
        "switch",
        "category",
        "class",
        "interaction type",
        "switch category",
    ],
    "button_count": [
        "button count",
        "count",
        "buttons",
        "number of buttons",
        "num buttons",
        "n buttons",
        "button number",
        "gangs",
        "gang",
        "gang count",
        "number of gangs",
        "button quantity",
    ],
    "arrangement": [
        "arrangement",
        "button position",
        "button position wrt other button",
        "button position wrt. other button",
        "position",
        "layout",
        "button arrangement",
        "button layout",
        "button stacking",
        "stacking",
        "orientation",
        "button orientation",
        "configuration",
    ],
    "symbol_hint": [
        "symbol hint",
        "symbols",
        "symbol",
        "interaction inference from symbols",
        "symbol interaction",
        "interaction from symbols",
        "hint",
        "symbol hints",
        "press hint",
        "markings",
        "symbol inference",
    ],
}.items():
    for _n in _names:
        _KEY_ALIASES[_n] = _field
_STATE_KEYS = {
    "change",
    "state change",
    "state",
    "verdict",
    "answer",
    "lamp state change",
    "lamp change",
    "result",
    "lamp state",
}

_VALUE_ALIASES: dict[str, dict[str, Any]] = {
    "switch_type": {
        "push button": "push_button",
        "push button switch": "push_button",
        "push": "push_button",
        "button": "push_button",
        "pushbutton": "push_button",
        "rocker": "rocker",
        "rocker switch": "rocker",
        "rotary": "rotary",
        "rotating": "rotary",
        "rotating switch": "rotary",
        "rotate": "rotary",
        "turn": "rotary",
        "turn button": "rotary",
        "turn knob": "rotary",
        "knob": "rotary",
        "dial": "rotary",
        "toggle": "toggle",
        "toggle switch": "toggle",
        "lever": "toggle",
        "not a switch": "not_a_switch",
        "none": "not_a_switch",
        "no switch": "not_a_switch",
        "other": "not_a_switch",
        "not switch": "not_a_switch",
        "something else": "not_a_switch",
    },
    "arrangement": {
        "single": "single",
        "side by side": "side_by_side",
        "buttons side by side": "side_by_side",
        "horizontal": "side_by_side",
        "horizontally": "side_by_side",
        "row": "side_by_side",
        "stacked": "stacked",
        "buttons stacked vertically": "stacked",
        "stacked vertically": "stacked",
        "vertical": "stacked",
        "vertically": "stacked",
        "column": "stacked",
        "up and down": "stacked",
        "top and bottom": "stacked",
        "one above the other": "stacked",
        "left and right": "side_by_side",
        "next to each other": "side_by_side",
        "grid": "grid",
        "2x2": "grid",
        "2 x 2": "grid",
        "none": None,
        "n/a": None,
        "na": None,
    },
    "symbol_hint": {
        "top/bot push": "top_bottom",
        "top/bottom push": "top_bottom",
        "top bottom": "top_bottom",
        "top/bottom": "top_bottom",
        "top/bot": "top_bottom",
        "up/down": "top_bottom",
        "vertical": "top_bottom",
        "left/right push": "left_right",
        "left right": "left_right",
        "left/right": "left_right",
        "horizontal": "left_right",
        "center push": "center",
        "centre push": "center",
        "center": "center",
        "centre": "center",
        "middle": "center",
        "no symbols present": "none",
        "no symbols": "none",
        "none": "none",
        "no": "none",
        "n/a": "none",
        "na": "none",
        "no symbol": "none",
    },
    "change": {
        "off to on": "off_to_on",
        "on to off": "on_to_off",
        "no change": "no_change",
        "none": "no_change",
        "unchanged": "no_change",
        "uncertain": "uncertain",
        "unknown": "uncertain",
        "turned on": "off_to_on",
        "turned off": "on_to_off",
        "on": "off_to_on",
        "off": "on_to_off",
        "1": "off_to_on",
        "2": "on_to_off",
        "3": "no_change",
    },
}


def _fail(message: str, raw: str) -> VLMResponseError:
    excerpt = raw if len(raw) <= _EXCERPT else raw[:_EXCERPT] + "…"
    return VLMResponseError(f"{message}; answer was: {excerpt!r}", raw=raw)


def _check_text(text: Any) -> str:
    if not isinstance(text, str):
        raise InvalidInputError(
            f"text: expected the VLM answer as str, got {type(text).__name__}", argument="text"
        )
    if len(text) > MAX_ANSWER_CHARS:
        raise VLMResponseError(
            f"answer too long: {len(text)} characters, more than MAX_ANSWER_CHARS = "
            f"{MAX_ANSWER_CHARS}; refused without parsing",
            raw=text,
        )
    return text


def _repr(value: Any) -> str:
    """A short repr of a JSON value for messages (bounded length and depth)."""
    return _brief.repr(value)


# -- JSON ------------------------------------------------------------------------------------------
def fenced_blocks(text: str) -> Iterator[str]:
    r"""Bodies of the code fences (three backticks, an optional language tag, the body, three more).

    As ``re.finditer`` of ``FENCE [a-zA-Z0-9_-]* \s* (.*?) FENCE`` with ``re.S`` gives them, in
    one linear scan (that regex backtracks through the tag of an unclosed fence).
    """
    pos = 0
    while True:
        start = text.find("```", pos)
        if start < 0:
            return
        i = start + 3
        while i < len(text) and text[i] in _TAG_CHARS:
            i += 1
        while i < len(text) and text[i].isspace():
            i += 1
        end = text.find("```", i)
        if end < 0:
            return
        yield text[i:end]
        pos = end + 3


def _json_candidates(text: str) -> Iterator[Any]:
    decoder = json.JSONDecoder()
    blocks = [*fenced_blocks(text), text]
    for block in blocks:
        stripped = block.strip()
        i = stripped.find("{")
        for _ in range(_MAX_JSON_STARTS):
            if i < 0:
                break
            try:
                obj, _end = decoder.raw_decode(stripped, i)
            except (ValueError, RecursionError):
                pass
            else:
                yield obj
            i = stripped.find("{", i + 1)


_COUNT_KEY = re.compile(
    r"(?:(?:number|no|num|count|quantity) of (?:[a-z]+ )?|how many )?"
    r"(?:buttons?|rockers?|paddles?|levers?|toggles?|knobs?|dials?|gangs?|keys?|switches)"
    r"(?: count| number| quantity)?"
)
_SYMBOL_KEY = re.compile(
    r"(?:[a-z]+ )?(?:symbols?|markings?|marks?|labels?|icons?|arrows?)(?: hints?)?"
)
_TYPE_KEY = re.compile(r"(?:light )?(?:switch|button) (?:type|kind|style)|style|switch style")
_LAYOUT_KEY = re.compile(
    r"(?:button |switch |rocker )?(?:arrangement|layout|placement|position|positions|orientation)"
)


def _norm_key(key: str) -> str:
    if len(key) > _MAX_KEY_CHARS:
        return ""
    k = re.sub(r"\([^)]*\)", " ", key.lower())
    k = re.sub(r"[_\-]+", " ", k)
    k = re.sub(r"[^a-z0-9./ ]+", " ", k)
    return re.sub(r"\s+", " ", k).strip(" .")


def _key_field(key: str) -> str | None:
    """The answer field a key names (``"Number of rockers"`` → ``button_count``), or None."""
    k = _norm_key(key)
    if k in _KEY_ALIASES:
        return _KEY_ALIASES[k]
    for pattern, field in (
        (_COUNT_KEY, "button_count"),
        (_SYMBOL_KEY, "symbol_hint"),
        (_TYPE_KEY, "switch_type"),
        (_LAYOUT_KEY, "arrangement"),
    ):
        if pattern.fullmatch(k):
            return field
    return None


def _find_dict(obj: Any, known: Callable[[str], bool], depth: int = 0) -> dict[str, Any] | None:
    """The first dict (depth-first, ≤ 3 levels) with at least one key that ``known`` accepts."""
    if depth > 3:
        return None
    if isinstance(obj, dict):
        if any(isinstance(k, str) and known(k) for k in obj):
            return obj
        children: list[Any] = list(obj.values())
    elif isinstance(obj, list):
        children = obj[:8]
    else:
        return None
    for child in children:
        found = _find_dict(child, known, depth + 1)
        if found is not None:
            return found
    return None


# -- value normalisation ----------------------------------------------------------------------------
_TRAILING_PUNCT = ".;:!\"'"
_LEADING_PUNCT = "\"'([-"


def _clean_value(value: str) -> str:
    v = vocab.normalise(value).strip()
    # strip trailing [\s.;:!"']+ and leading [\s"'(\[-]+ (str methods: a regex anchored at
    # "$" retries every start of a long run and goes quadratic)
    while v and (v[-1].isspace() or v[-1] in _TRAILING_PUNCT):
        v = v.rstrip().rstrip(_TRAILING_PUNCT)
    while v and (v[0].isspace() or v[0] in _LEADING_PUNCT):
        v = v.lstrip().lstrip(_LEADING_PUNCT)
    return re.sub(r"\s+", " ", v.replace("-", " ")).strip()


Table = dict[str, list[vocab.WordPattern]]


# every alternative of NEGATION_BEFORE contains one of these: a window without any is not negated
_NEGATOR_PARTS = ("no", "n't", "never", "without", "neither", "rather than", "instead of", "unlike")


def _negated(text: str, start: int, floor: int = 0) -> bool:
    """Whether a negator ends right before ``start`` (looking back 40 characters, not before ``floor``)."""
    window = text[max(floor, start - 40) : start]
    if not any(part in window for part in _NEGATOR_PARTS):
        return False
    return vocab.NEGATION_BEFORE.search(window) is not None


def _raw_matches(text: str, table: Table) -> list[tuple[int, int, str]]:
    """Every ``(start, end, value)`` match of ``table`` in normalised ``text``, negated or not."""
    return [
        (m.start(), m.end(), v) for v, pats in table.items() for p in pats for m in p.finditer(text)
    ]


def _matches(text: str, table: Table) -> list[tuple[int, int, str]]:
    """Non-negated ``(start, end, value)`` matches of ``table`` in normalised ``text``."""
    return [(s, e, v) for s, e, v in _raw_matches(text, table) if not _negated(text, s)]


def _drop_contained(matches: list[tuple[int, int, str]]) -> list[tuple[int, int, str]]:
    """Drop matches strictly inside a longer match of another value ("not a switch" ⊃ "switch").

    One sweep by start (ties: longer first), keeping the two largest ends seen so far under
    different values: O(M log M) for M matches instead of comparing every pair.
    """
    order = sorted(set(matches), key=lambda m: (m[0], -m[1], m[2]))
    keep: list[tuple[int, int, str]] = []
    best: list[tuple[int, str]] = []  # ≤ 2 (end, value) with distinct values, largest end first
    i = 0
    while i < len(order):
        j = i
        while j < len(order) and order[j][:2] == order[i][:2]:
            j += 1
        group = order[i:j]  # same span: they do not contain one another
        for s, e, v in group:
            end = next((e2 for e2, v2 in best if v2 != v), None)
            if end is None or end < e:
                keep.append((s, e, v))
        for _, e, v in group:
            cand = {v2: e2 for e2, v2 in best}
            cand[v] = max(e, cand.get(v, e))
            best = sorted(((e2, v2) for v2, e2 in cand.items()), reverse=True)[:2]
        i = j
    return keep


def _values(text: str, table: Table) -> set[str]:
    return {v for _, _, v in _drop_contained(_matches(text, table))}


def _resolve_type(found: set[str], raw: str, *, hedged: bool = False) -> str | None:
    if hedged and len(found) > 1:
        raise _fail(f"switch_type: ambiguous, the answer offers {', '.join(sorted(found))}", raw)
    if "rocker" in found and "push_button" in found:
        found = found - {"push_button"}  # a rocker is pushed; "rocker" is the more specific word
    if "not_a_switch" in found and len(found) > 1:
        raise _fail(f"switch_type: contradictory ({', '.join(sorted(found))})", raw)
    if len(found) > 1:
        raise _fail(f"switch_type: ambiguous, the answer names {', '.join(sorted(found))}", raw)
    return next(iter(found)) if found else None


def _count_in(text: str) -> tuple[set[int], set[int]]:
    """``(plural counts ≥ 2, singular counts == 1)`` mentioned in normalised ``text``."""
    plural: set[int] = set()
    singular: set[int] = set()
    for m in vocab.COUNT_PATTERN.finditer(text):
        if vocab.NEGATION_BEFORE.search(text[max(0, m.start() - 40) : m.start()]):
            continue
        n = vocab.NUMBER_WORDS[m.group("num")]
        (plural if n >= 2 else singular).add(n)
    if vocab.BARE_DOUBLE.search(text):
        plural.add(2)
    if not plural and (vocab.SINGULAR_PATTERN.search(text) or vocab.BARE_SINGLE.search(text)):
        singular.add(1)
    return plural, singular


def _resolve_count(text: str, raw: str) -> int | None:
    plural, singular = _count_in(text)
    if len(plural) > 1:
        raise _fail(
            f"button_count: ambiguous, the answer names {', '.join(map(str, sorted(plural)))}", raw
        )
    if plural:
        return next(iter(plural))
    return 1 if singular else None


def _resolve_symbol(found: set[str], raw: str) -> str | None:
    positive = found - {"none"}
    if len(positive) > 1:
        raise _fail(f"symbol_hint: ambiguous, the answer names {', '.join(sorted(positive))}", raw)
    if positive:
        return next(iter(positive))
    return "none" if found else None


def _resolve_arrangement(found: set[str], raw: str) -> str | None:
    if len(found) > 1:
        raise _fail(f"arrangement: ambiguous, the answer names {', '.join(sorted(found))}", raw)
    return next(iter(found)) if found else None


_UNSET = object()


def _field_value(field: str, value: Any, raw: str) -> Any:
    """Normalise one field's value from JSON / key-value / comma input; ``_UNSET`` if unknown."""
    if field == "button_count":
        if isinstance(value, bool):
            return _UNSET
        if isinstance(value, int):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if not isinstance(value, str):
            return _UNSET
        v = _clean_value(value)
        if v in vocab.NUMBER_WORDS:
            return vocab.NUMBER_WORDS[v]
        if v in ("none", "n/a", "na", "0", "zero"):
            return None
        if v in ("multi", "multiple", "several", "many"):
            return _MULTI
        plural, singular = _count_in(vocab.normalise(value))
        if len(plural) == 1:
            return next(iter(plural))
        if not plural and singular:
            return 1
        first = re.match(r"(?:a )?([a-z0-9]+)\b", v)
        if first and first.group(1) in vocab.NUMBER_WORDS:
            return vocab.NUMBER_WORDS[first.group(1)]
        return _UNSET
    if not isinstance(value, str):
        return _UNSET
    v = _clean_value(value)
    aliases = _VALUE_ALIASES[field]
    if v in aliases:
        return aliases[v]
    if (
        v.replace(" ", "_")
        in {
            "switch_type": ("push_button", "rocker", "rotary", "toggle", "not_a_switch"),
            "arrangement": ("single", "side_by_side", "stacked", "grid"),
            "symbol_hint": ("top_bottom", "left_right", "center", "none"),
        }[field]
    ):
        return v.replace(" ", "_")
    text = vocab.normalise(value)
    if field == "switch_type":
        found = _resolve_type(_values(text, vocab.TYPE_PATTERNS), raw)
    elif field == "arrangement":
        found = _resolve_arrangement(_values(text, vocab.ARRANGEMENT_PATTERNS), raw)
    else:
        found = _resolve_symbol(_values(text, vocab.SYMBOL_PATTERNS), raw)
    return _UNSET if found is None else found


_DEFAULT_COUNT = {"grid": 4, "side_by_side": 2, "stacked": 2}
_MULTI = "multi"  # "several buttons": more than one, the number unsaid


def _missing(value: Any) -> bool:
    return value is _UNSET or value is None


def _default_arrangement(count: int, symbol: Any) -> str:
    """The layout assumed for ``count`` ≥ 2 buttons whose layout the answer leaves out.

    The one the symbols can act on (halves across the row: left/right halves ⇒ a column,
    otherwise a row); four buttons ⇒ a 2 × 2 grid.
    """
    if symbol == "left_right":
        return "stacked"
    return "grid" if count == 4 else "side_by_side"


def _build(
    fields: dict[str, Any], raw: str, source: str, *, names_switch: bool = True
) -> SwitchAffordance:
    """Validate the fields read from an answer and fill the omitted ones with the defaults.

    Defaults (each recorded in ``assumed``): type ``push_button`` when the answer describes
    buttons but not their kind (``names_switch``; otherwise the answer is refused); count from the
    layout (grid 4, row or column 2, else 1); layout of several buttons from the symbols
    (:func:`_default_arrangement`); symbols ``none`` (press the centre).
    """
    assumed: set[str] = set()
    st = fields.get("switch_type", _UNSET)
    if _missing(st):
        if not names_switch:
            raise _fail(f"switch_type: the {source} names no switch", raw)
        st = "push_button"
        assumed.add("switch_type")
    if st == "not_a_switch":
        return SwitchAffordance(
            switch_type="not_a_switch", button_count=1, arrangement="single", symbol_hint="none"
        )
    arrangement = fields.get("arrangement", _UNSET)
    symbol = fields.get("symbol_hint", _UNSET)
    count = fields.get("button_count", _UNSET)
    if _missing(count) or count == _MULTI:
        fallback = 2 if count == _MULTI else 1
        count = fallback if _missing(arrangement) else _DEFAULT_COUNT.get(arrangement, fallback)
        assumed.add("button_count")
    if not isinstance(count, int) or not 1 <= count <= 4:
        raise _fail(f"button_count: {count!r} is outside 1..4", raw)
    if count == 1:
        arrangement = "single"
    elif arrangement == "single":
        raise _fail(f"arrangement: {count} buttons but the {source} says single", raw)
    elif _missing(arrangement):
        arrangement = _default_arrangement(count, symbol)
        assumed.add("arrangement")
    if _missing(symbol):
        symbol = "none"
        assumed.add("symbol_hint")
    try:
        return SwitchAffordance(
            switch_type=st,
            button_count=count,
            arrangement=arrangement,
            symbol_hint=symbol,
            assumed=frozenset(assumed),
        )
    except ValidationError as exc:
        raise _fail(f"invalid affordance ({exc.errors()[0]['msg']})", raw) from exc


def _from_other_values(
    obj: dict[str, Any] | list[tuple[str, Any]], fields: dict[str, Any], raw: str
) -> dict[str, Any]:
    """Count and layout stated inside another field's value ("Buttons: 2 (one above the other)")."""
    values = [v for _, v in (obj.items() if isinstance(obj, dict) else obj) if isinstance(v, str)]
    text = vocab.normalise("\n".join(values))
    if not text.strip():
        return {}
    out: dict[str, Any] = {}
    if _missing(fields.get("button_count", _UNSET)):
        count = _prose_count(text, raw, [0])
        if count is not None:
            out["button_count"] = count
    if _missing(fields.get("arrangement", _UNSET)):
        found = _values(text, vocab.ARRANGEMENT_PATTERNS)
        if len(found) == 1:
            out["arrangement"] = next(iter(found))
    return out


def _from_mapping(
    obj: dict[str, Any] | list[tuple[str, Any]], raw: str, source: str
) -> SwitchAffordance:
    fields: dict[str, Any] = {}
    for key, value in obj.items() if isinstance(obj, dict) else obj:
        if not isinstance(key, str):
            continue
        field = _key_field(key)
        if field is None:
            continue
        got = _field_value(field, value, raw)
        if got is _UNSET:
            raise _fail(f"{field}: cannot read the value {_repr(value)}", raw)
        if field in fields and fields[field] != got:
            raise _fail(f"{field}: the {source} gives two values ({fields[field]!r}, {got!r})", raw)
        fields[field] = got
    fields.update(_from_other_values(obj, fields, raw))
    names_switch = any(not _missing(fields.get(f, _UNSET)) for f in ("button_count", "arrangement"))
    return _build(fields, raw, source, names_switch=names_switch)


# the value is ``(.+)`` stripped in Python: ``(.+?)\s*$`` retries ``\s*$`` at every character
# of a long blank run and goes quadratic
_KV_LINE = re.compile(r"^\s*(?:[-*•]\s*|\d+[.)]\s*)?([A-Za-z][A-Za-z _.()!-]{1,60}?)\s*[:=](.+)$")


_INLINE_KEY = re.compile(r"(?<=[.;])[ \t]+(?=[A-Za-z][A-Za-z ]{0,40}:)")


def _key_value_lines(text: str) -> list[tuple[str, str]]:
    """``(key, value)`` of the lines (or ``". Key: value"`` sentences) that name an answer field."""
    out: list[tuple[str, str]] = []
    for line in _INLINE_KEY.sub("\n", text).splitlines():
        m = _KV_LINE.match(line.replace("*", "").replace("`", "").replace("__", ""))
        if m and _key_field(m.group(1)) is not None:
            out.append((m.group(1), m.group(2).strip()))
    return out


def _comma_format(text: str) -> list[str] | None:
    body = text.strip().strip("`\"' \n")
    if "\n" in body.strip():
        lines = [ln for ln in body.splitlines() if ln.strip()]
        if len(lines) != 1:
            body = lines[-1]
    parts = [p.strip() for p in body.rstrip(" .").split(",")]
    if len(parts) == 4 and all(p and len(p.split()) <= 6 for p in parts):
        return parts
    return None


def parse_affordance(text: str) -> SwitchAffordance:
    """Parse a VLM's description of a switch into a :class:`SwitchAffordance`.

    Args:
        text: The raw answer: JSON (bare, fenced or embedded), ``key: value`` lines, the authors'
            comma format, or free natural language.

    Returns:
        The typed affordance; ``assumed`` names the fields filled in by default.

    Fields the answer leaves out take the documented defaults (module docstring,
    docs/affordance.md) and are listed in the result's ``assumed``.

    Raises:
        VLMResponseError: If the answer names no switch, contradicts itself (two values for a
            field), gives a value outside the vocabulary, or is longer than
            :data:`MAX_ANSWER_CHARS` (refused before parsing); the message names the field and
            quotes the answer, ``raw`` holds the text.
        InvalidInputError: If ``text`` is not a ``str``.

    Examples:
        >>> parse_affordance("push button switch, double, buttons side-by-side, top/bot push").describe()
        'push_button ×2 side_by_side, symbols top_bottom'
    """
    raw = _check_text(text)
    if not raw.strip():
        raise _fail("empty answer", raw)
    for obj in _json_candidates(raw):
        found = _find_dict(obj, lambda k: _key_field(k) is not None)
        if found is not None:
            return _from_mapping(found, raw, "JSON answer")
    kv = _key_value_lines(raw)
    if len({_key_field(k) for k, _ in kv}) >= 2:
        return _from_mapping(kv, raw, "key-value answer")
    parts = _comma_format(raw)
    if parts is not None:
        fields = dict(zip(_FIELDS, parts, strict=True))
        try:
            return _from_mapping(fields, raw, "comma-separated answer")
        except VLMResponseError as comma_error:
            logger.debug("four comma-separated parts but not the authors' format; reading as prose")
            try:
                return _from_prose(raw)
            except VLMResponseError:
                raise comma_error from None
    return _from_prose(raw)


Match = tuple[int, int, str]


def _segment_of(starts: list[int], pos: int) -> int:
    return bisect.bisect_right(starts, pos) - 1


def _latest(matches: list[Match], starts: list[int]) -> list[Match]:
    """The matches that lie in the last correction segment holding any of them.

    "It's a rocker. Actually, it's a push button": the segment after "actually" wins; without a
    correction marker there is one segment and every match counts.
    """
    if len(starts) == 1 or not matches:
        return matches
    last = max(_segment_of(starts, s) for s, _, _ in matches)
    return [m for m in matches if _segment_of(starts, m[0]) == last]


def _prose_values(text: str, table: Table, starts: list[int]) -> set[str]:
    found = [
        m
        for m in _raw_matches(text, table)
        if not _negated(text, m[0], starts[_segment_of(starts, m[0])])
    ]
    return {v for _, _, v in _drop_contained(_latest(found, starts))}


_GROUP_NOUN = re.compile(r"(?:switch(?:es)?|panels?|plates?|gangs?)$")


def _count_mentions(text: str) -> tuple[list[Match], list[Match], list[Match]]:
    """``(plural, singular, firm)`` count mentions: counts ≥ 2, counts of one, firm counts of one.

    A *firm* one ("a single rocker", "1 button") contradicts a plural count; a loose one ("a
    button", "one on the left") does not, and counts only when nothing plural is said.
    """
    plural: list[Match] = []
    singular: list[Match] = []
    firm: list[Match] = []
    for m in vocab.COUNT_PATTERN.finditer(text):
        if vocab.NEGATION_BEFORE.search(text[max(0, m.start() - 40) : m.start()]):
            continue
        n = vocab.NUMBER_WORDS[m.group("num")]
        (plural if n >= 2 else singular).append((m.start(), m.end(), str(n)))
        if (
            m.group("num") in vocab.FIRM_SINGLE
            and not _GROUP_NOUN.search(m.group(0))
            and not vocab.POSITION_AFTER.match(text, m.end())
        ):
            firm.append((m.start(), m.end(), "1"))
    for pattern in (vocab.COUNT_OF_THEM, vocab.NUMBER_OF, vocab.COUNT_AFTER):
        for m in pattern.finditer(text):
            n = vocab.NUMBER_WORDS[m.group("num")]
            (plural if n >= 2 else singular).append((m.start(), m.end(), str(n)))
    plural += [(m.start(), m.end(), "2") for m in vocab.BARE_DOUBLE.finditer(text)]
    plural += [
        (m.start(), m.end(), str(vocab.NUMBER_WORDS[m.group("num")]))
        for m in vocab.BARE_COUNT.finditer(text)
        if _fragment_start(text, m.start())
    ]
    if not plural:
        singular += [(m.start(), m.end(), "1") for m in vocab.SINGULAR_PATTERN.finditer(text)]
        singular += [(m.start(), m.end(), "1") for m in vocab.BARE_SINGLE.finditer(text)]
    return plural, singular, firm


def _offered_counts(text: str) -> list[Match]:
    """Counts offered as alternatives: "three rockers, or maybe four", "one or two buttons"."""
    return [
        (m.start(), m.end(), str(vocab.NUMBER_WORDS[m.group(g)]))
        for m in vocab.COUNT_ALT.finditer(text)
        for g in ("num", "num2")
        if m.group(g)
    ]


def _prose_count(text: str, raw: str, starts: list[int]) -> int | str | None:
    """The button count the prose states (the last correction segment that states one).

    Returns an int, ``"multi"`` for "several buttons" (how many unsaid), or None if unsaid.
    """
    plural, singular, firm = _count_mentions(text)
    latest = _latest(plural + singular + firm, starts)
    stated = {int(v) for _, _, v in latest if v != "1"} or {int(v) for _, _, v in latest}
    if stated and min(stated) > 1 and set(firm) & set(latest):
        stated.add(1)  # "a single rocker ... two rockers side by side"
    if stated and plural:
        stated |= {int(v) for _, _, v in _latest(_offered_counts(text), starts)}
    if len(stated) > 1:
        names = ", ".join(map(str, sorted(stated)))
        raise _fail(f"button_count: ambiguous, the answer names {names}", raw)
    if stated:
        return next(iter(stated))
    return _MULTI if vocab.MULTI.search(text) else None


def _fragment_start(text: str, pos: int) -> bool:
    """Whether ``pos`` starts a fragment: only blanks since the text start or a ``.;,:`` or newline."""
    i = pos - 1
    while i >= 0 and text[i] in " \t":
        i -= 1
    return i < 0 or text[i] in ".;,:\n"


_BARE_LAYOUT = {
    "left and right": "side_by_side",
    "up and down": "stacked",
    "top and bottom": "stacked",
    "horizontal": "side_by_side",
    "horizontally": "side_by_side",
    "vertical": "stacked",
    "vertically": "stacked",
}


def _bare_layouts(text: str) -> set[str]:
    """Layouts given as a whole fragment ("Two. Left and right. No symbols.")."""
    return {
        _BARE_LAYOUT[m.group("layout")]
        for m in vocab.BARE_LAYOUT.finditer(text)
        if _fragment_start(text, m.start())
    }


def _bare_none(text: str) -> set[str]:
    """``{"none"}`` when the answer ends on a bare "none" fragment ("Three rockers, stacked, none.")."""
    tail = text.rstrip(" \t\n.!")
    if tail.endswith("none") and _fragment_start(tail, len(tail) - 4):
        return {"none"}
    return set()


def _from_prose(raw: str) -> SwitchAffordance:
    text = vocab.normalise(raw)
    starts = [0, *(m.end() for m in vocab.CORRECTION.finditer(text))]
    fields: dict[str, Any] = {
        "switch_type": _resolve_type(
            _prose_values(text, vocab.TYPE_PATTERNS, starts),
            raw,
            hedged=vocab.ALTERNATIVES.search(text) is not None
            or vocab.CANNOT_TELL.search(text) is not None,
        ),
        "button_count": _prose_count(text, raw, starts),
        "arrangement": _resolve_arrangement(
            _prose_values(text, vocab.ARRANGEMENT_PATTERNS, starts) or _bare_layouts(text), raw
        ),
        "symbol_hint": _resolve_symbol(
            _prose_values(text, vocab.SYMBOL_PATTERNS, starts) | _bare_none(text), raw
        ),
    }
    # A switch whose kind goes unnamed is read as push buttons when the answer describes buttons
    # (a count above one or a layout; one button only when the answer does not say it cannot tell).
    count, layout = fields["button_count"], fields["arrangement"]
    sure = vocab.CANNOT_TELL.search(text) is None
    several = not _missing(layout) or (isinstance(count, int) and count > 1)
    loose = count == 1 or count == _MULTI
    return _build(fields, raw, "answer", names_switch=several or (loose and sure))


# -- state change ------------------------------------------------------------------------------------
# Leading/trailing blanks are ``[^\S\n]`` (not ``\s``): ``^\s*`` would run on across every following
# blank line from each line start, quadratic in a run of newlines.
_VERDICT_LINE = re.compile(
    r"^(?:[^\S\n]|[>#-])*(?:final (?:answer|verdict|option)|verdict|answer|conclusion|result|most fitting option|option)\b.*$",
    re.M,
)
_BARE_OPTION = re.compile(
    r"^(?:[^\S\n]|[(\[])*([123])(?:[^\S\n]|[.):\]])*$|^(?:[^\S\n]|[(\[])*([123])[.):\]]\s", re.M
)
_SENTENCE = re.compile(r"[^.!?\n]+(?:[.!?]+|$)", re.M)
_OPTION_CHANGE = {"1": "off_to_on", "2": "on_to_off", "3": "no_change"}


def _bare_options(segment: str) -> set[str]:
    return {_OPTION_CHANGE[m.group(1) or m.group(2)] for m in _BARE_OPTION.finditer(segment)}


def _change_values(segment: str) -> set[str]:
    return _values(segment, vocab.CHANGE_PATTERNS) | _bare_options(segment)


def _change_values_in(text: str, spans: list[tuple[int, int]]) -> list[set[str]]:
    """``_change_values(text[a:b])`` for every span, in one pass of each pattern over ``text``.

    The spans are lines or sentences: no change pattern matches across a newline or ``.!?``, and a
    span starts after a non-word character, so a match of the whole text that lies inside a span
    is exactly a match of the span (its negation window is cut at the span's start).
    """
    if not spans:
        return []
    starts = [a for a, _ in spans]
    buckets: list[list[tuple[int, int, str]]] = [[] for _ in spans]
    for s, e, v in _raw_matches(text, vocab.CHANGE_PATTERNS):
        k = bisect.bisect_right(starts, s) - 1
        if k >= 0 and e <= spans[k][1] and not _negated(text, s, spans[k][0]):
            buckets[k].append((s, e, v))
    out: list[set[str]] = []
    for (a, b), matches in zip(spans, buckets, strict=True):
        found = {v for _, _, v in _drop_contained(matches)} if matches else set()
        out.append(found | _bare_options(text[a:b]))
    return out


def _decide(found: set[str], raw: str, where: str) -> StateChange | None:
    if not found:
        return None
    if "uncertain" in found:
        return StateChange(change="uncertain")
    if len(found) > 1:
        raise _fail(f"state change: {where} names {', '.join(sorted(found))}", raw)
    return StateChange(change=next(iter(found)))


def parse_state_change(text: str) -> StateChange:
    """Parse a VLM's before/after lamp comparison into exactly one :class:`StateChange`.

    The verdict is read, in order of preference, from JSON (``{"change": ...}``), from the last
    line that starts with "verdict"/"answer"/"option"/..., or from the last sentence that names a
    state change (prompts ask the model to *finish* with its verdict), and failing those from a
    description of the two images ("dark in the first image, glowing in the second"; "it was off
    and now it is on"). A bare option number
    ``1``/``2``/``3`` follows the authors' numbering (off→on, on→off, no change). One answer
    always gives one verdict (the authors' parser could append up to three).

    Args:
        text: The raw answer.

    Returns:
        The single verdict; ``uncertain`` when the deciding sentence says so.

    Raises:
        VLMResponseError: If no verdict is named or the deciding part names two, or the answer is
            longer than :data:`MAX_ANSWER_CHARS` (refused before parsing).
        InvalidInputError: If ``text`` is not a ``str``.

    Examples:
        >>> parse_state_change("The bulb is now lit. Option 1: lamp goes from off to on").change
        'off_to_on'
    """
    raw = _check_text(text)
    if not raw.strip():
        raise _fail("empty answer", raw)
    for obj in _json_candidates(raw):
        found = _find_dict(obj, lambda k: _norm_key(k) in _STATE_KEYS)
        if found is None:
            continue
        for key, value in found.items():
            if isinstance(key, str) and _norm_key(key) in _STATE_KEYS:
                if isinstance(value, bool) or not isinstance(value, (str, int)):
                    raise _fail(f"state change: cannot read {_repr(value)}", raw)
                v = _clean_value(str(value))
                if v in _VALUE_ALIASES["change"]:
                    return StateChange(change=_VALUE_ALIASES["change"][v])
                decided = _decide(
                    _change_values(vocab.normalise(str(value))), raw, "the JSON value"
                )
                if decided is None:
                    raise _fail(f"state change: cannot read {_repr(value)}", raw)
                return decided
    text_n = vocab.normalise(raw)
    lines = [m.span() for m in _VERDICT_LINE.finditer(text_n)]
    for named in reversed(_change_values_in(text_n, lines)):
        decided = _decide(named, raw, "the verdict line")
        if decided is not None:
            return decided
    single = _clean_value(raw)
    if single in _VALUE_ALIASES["change"] and single not in ("on", "off", "none"):
        return StateChange(change=_VALUE_ALIASES["change"][single])
    sentences = [m.span() for m in _SENTENCE.finditer(text_n) if m.group(0).strip()]
    for named in reversed(_change_values_in(text_n, sentences)):
        decided = _decide(named, raw, "the final statement")
        if decided is not None:
            return decided
    compared = _before_after(text_n)
    if compared is not None:
        return StateChange(change=compared)
    raise _fail("state change: the answer names no verdict", raw)


def _clause_state(clause: str) -> str | None:
    """``"on"`` / ``"off"`` when a clause reports exactly one lamp state ("not lit" is off)."""
    off = vocab.STATE_OFF.search(clause) is not None
    on = vocab.STATE_ON.search(vocab.STATE_OFF.sub(" ", clause)) is not None
    if on == off:
        return None
    return "on" if on else "off"


def _before_after(text: str) -> str | None:
    """A verdict read clause by clause from a description of the two images, or None.

    "dark in the first, glowing in the second"; "it was off and now it is on".
    Each clause that names one time (first image / before / initially …, or second image / now /
    after …) and one lamp state gives a ``(time, state)``; the verdict needs exactly one state
    for each time. A clause without a time but with "was" counts as *before*.
    """
    before: set[str] = set()
    after: set[str] = set()
    for clause in vocab.CLAUSE_SPLIT.split(text):
        state = _clause_state(clause)
        if state is None:
            continue
        is_before = vocab.BEFORE_CUE.search(clause) is not None
        is_after = vocab.AFTER_CUE.search(clause) is not None
        if is_before == is_after:
            if is_before or not re.search(r"\bwas\b", clause):
                continue
            is_before = True
        (before if is_before else after).add(state)
    if len(before) != 1 or len(after) != 1:
        return None
    b, a = next(iter(before)), next(iter(after))
    if b == a:
        return "no_change"
    return "off_to_on" if a == "on" else "on_to_off"
