"""Rate bookkeeping: every period in the system is a whole number of base ticks.

The controller runs at 1 ms; the admittance model and the agent run at whole multiples of it.
A period that does not divide is a configuration error, never a rounding (STYLE habit 3).
"""

from __future__ import annotations

import math
import numbers

#: Relative tolerance on ``period_s / base_s`` being an integer; absorbs decimal round-off such as
#: 0.02 / 0.001 = 20.000000000000004 but nothing a user could mean.
RELATIVE_TOLERANCE = 1e-9


def ticks_per(period_s: float, base_s: float) -> int:
    """Number of base ticks in one period.

    Args:
        period_s: The slower period [s], e.g. the agent period 0.02.
        base_s: The base period [s], e.g. the controller period 0.001.

    Returns:
        The integer n ≥ 1 with period_s = n·base_s.

    Raises:
        ValueError: If either period is not a positive finite number, or if period_s is not a whole
            multiple of base_s within a relative tolerance of 1e-9.
    """
    for label, value in (("period_s", period_s), ("base_s", base_s)):
        is_number = isinstance(value, numbers.Real) and not isinstance(value, bool)
        if not is_number or not math.isfinite(value) or value <= 0.0:
            raise ValueError(f"{label} must be a positive finite number of seconds, got {value!r}")
    ratio = period_s / base_s
    n = round(ratio)
    if n < 1 or abs(period_s - n * base_s) > RELATIVE_TOLERANCE * period_s:
        raise ValueError(
            f"period {period_s!r} s is not a whole multiple of the base period {base_s!r} s "
            f"(ratio {ratio:.12g}); choose a period that is n × {base_s!r} s"
        )
    return int(n)
