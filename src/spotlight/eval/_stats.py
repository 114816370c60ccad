"""Confidence intervals of a success rate."""

from __future__ import annotations

import math

from spotlight.errors import InvalidInputError

__all__ = ["normal_interval", "wilson_interval"]

Z95 = 1.959963984540054


def _check(successes: int, n: int) -> None:
    if n <= 0 or not 0 <= successes <= n:
        raise InvalidInputError(
            f"successes/n: need 0 <= successes <= n and n > 0, got {successes}/{n}", argument="n"
        )


def normal_interval(successes: int, n: int, *, z: float = Z95) -> tuple[float, float]:
    """The normal-approximation (Wald) interval ``p ± z·sqrt(p(1-p)/n)``, clipped to [0, 1] (the paper's)."""
    _check(successes, n)
    p = successes / n
    half = z * math.sqrt(p * (1 - p) / n)
    return (max(0.0, p - half), min(1.0, p + half))


def wilson_interval(successes: int, n: int, *, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval; well-behaved near 0 and 1, unlike the normal approximation."""
    _check(successes, n)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))
