"""Synthetic inputs with their truth, for unit tests of code built on spotlight.

* :func:`switch_image` — a photograph-like RGB image of a switch plate on a wall, with the
  plate's box and the :class:`~spotlight.affordance.SwitchAffordance` it shows. Drawn by its
  own generator (procedural walls, plates, tilt, shadow, blur, noise, JPEG), independent of
  :mod:`spotlight.sim`, so it tests code on images the simulator did not make.

Importing this module loads neither torch, open3d nor the simulator.

Example:
    >>> from spotlight.testing import switch_image
    >>> rgb, box, affordance = switch_image(kind="rocker", size=(240, 320), seed=3)
    >>> rgb.shape, rgb.dtype.name
    ((240, 320, 3), 'uint8')
"""

from __future__ import annotations

from spotlight.testing._switch_image import switch_image

__all__ = ["switch_image"]
