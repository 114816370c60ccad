#!/usr/bin/env bash
# A throwaway venv with ultralytics, ONLY for benchmarks/detect.py's side-by-side baseline:
#   bash scripts/make_ultralytics_env.sh /tmp/ulenv
#   python benchmarks/detect.py --ultralytics-python /tmp/ulenv/bin/python
# spotlight never depends on or imports ultralytics; this venv is separate from .venv and is never
# used by the library or its tests. Same torch as the project (2.13.0 CPU); torchvision is
# installed without dependencies only for its metadata (the worker stubs its NMS, as the anchor did).
set -euo pipefail
dest="${1:?usage: make_ultralytics_env.sh DEST}"
"${PYTHON:-python3.11}" -m venv "$dest"
"$dest/bin/python" -m pip install -q torch==2.13.0 numpy opencv-python-headless pyyaml pillow \
    matplotlib scipy psutil polars requests
"$dest/bin/python" -m pip install -q --no-deps ultralytics==8.4.190 ultralytics-thop torchvision
echo "ultralytics baseline env: $dest/bin/python"
