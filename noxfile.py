"""Developer sessions. They run in the current environment (``.venv``): ``.venv/bin/python -m nox -s tests``."""

from __future__ import annotations

import sys

import nox

nox.options.default_venv_backend = "none"
nox.options.sessions = ["lint", "typecheck", "tests"]

PY = sys.executable
CODE = ["src", "tests", "benchmarks", "examples", "noxfile.py"]


@nox.session
def lint(session: nox.Session) -> None:
    """ruff check and ruff format --check."""
    session.run(PY, "-m", "ruff", "check", *CODE)
    session.run(PY, "-m", "ruff", "format", "--check", *CODE)


@nox.session
def typecheck(session: nox.Session) -> None:
    """mypy --strict on src/."""
    session.run(PY, "-m", "mypy", "src")


@nox.session
def tests(session: nox.Session) -> None:
    """The test suite with coverage (pass pytest arguments after --)."""
    session.run(
        PY, "-m", "pytest", "--cov=spotlight", "--cov-report=term:skip-covered", *session.posargs
    )


@nox.session
def docs(session: nox.Session) -> None:
    """Build the mkdocs site strictly (needs the `docs` extra)."""
    session.run(PY, "-m", "mkdocs", "build", "--strict")


@nox.session
def notebooks(session: nox.Session) -> None:
    """Execute the example notebooks with nbmake."""
    session.run(PY, "-m", "pytest", "--nbmake", "examples", "-p", "no:dash", "-o", "addopts=")


@nox.session
def bench(session: nox.Session) -> None:
    """Run the benchmarks (all, or the names given after --)."""
    session.run(PY, "benchmarks/run.py", *session.posargs)
