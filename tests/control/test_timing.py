"""Rates are derived from the base period; a mismatch is an error."""

from __future__ import annotations

import numpy as np
import pytest

from stiffrl.control.timing import ticks_per


@pytest.mark.parametrize(
    ("period", "base", "n"),
    [(0.02, 0.001, 20), (0.001, 0.001, 1), (0.005, 0.001, 5), (0.002, 0.001, 2), (1.0, 0.001, 1000)],
)
def test_whole_multiples(period: float, base: float, n: int) -> None:
    assert ticks_per(period, base) == n


def test_decimal_round_off_is_accepted() -> None:
    # 0.1 + 0.2 = 0.30000000000000004; divided by 0.1 gives 3.0000000000000004.
    assert ticks_per(0.1 + 0.2, 0.1) == 3
    assert ticks_per(float(np.float64(0.02)), 0.001) == 20


@pytest.mark.parametrize(("period", "base"), [(0.0025, 0.001), (0.0005, 0.001), (0.02 * (1 + 1e-7), 0.001)])
def test_non_multiples_raise(period: float, base: float) -> None:
    with pytest.raises(ValueError, match="not a whole multiple"):
        ticks_per(period, base)


@pytest.mark.parametrize(
    ("period", "base"), [(0.0, 0.001), (-0.02, 0.001), (0.02, 0.0), (float("nan"), 0.001)]
)
def test_non_positive_raise(period: float, base: float) -> None:
    with pytest.raises(ValueError, match="positive"):
        ticks_per(period, base)
