#!/usr/bin/env bash
# The test suite: lint, format, types, then pytest with coverage. Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
[ -x "$PY" ] || { echo "no .venv: run 'bash scripts/setup.sh' first" >&2; exit 2; }
echo "== ruff check"; "$PY" -m ruff check src tests benchmarks examples noxfile.py
echo "== ruff format --check"; "$PY" -m ruff format --check src tests benchmarks examples noxfile.py
echo "== mypy --strict src"; "$PY" -m mypy src
echo "== pytest"
set +e
"$PY" -m pytest --cov=spotlight --cov-report=term:skip-covered -q "$@"
rc=$?
set -e
# pytest exits 5 when it collected nothing: that is a failure here.
[ "$rc" -eq 5 ] && { echo "pytest collected no tests" >&2; exit 1; }
[ "$rc" -eq 0 ] || exit "$rc"
echo "== example notebooks (nbmake)"
"$PY" -m pytest --nbmake examples -p no:dash -p no:cacheprovider -o addopts="" -q
echo "== docs (mkdocs build --strict)"
site=$(mktemp -d)
NO_MKDOCS_2_WARNING=1 "$PY" -m mkdocs build --strict -q -d "$site"
rm -rf "$site"
