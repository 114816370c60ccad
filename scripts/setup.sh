#!/usr/bin/env bash
# Create .venv with everything the tests need. Idempotent; safe to rerun.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ldconfig -p | grep -q 'libusb-1.0.so.0'; then
    apt-get update -qq && apt-get install -y -qq libusb-1.0-0 >/dev/null
fi
[ -x .venv/bin/python ] || "${PYTHON:-python3.11}" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# torch first, pinned to the CPU build, so the project's range never pulls a CUDA build.
.venv/bin/python -c "import torch" 2>/dev/null || .venv/bin/python -m pip install -q "torch==2.13.0"
.venv/bin/python -m pip install -q -e ".[dev,docs]"
