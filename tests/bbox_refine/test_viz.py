from __future__ import annotations

import numpy as np
import pytest

from spotlight.bbox_refine import RefineConfig, refine_bbox
from spotlight.errors import InvalidInputError
from spotlight.types import BBox

from .conftest import PlateFactory


@pytest.mark.parametrize("method", ["distance", "edges", "paper"])
def test_plot_refinement_three_panels(plate: PlateFactory, method: str) -> None:
    from spotlight.viz import plot_refinement

    img, truth = plate()
    res = refine_bbox(img, BBox(*(truth.xyxy() + 5.0)), config=RefineConfig(method=method))  # type: ignore[arg-type]
    fig = plot_refinement(img, res, truth=truth)
    try:
        axes = fig.axes
        assert len(axes) == 4  # three panels and the colour bar
        assert len(axes[0].patches) == 3 and len(axes[2].patches) == 3
        assert method in fig._suptitle.get_text()
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_plot_refinement_rejects_bad_input(plate: PlateFactory) -> None:
    from spotlight.viz import plot_refinement

    img, truth = plate()
    with pytest.raises(InvalidInputError) as err:
        plot_refinement(img, object())  # type: ignore[arg-type]
    assert err.value.argument == "result"
    res = refine_bbox(img, truth)
    with pytest.raises(InvalidInputError) as err:
        plot_refinement(np.zeros((4, 4), np.float32), res)
    assert err.value.argument == "image"
