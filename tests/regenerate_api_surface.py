"""Rewrite tests/data/api_surface.json from the installed package (run when the public API changes on purpose)."""

from __future__ import annotations

import importlib
import json

from test_package import API_SURFACE, _public_modules


def main() -> None:
    surface = {
        name: sorted(getattr(importlib.import_module(name), "__all__", []))
        for name in _public_modules()
    }
    API_SURFACE.write_text(json.dumps(surface, indent=1) + "\n")
    print(
        f"wrote {API_SURFACE} ({sum(map(len, surface.values()))} names in {len(surface)} modules)"
    )


if __name__ == "__main__":
    main()
