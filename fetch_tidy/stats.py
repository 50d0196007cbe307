"""Rates with their uncertainty: every success rate the project reports comes with its count and a 95 % interval."""

from __future__ import annotations

import math
from dataclasses import dataclass


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval (95 % by default) of a rate of ``successes`` in ``n`` trials
    ((0, 1) when ``n`` is 0: nothing is known)."""
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"{successes} successes in {n} trials; need 0 <= successes <= n")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Rate:
    """``successes`` of ``n``, with its 95 % Wilson interval."""

    successes: int
    n: int

    @property
    def value(self) -> float:
        return self.successes / self.n if self.n else float("nan")

    @property
    def interval(self) -> tuple[float, float]:
        return wilson(self.successes, self.n)

    def as_dict(self) -> dict[str, float | int | list[float]]:
        """JSON form: ``{"rate", "successes", "n", "ci95": [lo, hi]}``."""
        lo, hi = self.interval
        return {"rate": self.value, "successes": self.successes, "n": self.n, "ci95": [round(lo, 4), round(hi, 4)]}

    def format(self, digits: int = 0) -> str:
        """E.g. ``"98 % (196/200; 95 % CI 95-99 %)"``, percentages with ``digits`` decimals."""
        lo, hi = self.interval
        d = digits
        return f"{100 * self.value:.{d}f} % ({self.successes}/{self.n}; 95 % CI {100 * lo:.{d}f}-{100 * hi:.{d}f} %)"

    def __str__(self) -> str:
        return self.format()
