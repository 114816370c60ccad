"""spotlight.testing.switch_image: deterministic, valid truth, bad input named, light import."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from spotlight.errors import InvalidInputError
from spotlight.testing import switch_image
from spotlight.testing._plates import KINDS, MATERIALS
from spotlight.testing._walls import BACKGROUNDS


def test_same_seed_same_bytes_other_seed_other_image() -> None:
    a, box_a, aff_a = switch_image(seed=11, size=(120, 160))
    b, box_b, aff_b = switch_image(seed=11, size=(120, 160))
    assert a.tobytes() == b.tobytes() and box_a == box_b and aff_a == aff_b
    c, _, _ = switch_image(seed=12, size=(120, 160))
    assert c.tobytes() != a.tobytes()


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_gives_a_plate_inside_the_image(kind: str) -> None:
    rgb, box, aff = switch_image(kind=kind, size=(150, 200), seed=3)
    assert rgb.shape == (150, 200, 3) and rgb.dtype == np.uint8
    assert 0 <= box.x1 < box.x2 <= 200 and 0 <= box.y1 < box.y2 <= 150
    assert min(box.width, box.height) >= 0.1 * 150
    expected = {"push": "push_button", "knob": "rotary", "dimmer": "rotary"}.get(kind, kind)
    assert aff.switch_type == expected


@pytest.mark.parametrize("background", sorted(BACKGROUNDS))
@pytest.mark.parametrize("material", ["white", "clear"])
def test_backgrounds_and_materials_render(background: str, material: str) -> None:
    rgb, box, _ = switch_image(background=background, material=material, size=96, seed=1)
    assert rgb.shape == (96, 96, 3)
    assert float(rgb.std()) > 1.0  # a texture, not a flat fill


@pytest.mark.parametrize("gangs", [1, 2, 3])
def test_gangs_are_the_button_count(gangs: int) -> None:
    _, _, aff = switch_image(kind="rocker", gangs=gangs, seed=5, size=96)
    assert aff.button_count == gangs
    assert (aff.arrangement == "single") == (gangs == 1)


def test_box_follows_the_plate() -> None:
    # a black plate on a white wall: the box's inside is darker than a ring around it
    rgb, box, _ = switch_image(material="black", background="plaster", size=(200, 260), seed=8)
    grey = rgb.mean(axis=2)
    x1, y1, x2, y2 = (round(v) for v in box.xyxy())
    inside = grey[y1 + 3 : y2 - 3, x1 + 3 : x2 - 3].mean()
    ring = np.concatenate(
        [grey[max(y1 - 6, 0) : y1 - 2, x1:x2].ravel(), grey[y2 + 2 : y2 + 6, x1:x2].ravel()]
    )
    assert ring.size and inside < ring.mean() - 30


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"kind": "slider"}, "kind"),
        ({"kind": 3}, "kind"),
        ({"size": -5}, "size"),
        ({"size": (10, 10)}, "size"),
        ({"size": (100, 100, 3)}, "size"),
        ({"size": 100.0}, "size"),
        ({"background": "glass"}, "background"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"gangs": 4}, "gangs"),
        ({"gangs": 0}, "gangs"),
        ({"material": "gold"}, "material"),
    ],
)
def test_impossible_parameters_name_the_argument(kwargs: dict[str, object], argument: str) -> None:
    with pytest.raises(InvalidInputError) as info:
        switch_image(**kwargs)  # type: ignore[arg-type]
    assert info.value.argument == argument


def test_materials_listed() -> None:
    assert {"white", "cream", "black", "metal", "clear"} <= set(MATERIALS)


def test_import_is_light() -> None:
    code = (
        "import sys, spotlight.testing\n"
        "heavy = [m for m in ('torch', 'open3d', 'spotlight.sim') if m in sys.modules]\n"
        "print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
