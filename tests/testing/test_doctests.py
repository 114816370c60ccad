"""The examples in spotlight.testing's docstrings run and say what they show."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import spotlight.testing

MODULES = ["spotlight.testing"] + [
    f"spotlight.testing.{m.name}" for m in pkgutil.iter_modules(spotlight.testing.__path__)
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
