r"""Phrase tables for the parsers: regular expressions per field value, and exact value aliases.

All patterns run on *normalised* text (see :func:`normalise`): lower case, ``_`` and dashes
turned into spaces or ``-``, curly quotes straightened, markdown emphasis removed.

Every pattern must start at a word start. That check is a lookbehind in meaning, but it is done in
Python by :class:`WordPattern` rather than as ``(?<!\w)`` in the regex: a leading lookbehind turns
off the regex engine's literal-prefix scan and makes every pattern ~50× slower on long text (the
parsers run about 150 patterns over answers of up to 64 Ki characters). No pattern here matches
across ``.``, ``!``, ``?`` or a newline, and none is nested-quantified, so a scan is linear.
"""

from __future__ import annotations

import re
from collections.abc import Iterator

__all__: list[str] = []


class WordPattern:
    r"""A compiled pattern that matches only where the preceding character is not a word character.

    Equivalent to ``re.compile(rf"(?<![\w{not_after}]){body}")`` (same matches, same order, same
    spans) but fast: the body keeps its literal prefix, and a candidate that starts inside a word
    is rejected in Python and the search resumes one character later.

    Args:
        body: The regular expression (a trailing boundary, if wanted, is part of it).
        not_after: Characters besides word characters that must not precede a match.
    """

    __slots__ = ("_not_after", "regex")

    def __init__(self, body: str, *, not_after: str = "") -> None:
        self.regex = re.compile(body)
        self._not_after = not_after

    @property
    def pattern(self) -> str:
        """The body's source."""
        return self.regex.pattern

    def _blocked(self, ch: str) -> bool:
        return ch.isalnum() or ch == "_" or ch in self._not_after

    def finditer(self, text: str) -> Iterator[re.Match[str]]:
        """Non-overlapping matches, left to right (as :meth:`re.Pattern.finditer`)."""
        pos, n, search = 0, len(text), self.regex.search
        while pos <= n:
            m = search(text, pos)
            if m is None:
                return
            s = m.start()
            if s and self._blocked(text[s - 1]):
                pos = s + 1
                continue
            yield m
            pos = m.end() if m.end() > s else s + 1

    def search(self, text: str) -> re.Match[str] | None:
        """The leftmost match, or None."""
        return next(self.finditer(text), None)


_WS = re.compile(r"[ \t\f\v]+")


_TRANSLATE = str.maketrans(
    {
        "\u2018": "'",
        "\u2019": "'",
        "\u201c": '"',
        "\u201d": '"',
        "\u2013": "-",
        "\u2014": "-",
        "\u2212": "-",
        "\u00a0": " ",
        "*": " ",
        "`": " ",
        "_": " ",
        "\u2192": " -> ",
        "\u27f6": " -> ",
        "\u21d2": " -> ",
    }
)


def normalise(text: str) -> str:
    """Lower-case, straighten quotes, unify dashes/arrows, drop markdown emphasis, squeeze spaces."""
    t = text.lower().translate(_TRANSLATE)
    t = t.replace("=>", "->").replace("-->", "->")
    return _WS.sub(" ", t)


def compile_table(table: dict[str, list[str]]) -> dict[str, list[WordPattern]]:
    """Compile every pattern with word boundaries at both ends."""
    return {k: [WordPattern(rf"(?:{p})(?![\w])") for p in v] for k, v in table.items()}


# Numbers -----------------------------------------------------------------------------------------
NUMBER_WORDS: dict[str, int] = {
    "both": 2,
    "1": 1,
    "one": 1,
    "single": 1,
    "a single": 1,
    "mono": 1,
    "2": 2,
    "two": 2,
    "double": 2,
    "dual": 2,
    "twin": 2,
    "a pair of": 2,
    "pair of": 2,
    "3": 3,
    "three": 3,
    "triple": 3,
    "4": 4,
    "four": 4,
    "quad": 4,
    "quadruple": 4,
}
_NUM = r"(?P<num>a pair of|pair of|one|single|two|double|dual|twin|three|triple|four|quadruple|quad|[1-4])"
_BUTTON_NOUN = (
    r"(?:gang|gangs|push ?buttons?|push-buttons?|buttons?|paddles?|rockers?|keys?|knobs?|dials?|"
    r"levers?|toggles?|switch(?:es)?|rocker switch(?:es)?|panels?|pads?|controls?)"
)
COUNT_PATTERN = WordPattern(
    rf"{_NUM}(?:[- ](?!of\b|or\b|and\b)[a-z]+){{0,2}}?(?:[- ]| - ){_BUTTON_NOUN}(?![\w])",
    not_after=".",
)
# "several rockers", "multi-gang": more than one, how many unsaid (read as 2, marked assumed).
MULTI = WordPattern(
    rf"(?:multi|multiple|several|a few|a number of|a row of)(?:[- ][a-z]+)?[- ]{_BUTTON_NOUN}(?![\w])|multi(?:-gang)?(?=\s*(?:[.;,\n]|$))"
)
# "two of them", "three or maybe four": counts without a noun after them.
COUNT_OF_THEM = WordPattern(r"(?P<num>two|three|four|both|[234]) of them(?![\w])")
COUNT_ALT = WordPattern(
    r"(?:(?P<num>one|two|three|four|[1-4]) )?or (?:maybe |perhaps |possibly )?(?P<num2>two|three|four|[234])(?![\w])(?! of)",
    not_after=".",
)
NUMBER_OF = WordPattern(
    rf"(?:number of {_BUTTON_NOUN}|(?:button|rocker|paddle|gang|lever|toggle|knob) count) (?:is|are|=|:) "
    r"(?P<num>one|two|three|four|[1-4])(?![\w])"
)
# What a firm "one <button>" must not be followed by: "one button on the left (and one on the
# right)", "one rocker above the other" describe a layout, not a count.
POSITION_AFTER = re.compile(
    r" ?(?:is |sits |located |placed |positioned )?(?:on|at|above|below|over|under|to|beside|next|in the)\b"
)
# "either a rocker or a toggle", "whether ...": two switch types offered as alternatives.
_KIND = r"(?:rockers?|push ?buttons?|push-buttons?|toggles?|knobs?|dials?|rotary|levers?|paddles?)"
ALTERNATIVES = WordPattern(
    r"(?:either|whether|or maybe|or perhaps|or possibly|could be|might be)(?![\w])|"
    rf"{_KIND}(?: switch(?:es)?)? or (?:an? )?{_KIND}"
)
# "push button x2", "rockers ×3": the count after the noun.
COUNT_AFTER = WordPattern(rf"{_BUTTON_NOUN} ?[x×] ?(?P<num>[1-4])(?![\w])")
#: Words of a count that states exactly one, firmly enough to contradict a plural count.
FIRM_SINGLE = frozenset({"single", "1", "mono", "a single", "one"})
# A count or a layout given as a bare fragment, as in "Push button. Two. Side by side." (the
# authors' field order without their commas).
BARE_COUNT = WordPattern(
    r"(?P<num>two|three|four|double|triple|[234])(?=\s*(?:[.;,\n]|$))", not_after=".-/"
)
BARE_LAYOUT = WordPattern(
    r"(?P<layout>left and right|up and down|top and bottom|vertical|vertically|horizontal|horizontally)"
    r"(?=\s*(?:[.;,\n]|$))"
)
# "a push button", "a knob" (the button itself, not "a ... switch"): one button.
SINGULAR_PATTERN = WordPattern(
    r"(?:a|an|one|single)(?: [a-z][a-z-]*){0,2}? "
    r"(?:push ?button|push-button|button|knob|dial|lever|paddle|rocker|toggle)(?! ?switch| ?plate| ?panel|s)(?![\w])"
)

BARE_SINGLE = WordPattern(
    r"single(?![\w-])(?! (?:row|line|column|plate|frame|gang plate|image|photo|picture))",
    not_after="-",
)
BARE_DOUBLE = WordPattern(r"double(?![\w-])(?! (?:check|click|sided|plate|frame))", not_after="-")

# Switch type ------------------------------------------------------------------------------------
TYPE_PATTERNS = compile_table(
    {
        "not_a_switch": [
            r"not (?:a|an|any) (?:light ?|wall ?)?switch(?:es)?",
            r"(?:isn't|is not|aren't|are not) (?:a |an )?(?:light ?|wall ?)?switch(?:es)?",
            r"no (?:light ?|wall ?)?switch(?:es)? (?:visible|present|here|in)",
            r"not a switch",
            r"(?:don't|do not|doesn't|does not) (?:think|believe) (?:this|it|that)(?: is|'s) (?:a|an) (?:light ?|wall ?)?switch(?:es)?",
            r"(?:doesn't|does not|don't|do not) (?:look|seem|appear)(?: to be| like)? (?:a|an) (?:light ?|wall ?)?switch(?:es)?",
            r"(?:no|not any) (?:kind of )?(?:light ?|wall ?)?switch(?:es)? at all",
            r"(?:is|looks like|appears to be|shows) (?:a|an)(?: [a-z]+)? (?:power )?(?:socket|outlet|thermostat|plug|smoke detector|picture frame|doorbell)",
            r"nothing (?:that looks like|resembling) a (?:light )?switch",
        ],
        "push_button": [
            r"push ?buttons?",
            r"push-buttons?",
            r"push(?:-| )?switch(?:es)?",
            r"press(?:-| )?buttons?",
            r"push(?:-| )type",
            r"(?:single|double|dual|triple) push(?=\s*(?:[,.;\n]|$))",
            r"momentary(?: switch| button)?",
            r"push ?button switch(?:es)?",
        ],
        "rocker": [
            r"rockers?",
            r"rocking",
            r"rocks",
            r"paddles?",
            r"decora",
            r"see-?saw",
        ],
        "rotary": [
            r"rotary",
            r"rotat(?:ing|e|es|ion|able|ional)",
            r"turn(?:ing|able)?[- ]?(?:knob|button|switch|dial)s?",
            r"knobs?",
            r"dials?",
            r"twist(?:ing)?(?: knob| switch)?",
            r"dimmer knob",
        ],
        "toggle": [
            r"toggle(?:s)?(?! the| it| between| on| off| them)",
            r"levers?",
            r"flip(?:-| )?switch(?:es)?",
            r"bat(?:-| )?handle",
            r"flick switch",
        ],
    }
)

# Arrangement ------------------------------------------------------------------------------------
_SYMBOL_WORD = r"(?:arrow|triangle|chevron|symbol|mark|marking|icon|label|dot|line|sign)s?\b"
ARRANGEMENT_PATTERNS = compile_table(
    {
        "side_by_side": [
            r"side ?-?by ?-?side",
            r"next to (?:each other|one another|the other|one other)",
            r"beside (?:each other|one another|the other)",
            r"(?:arranged|aligned|placed|positioned|sit|sitting|lined up|laid out|oriented|mounted|set)(?: [a-z]+)? horizontally",
            r"horizontal(?:ly)? (?:row|arrangement|layout|pair|line|alignment|configuration)",
            r"horizontally (?:arranged|aligned|placed|positioned|adjacent|side)",
            r"in a (?:horizontal |single )?row",
            rf"(?:a|one)(?: (?!{_SYMBOL_WORD})[a-z]+){{0,2}}? (?:at|on) the left[^.!?\n]{{0,20}}? and (?:one|another|a|the other)(?: [a-z]+){{0,2}}? (?:at|on) the right",
            r"left and right (?:buttons|paddles|rockers|keys|switches)",
            r"(?:left|right) (?:one|button|paddle|rocker) and (?:the )?(?:left|right) (?:one|button|paddle|rocker)",
            r"(?:arranged|placed|positioned|laid out|set|sit|sitting) (?:left and right|left-right|left to right)",
            r"(?:buttons|rockers|paddles|switches|keys|levers|toggles|knobs|they) are (?:left and right|on the left and (?:on )?the right)",
            r"(?:a|one|in a|in one) (?:horizontal |single )?row of",
            r"left(?: and |-| to )right (?:arrangement|layout|configuration|positions?)",
        ],
        "stacked": [
            r"stacked(?: vertically)?",
            r"(?:one )?above (?:the other|each other|one another)",
            r"(?:one )?over (?:the other|each other|one another)",
            r"on top of (?:each other|one another|the other)",
            r"(?:arranged|aligned|placed|positioned|sit|sitting|lined up|laid out|oriented|mounted|set)(?: [a-z]+)? vertically",
            r"vertical(?:ly)? (?:stack|stacked|arrangement|layout|column|pair|line|alignment|configuration|arranged|aligned)",
            r"in a (?:vertical )?column",
            rf"(?:a|one)(?: (?!{_SYMBOL_WORD})[a-z]+){{0,2}}? (?:at|on) the (?:top|upper)[^.!?\n]{{0,20}}? and (?:one|another|a|the other)(?: [a-z]+){{0,2}}? (?:at|on) the (?:bottom|lower)",
            r"upper and lower (?:buttons|paddles|rockers|keys|switches)",
            r"(?:top|upper) (?:one|button|paddle|rocker) and (?:the )?(?:bottom|lower) (?:one|button|paddle|rocker)",
            r"(?:arranged|placed|positioned|laid out|set|sit|sitting) (?:up and down|top to bottom|one (?:above|over|on top of) (?:the other|another))",
            r"(?:buttons|rockers|paddles|switches|keys|levers|toggles|knobs|they) are (?:up and down|one above the other|at the top and (?:at )?the bottom)",
            r"(?:a|one|in a|in one) (?:vertical |single )?column of",
            r"(?:up(?: and |-)down|top(?: and |-| to )bottom) (?:arrangement|layout|configuration|positions?)",
        ],
        "grid": [
            r"grid",
            r"2 ?(?:x|×|by) ?2",
            r"two ?(?:x|×|by) ?two",
            r"two rows of two",
            r"2 rows of 2",
            r"(?:two|2) rows and (?:two|2) columns",
            r"square (?:arrangement|layout|pattern|formation)",
            r"(?:arranged |laid out |placed )?in a square(?! (?:plate|frame|button|shape))",
            r"matrix",
        ],
    }
)

# Symbols ----------------------------------------------------------------------------------------
_PRESS = r"(?:push|press|tap|hit)(?:es|ed|ing)?"
_SYMBOL = r"(?:symbols?|markings?|marks?|arrows?|icons?|labels?|indicators?|pictograms?|signs?|glyphs?|engravings?|printing)"
_POINTER = r"(?:arrows?|arrowheads?|triangles?|chevrons?)"
_SYM_NOUN = (
    r"(?:arrows?|arrowheads?|triangles?|chevrons?|symbols?|markings?|marks?|icons?|labels?|"
    r"indicators?|signs?|lines?|text|letters?|lettering|printing|engravings?)"
)
_TOP = (
    r"(?:top|upper|upper half|top half|upper end|top end|upper part|top part|top edge|upper edge)"
)
_BOTTOM = r"(?:bottom|lower|lower half|bottom half|lower end|bottom end|lower part|bottom part|bottom edge|lower edge)"
_AND_AT = r",? (?:and|&|/|or)(?: (?:another|one|a|an)(?: [a-z]+)?)?(?: at| on| near)?(?: the| its| their)?"
SYMBOL_PATTERNS = compile_table(
    {
        "top_bottom": [
            r"top ?/ ?bot(?:tom)?(?: push| press)?",
            r"top ?(?:or|and|&) ?bot(?:tom)? (?:push|press|half|halves|part|parts|end|ends|side|sides)",
            r"upper ?(?:or|and|&|/) ?lower (?:half|halves|part|parts|end|ends|side|sides)",
            rf"{_PRESS}(?: on| at)?(?: the| its)? (?:top|upper)(?: half| part| end| side| edge)?,? (?:or|and|/)(?: on| at)?(?: the)? (?:bottom|lower)",
            rf"(?:top|upper)(?: half| part| end| side| edge)? (?:or|and|/) (?:bottom|lower)(?: half| part| end| side| edge)? (?:to )?{_PRESS}",
            r"arrows?(?: [a-z]+){0,3}? (?:up and down|up ?/ ?down|up or down|up down|upwards? and downwards?|upward and downward)",
            r"up ?(?:/|and|or|&|-) ?down(?:ward)? (?:arrows?|symbols?|markings?|triangles?|chevrons?)",
            r"(?:upward|up) (?:and|&) (?:downward|down) (?:pointing )?(?:arrows?|triangles?|chevrons?)",
            r"vertical (?:push|press|rocking|rocker action|toggle action)",
            r"up ?/ ?down(?! (?:arrangement|layout|configuration|positions?))",
            r"rocks? (?:up and down|vertically)",
            r"(?:\u25b2|\u2191|\u25b3).{0,3}(?:\u25bc|\u2193|\u25bd)",
            r"on ?/ ?off (?:marks|markings|labels|symbols) (?:at|on) (?:the )?top and bottom",
            rf"{_SYM_NOUN}(?: [a-z]+){{0,3}}? (?:(?:at|on|near)(?: the| its| their)? )?{_TOP}{_AND_AT} {_BOTTOM}",
            rf"{_SYM_NOUN}(?: [a-z]+){{0,2}}? above and below",
            rf"(?:up|upward|upwards|up-pointing|upward-pointing)(?: pointing)? {_POINTER}[^.!?\n]{{0,60}}?(?:down|downward|downwards|down-pointing|downward-pointing)(?: pointing)? {_POINTER}",
            rf"{_POINTER} pointing (?:up|upwards?)[^.!?\n]{{0,60}}?pointing (?:down|downwards?)",
            rf"{_POINTER}(?: [a-z]+){{0,3}}? (?:pointing |facing )?(?:up and down|upwards? and downwards?)",
            rf"['\"](?:on|i|1|\|)['\"](?: [a-z]+){{0,3}}? (?:(?:at|on|near)(?: the| its)? {_TOP}|above)[^.!?\n]{{0,40}}?['\"](?:off|o|0)['\"](?: [a-z]+){{0,3}}? (?:(?:at|on|near)(?: the| its)? {_BOTTOM}|below)",
            rf"(?:top|upper) and (?:bottom|lower) {_POINTER}",
            r"i ?/ ?o (?:marks|markings|symbols) (?:at|on) (?:the )?top and bottom",
        ],
        "left_right": [
            r"left ?/ ?right(?: push| press)",
            r"left ?/ ?right",
            r"left ?(?:or|and|&) ?right (?:push|press|half|halves|part|parts|end|ends|side|sides)",
            rf"{_PRESS}(?: on| at)?(?: the| its)? left(?: half| part| end| side| edge)?,? (?:or|and|/)(?: on| at)?(?: the)? right",
            r"arrows?(?: [a-z]+){0,3}? (?:left and right|left ?/ ?right|left or right|sideways)",
            r"left ?(?:/|and|&|-) ?right (?:arrows?|symbols?|markings?|triangles?|chevrons?)",
            r"horizontal (?:push|press|rocking|rocker action|toggle action)",
            r"rocks? (?:left and right|sideways|horizontally)",
            r"(?:\u25c0|\u2190|\u25c1).{0,3}(?:\u25b6|\u2192|\u25b7)",
            rf"{_SYM_NOUN}(?: [a-z]+){{0,3}}? (?:at|on|near)(?: the| its| their)? left(?: half| end| part| edge| side| sides| edges)?{_AND_AT} right",
            rf"left(?:-pointing)? {_POINTER}[^.!?\n]{{0,60}}?right(?:-pointing)? {_POINTER}",
            rf"{_POINTER} pointing left[^.!?\n]{{0,60}}?pointing right",
            rf"left (?:and|&) (?:a |an )?right {_POINTER}",
            rf"{_POINTER}(?: [a-z]+){{0,3}}? (?:pointing |facing )?(?:left and right|leftwards? and rightwards?|to the left and (?:to )?the right)",
        ],
        "center": [
            r"cent(?:er|re)[- ]?(?:push|press)(?:es|ed)?",
            rf"{_PRESS}(?: it)?(?: in| at| on)?(?: the| its)? (?:very )?(?:cent(?:er|re)|middle)",
            r"cent(?:er|re)d? (?:dots?|marks?|symbols?|markings?|points?|circles?)",
            r"(?:dots?|marks?|symbols?|markings?|circles?|rings?|points?|icons?|indentations?|recess(?:es)?|depressions?|dimples?)(?: [a-z]+){0,2}? (?:in|at|on)(?: the| their| its| his)? (?:very )?(?:cent(?:er|re)s?|middle)",
            r"central (?:push|press|dot|mark|symbol)",
            r"middle (?:push|press)",
        ],
        "none": [
            r"no symbols? present",
            rf"no(?: [a-z]+){{0,2}}? {_SYMBOL}",
            rf"without(?: any)?(?: [a-z]+)? {_SYMBOL}",
            rf"(?:don't|do not|cannot|can't|can not) see any(?: [a-z]+)? {_SYMBOL}",
            rf"(?:isn't|aren't|is not|are not|there's no|there is no) (?:any )?(?:[a-z]+ )?{_SYMBOL}",
            rf"{_SYMBOL}(?: present)?: none",
            r"unmarked",
            r"unlabel(?:l)?ed",
            r"plain",
            r"blank",
            r"no visible (?:symbols?|markings?|arrows?)",
            rf"(?:don't|do not|cannot|can't|can not|couldn't|could not|didn't|did not) (?:see|make out|spot|find|notice|detect|identify)(?: any)?(?: [a-z]+)? {_SYMBOL}",
            rf"(?:neither|none)(?: of them| of the [a-z]+| [a-z]+)? (?:has|have|carries|carry|shows|show|bears|bear)(?: any)?(?: [a-z]+)? {_SYMBOL}",
            r"nothing (?:indicates|suggests|shows) (?:pressing|where to press|a press)",
            rf"(?:don't|do not|doesn't|does not) (?:seem|appear) to (?:be|have)(?: any)?(?: [a-z]+)? {_SYMBOL}",
            rf"(?:don't|do not|doesn't|does not|didn't|did not) (?:have|carry|show|bear|feature)(?: any)?(?: [a-z]+)? {_SYMBOL}",
            rf"(?:not|n't) (?:seeing|noticing|spotting)(?: any)?(?: [a-z]+)? {_SYMBOL}",
            rf"{_SYMBOL}[^.!?\n]{{0,40}}?(?:don't|do not|can't|cannot) see any(?= ?[.,;!]|$)",
            r"none visible",
        ],
    }
)

# State change -----------------------------------------------------------------------------------
_ON_VERB = (
    r"(?:turns|turned|switched|comes|came|went|goes|gone|flicks|flicked|is now|are now|"
    r"was turned|were turned|has been turned|have been turned|has turned|has been switched|"
    r"was switched|gets|got|has come|has gone|came back|is switched|is turned|been turned|"
    r"been switched|clicks|clicked|flips|flipped)"
)
_IMG = r"(?:image|picture|photo|frame|shot)"
CHANGE_PATTERNS = compile_table(
    {
        "no_change": [
            r"no change",
            r"no (?:visible |noticeable |discernible |apparent |significant |real )?(?:state )?change",
            r"(?:does|did|has|have|do|doesn't|didn't|hasn't|haven't)(?: not)? (?:not )?change",
            r"(?:doesn't|didn't|hasn't|haven't|does not|did not|has not|have not)(?: actually| really)? (?:turn|switch|come|go|light|change)(?:ed)?(?: on| off| up| its state| state)?",
            r"(?:state )?(?:is |remains |stays )?unchanged",
            r"remains? (?:on|off|lit|dark|unlit|the same|unchanged|in the same state|illuminated)",
            r"stays? (?:on|off|lit|dark|unlit|the same|unchanged|in the same state|illuminated)",
            r"(?:on|off|lit|dark|unlit|illuminated) in both (?:images|pictures|frames|photos|shots)",
            r"same (?:state|in both)",
            r"lamp state does not change",
            r"no state change",
            r"option (?:3|three)",
            r"nothing changed",
            r"no (?:difference|change) (?:in|to|of) the (?:lamp|light)",
            r"no difference",
            r"(?:has|have|had)(?: not|n't) changed",
            r"(?:is|are|looks|seems|remains|stays) (?:exactly |essentially )?the same",
            r"equally (?:bright|dark|lit|illuminated)",
            rf"both {_IMG}s? show the (?:lamp|light) (?:lit|on|off|dark|unlit|illuminated|glowing)",
            rf"neither {_IMG} shows",
            rf"(?:on|off|lit|dark|unlit|illuminated|glowing|bright) in both(?: {_IMG}s)?",
        ],
        "off_to_on": [
            r"off ?(?:to|->|-+>|→|then) ?on",
            r"from off to on",
            rf"{_ON_VERB} on",
            r"lit up",
            r"lights? up",
            r"lighted up",
            r"illuminat(?:es|ed)",
            r"now (?:lit|on|illuminated|bright|glowing|shining)",
            r"becomes? (?:lit|bright|brighter|illuminated)",
            r"became (?:lit|bright|brighter|illuminated)",
            r"lamp goes from off to on",
            r"option (?:1|one)",
            r"off to on",
            rf"(?:lit|on|glowing|illuminated|bright|brighter) in the second(?: {_IMG}| one)?,? but not in the first",
            rf"(?:lamp|light|bulb)(?: [a-z]+){{0,3}}? brighter in the second(?: {_IMG}| one)?",
            r"(?:is|are) (?:on|lit|glowing|illuminated) now",
            r"off before,? and (?:it )?(?:is )?(?:on|lit|glowing)(?: now| after(?:wards)?)?",
            rf"off in the first {_IMG},? (?:and|but|while|whereas) (?:it is |it's |is )?(?:on|lit|illuminated) in the second",
            rf"(?:dark|unlit) in the first {_IMG},? (?:and|but|while|whereas) (?:it is |it's |is )?(?:lit|bright|illuminated) in the second",
        ],
        "on_to_off": [
            r"on ?(?:to|->|-+>|→|then) ?off",
            r"from on to off",
            rf"{_ON_VERB} off",
            r"went (?:dark|out)",
            r"goes (?:dark|out)",
            r"gone (?:dark|out)",
            r"now (?:dark|off|unlit)",
            r"no longer (?:lit|on|illuminated|glowing|shining|bright)",
            r"became (?:dark|darker|unlit)",
            r"becomes? (?:dark|darker|unlit)",
            r"lamp goes from on to off",
            r"option (?:2|two)",
            r"(?:is|are) (?:off|dark|unlit) now",
            rf"(?:off|dark|unlit|darker) in the second(?: {_IMG}| one)?,? but not in the first",
            rf"(?:lamp|light|bulb)(?: [a-z]+){{0,3}}? darker in the second(?: {_IMG}| one)?",
            r"on before,? and (?:it )?(?:is )?(?:off|dark|unlit)(?: now| after(?:wards)?)?",
            rf"on in the first {_IMG},? (?:and|but|while|whereas) (?:it is |it's |is )?(?:off|dark|unlit) in the second",
            rf"(?:lit|bright|illuminated) in the first {_IMG},? (?:and|but|while|whereas) (?:it is |it's |is )?(?:dark|unlit|off) in the second",
        ],
        "uncertain": [
            r"uncertain",
            r"unclear",
            r"(?:cannot|can't|can not|unable to|impossible to|not possible to|hard to|difficult to) (?:reliably |really |clearly )?(?:tell|determine|say|decide|be sure|judge|know)",
            r"not (?:sure|certain|clear|obvious)",
            r"ambiguous",
            r"inconclusive",
            r"undetermined",
            r"indeterminate",
            r"unknown",
        ],
    }
)

# A negator right before a match (same clause, at most an article and one word between).
NEGATION_BEFORE = re.compile(
    r"(?:\bnot|n't|\bno|\bnever|\bwithout|\bnor|\bneither|\brather than|\binstead of|\bunlike|"
    r"(?:n't|\bnot) (?:think|believe|say) (?:it|this|that)(?: is|'s)|(?:n't|\bnot) (?:look|seem) like)"
    r"(?: (?:a|an|the|any|really|quite|actually|exactly|just|simply))?(?: [a-z-]+)? ?$"
)

# A correction: what follows replaces what came before ("it's a rocker. actually, a push button").
CORRECTION = WordPattern(
    r"(?:actually|correction|on (?:closer|second) (?:look|inspection|glance)|looking (?:again|more closely|closer)|"
    r"wait|scratch that|i mean|or rather|in fact|in reality|no,|no -|no;)(?![\w])"
)
# The answer says it cannot make the switch out (refused unless it still names a switch type).
CANNOT_TELL = WordPattern(
    r"(?:can't|cannot|can not|couldn't|could not|unable to|not able to|impossible to|hard to) "
    r"(?:really |clearly |reliably )?(?:tell|determine|identify|see|make out|say|describe|distinguish)|"
    r"not (?:enough|sufficient) (?:information|detail)|too (?:dark|blurry|blurred|small|low)|"
    r"(?:i'm |i am )?sorry|no idea|not sure what"
)

# Before/after reading of a lamp answer: a clause's time and the lamp state it reports.
BEFORE_CUE = re.compile(
    rf"\b(?:first {_IMG}|first one|the first\b|before|at first|initially|previously|originally|earlier)\b"
)
AFTER_CUE = re.compile(
    rf"\b(?:second {_IMG}|second one|the second\b|after(?:wards)?|now|then|later|afterwards)\b"
)
STATE_OFF = re.compile(
    r"\b(?:off|dark|darker|unlit|out)\b|(?:\bnot|n't|\bno longer) (?:emitting light|lit|on|glowing|illuminated|bright|shining)\b"
)
STATE_ON = re.compile(r"\b(?:on|lit|bright|brighter|glowing|illuminated|shining|emitting light)\b")
CLAUSE_SPLIT = re.compile(r"[.;!?\n]|,? (?:and|but|while|whereas|although|though) |, ")
