"""One error contract: readers of outside data raise only ``SpotlightError`` subclasses, or succeed.

Drives the scene-graph JSON reader (``SceneGraph.from_json`` / ``from_dict``), the answer cache's
reader and the two VLM answer parsers with mutations of *real* inputs: graphs written by
``spotlight.sim.initial_scene_graph(...).to_json``, cache records written by
``CachedVLMClient.store``, and answers of the kinds the parser tests use. Deterministic under
``CI=true`` (the ``ci`` hypothesis profile of ``tests/conftest.py``); under a minute in all.
"""

from __future__ import annotations

import functools
import json
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import spotlight as sl
from spotlight.affordance import CachedVLMClient, parse_affordance, parse_state_change
from spotlight.affordance._parse import MAX_ANSWER_CHARS
from spotlight.errors import InvalidInputError, SpotlightError, VLMError, VLMResponseError
from spotlight.testing import ScriptedVLM

FUZZ = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# -- real inputs -------------------------------------------------------------------------------------
ANSWERS = [
    "push button switch, double, buttons side-by-side, top/bot push",
    "rotating switch, single, none, no symbols present",
    '{"switch_type": "push_button", "button_count": 2, "arrangement": "side_by_side", "symbol_hint": "none"}',
    '```json\n{"button type": "rocker", "number of buttons": 1, "symbols": "top/bottom"}\n```',
    "button type: push button switch\nbutton count: two\nbutton position: stacked\nsymbols: none",
    "This is a single rocker switch with no symbols; press the top or bottom half.",
    "It's not a switch, it is a power socket.",
    "The lamp was off in the first image and is on in the second. Final answer: off to on",
    '{"change": "on_to_off"}',
    "Verdict: no change",
    "Option 3",
    "I cannot tell whether the lamp changed.",
]
TOKENS = [
    "{",
    "}",
    "[",
    "]",
    '"',
    "'",
    "`",
    "```",
    "```json\n",
    ":",
    ",",
    ".",
    "\n",
    " ",
    "\t",
    "not ",
    "no ",
    "two ",
    "button",
    "switch",
    "on",
    "off",
    "answer: ",
    "option 1",
    "(",
    ")",
    "\x00",
    "\ud800",
    "\u2192",
    "\ufeff",
    '{"a": ',
    "9" * 5000,
    "[" * 3000,
    "{" * 1500,
    '{"change": ' * 800,
    "push button switch " * 300,
    "\n" * 3000,
    ". " * 2000,
    "a" * 4000,
    " " * 4000,
]
_BYTE_TOKENS = [
    b"\xff",
    b"\xfe\xff",
    b"\xff\xfe",
    b"\xef\xbb\xbf",
    b"\x00",
    b"\xc3",
    b"{",
    b"}",
    b"[",
    b"]",
    b'"',
    b",",
    b":",
    b"null",
    b"true",
    b"NaN",
    b"-Infinity",
    b"1e999",
    b"-0",
    b"9" * 5000,
    b"[" * 5000,
    b'{"a":' * 3000,
    b"\\ud800",
    b'"\\u0000"',
]


@functools.lru_cache(maxsize=1)
def _graph_bytes() -> bytes:
    world = sl.sim.make_world("apartment", seed=0)
    graph = sl.sim.initial_scene_graph(world, seed=0)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "graph.json"
        graph.to_json(path)
        return path.read_bytes()


def _ops(tokens: Sequence[Any]) -> st.SearchStrategy[list[tuple[float, str, Any]]]:
    """Edits: (where as a fraction of the length, insert / delete / replace / repeat, token)."""
    return st.lists(
        st.tuples(
            st.floats(0, 1),
            st.sampled_from(["insert", "delete", "replace", "repeat", "truncate"]),
            st.sampled_from(tokens),
        ),
        min_size=1,
        max_size=6,
    )


def _error(fn: Any, *args: Any) -> SpotlightError | None:
    """The ``SpotlightError`` that ``fn(*args)`` raises, or None; anything else propagates."""
    try:
        fn(*args)
    except SpotlightError as exc:
        return exc
    return None


def _apply(data: Any, ops: list[tuple[float, str, Any]]) -> Any:
    for where, op, token in ops:
        i = int(where * len(data))
        if op == "insert":
            data = data[:i] + token + data[i:]
        elif op == "delete":
            data = data[:i] + data[i + len(token) :]
        elif op == "replace":
            data = data[:i] + token + data[i + len(token) :]
        elif op == "repeat":
            data = data[:i] + data[i : i + 8] * 50 + data[i:]
        else:
            data = data[:i]
    return data


# -- scene-graph JSON ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def graph_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("graphs")


def test_real_graph_round_trips(graph_dir: Path) -> None:
    path = graph_dir / "real.json"
    path.write_bytes(_graph_bytes())
    graph = sl.SceneGraph.from_json(path)
    assert len(graph) > 5


@FUZZ
@given(ops=_ops(_BYTE_TOKENS))
def test_mutated_graph_files_raise_only_spotlight_errors(
    graph_dir: Path, ops: list[tuple[float, str, Any]]
) -> None:
    path = graph_dir / "mutated.json"
    path.write_bytes(_apply(_graph_bytes(), ops))
    err = _error(sl.SceneGraph.from_json, path)
    assert err is None or (isinstance(err, InvalidInputError) and err.argument == "path")


_JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats()
    | st.text(max_size=6),
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=8), c, max_size=3),
    max_leaves=8,
)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:3]):
            out += _paths(v, (*prefix, i))
    return out


@FUZZ
@given(data=st.data())
def test_mutated_graph_documents_raise_only_invalid_input(data: st.DataObject) -> None:
    doc = json.loads(_graph_bytes())
    for _ in range(data.draw(st.integers(1, 3))):
        paths = _paths(doc)
        where = data.draw(st.sampled_from(paths[1:]))
        parent = doc
        for key in where[:-1]:
            parent = parent[key]
        parent[where[-1]] = data.draw(_JSON)
    err = _error(sl.SceneGraph.from_dict, doc)
    assert err is None or isinstance(err, InvalidInputError)


# -- answer cache ----------------------------------------------------------------------------------------


_IMAGE = [np.zeros((4, 4, 3), np.uint8)]
_SCHEMA = sl.affordance.StateChange.json_schema()


@FUZZ
@given(ops=_ops(_BYTE_TOKENS), schema=st.sampled_from([None, _SCHEMA]))
def test_mutated_cache_records_are_misses_never_crashes(
    tmp_path_factory: pytest.TempPathFactory,
    ops: list[tuple[float, str, Any]],
    schema: dict[str, Any] | None,
) -> None:
    root = tmp_path_factory.mktemp("cache")
    cache = CachedVLMClient(
        ScriptedVLM(['{"change": "no_change"}'], repeat_last=True, model="fuzz"), root
    )
    path = cache.store("p", _IMAGE, '{"change": "on_to_off"}', schema=schema)
    path.write_bytes(_apply(path.read_bytes(), ops))
    hit = cache.lookup("p", _IMAGE, schema=schema)
    assert hit is None or isinstance(hit, str)
    assert cache.complete("p", _IMAGE, schema=schema) in (hit, '{"change": "no_change"}')
    replay = CachedVLMClient(None, root, mode="replay", model="fuzz")
    err = _error(lambda: replay.complete("p", _IMAGE, schema=schema))
    assert err is None or isinstance(err, VLMError)


def test_cache_record_for_another_request_or_off_schema_is_not_served(tmp_path: Path) -> None:
    cache = CachedVLMClient(
        ScriptedVLM(['{"change": "no_change"}'], repeat_last=True, model="fuzz"), tmp_path
    )
    path = cache.store("p", _IMAGE, '{"change": "on_to_off"}', schema=_SCHEMA)
    assert cache.lookup("p", _IMAGE, schema=_SCHEMA) == '{"change": "on_to_off"}'
    record = json.loads(path.read_text())
    for answer in (
        '{"change": "sideways"}',
        '{"change": 1}',
        "on to off",
        '{"change": "on_to_off", "x": 1}',
    ):
        path.write_text(json.dumps({**record, "answer": answer}))
        assert cache.lookup("p", _IMAGE, schema=_SCHEMA) is None, answer
    path.write_text(json.dumps({**record, "key": "0" * 64}))
    assert cache.lookup("p", _IMAGE, schema=_SCHEMA) is None
    path.write_text(json.dumps({**record, "answer": "x" * (MAX_ANSWER_CHARS + 1)}))
    assert cache.lookup("p", _IMAGE, schema=_SCHEMA) is None
    path.write_text('{"answer": ' * 100_000 + '"a"' + "}" * 100_000)
    assert cache.lookup("p", _IMAGE, schema=_SCHEMA) is None
    assert cache.complete("p", _IMAGE, schema=_SCHEMA) == '{"change": "no_change"}'


def test_cache_folder_problems_are_typed(tmp_path: Path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(InvalidInputError) as err:
        CachedVLMClient(
            ScriptedVLM(['{"change": "no_change"}'], repeat_last=True, model="fuzz"), a_file
        )
    assert err.value.argument == "directory"
    with pytest.raises(InvalidInputError) as err:
        CachedVLMClient(
            ScriptedVLM(['{"change": "no_change"}'], repeat_last=True, model="fuzz"),
            a_file / "below",
        )
    assert err.value.argument == "directory"
    cache = CachedVLMClient(
        ScriptedVLM(['{"change": "no_change"}'], repeat_last=True, model="fuzz"), tmp_path / "cache"
    )
    path = cache.store("p", _IMAGE, "x")
    path.unlink()
    path.mkdir()  # a folder where the record belongs
    assert cache.lookup("p", _IMAGE) is None
    with pytest.raises(InvalidInputError) as err:
        cache.complete("p", _IMAGE)
    assert err.value.argument == "directory"


def test_cache_stores_any_str(tmp_path: Path) -> None:
    cache = CachedVLMClient(
        ScriptedVLM(['{"change": "no_change"}'], repeat_last=True, model="fuzz"), tmp_path
    )
    cache.store("p\ud800", _IMAGE, "answer \udfff")
    assert cache.lookup("p\ud800", _IMAGE) == "answer \udfff"


# -- parsers ------------------------------------------------------------------------------------------------
@FUZZ
@given(answer=st.sampled_from(ANSWERS), ops=_ops(TOKENS))
def test_mutated_answers_raise_only_vlm_response_errors(
    answer: str, ops: list[tuple[float, str, Any]]
) -> None:
    text = _apply(answer, ops)
    for parse in (parse_affordance, parse_state_change):
        err = _error(parse, text)
        assert err is None or (isinstance(err, VLMResponseError) and err.raw == text)


@settings(max_examples=60, deadline=None)
@given(text=st.text(max_size=200))
def test_arbitrary_text_raises_only_vlm_response_errors(text: str) -> None:
    for parse in (parse_affordance, parse_state_change):
        err = _error(parse, text)
        assert err is None or isinstance(err, VLMResponseError)


@pytest.mark.parametrize("parse", [parse_affordance, parse_state_change])
def test_answer_over_the_limit_is_refused_before_parsing(parse: Any) -> None:
    good = ANSWERS[2] if parse is parse_affordance else ANSWERS[8]
    parse(good + " " * (MAX_ANSWER_CHARS - len(good)))  # at the limit: parsed
    with pytest.raises(VLMResponseError, match="MAX_ANSWER_CHARS") as err:
        parse(good + " " * (MAX_ANSWER_CHARS - len(good) + 1))
    assert err.value.raw is not None and len(err.value.raw) == MAX_ANSWER_CHARS + 1


# -- numeric arguments ---------------------------------------------------------------------------------------
def test_detect_imgsz_has_an_upper_bound_checked_before_allocation() -> None:
    from spotlight.detect import YoloDetector
    from spotlight.detect._base import MAX_IMGSZ

    det = YoloDetector.from_config("n", nc=1, names=["switch"], seed=0)
    rgb = np.zeros((32, 32, 3), np.uint8)
    for imgsz in (100_000, (64, MAX_IMGSZ + 1)):
        with pytest.raises(InvalidInputError, match="MAX_IMGSZ") as err:
            det.detect(rgb, imgsz=imgsz)
        assert err.value.argument == "imgsz"
