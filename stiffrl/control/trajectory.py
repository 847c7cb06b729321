"""Straight-line reference trajectory x_traj(t) for the descent toward the hole."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, eq=False)
class LinearDescent:
    """Constant-speed motion along a unit direction from a start point, stopping at a limit.

    p(t) = start + direction · min(speed·t, travel), t ≥ 0.

    Attributes:
        start: Start position (3,) [m].
        direction: Unit direction (3,); default −z (down).
        speed_m_s: Speed along the line [m/s], > 0.
        travel_limit_m: Distance after which the point stops [m], or None.
        floor_z: World height [m] at which the point stops (needs a direction with a component
            toward it), or None. With both limits the earlier one applies; with neither the
            motion does not stop.
    """

    start: NDArray[np.float64]
    direction: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    speed_m_s: float = 0.005
    travel_limit_m: float | None = None
    floor_z: float | None = None
    _travel: float = field(init=False, repr=False, default=math.inf)

    def __post_init__(self) -> None:
        start = np.array(self.start, dtype=np.float64)
        direction = np.array(self.direction, dtype=np.float64)
        if start.shape != (3,) or direction.shape != (3,):
            raise ValueError("start and direction must have shape (3,)")
        if not abs(float(np.linalg.norm(direction)) - 1.0) <= 1e-9:
            raise ValueError(f"direction must be a unit vector, got norm {np.linalg.norm(direction):.12g}")
        if not (math.isfinite(self.speed_m_s) and self.speed_m_s > 0.0):
            raise ValueError(f"speed_m_s must be positive, got {self.speed_m_s!r}")
        travel = math.inf
        if self.travel_limit_m is not None:
            if not self.travel_limit_m >= 0.0:
                raise ValueError(f"travel_limit_m must be ≥ 0, got {self.travel_limit_m!r}")
            travel = float(self.travel_limit_m)
        if self.floor_z is not None:
            dz = float(self.floor_z) - float(start[2])
            if dz != 0.0 and direction[2] * dz <= 0.0:
                raise ValueError(
                    f"floor_z {self.floor_z} m is not ahead of the start (z = {start[2]} m) along the "
                    f"direction {direction.tolist()}"
                )
            travel = min(travel, 0.0 if dz == 0.0 else dz / float(direction[2]))
        start.flags.writeable = False
        direction.flags.writeable = False
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "direction", direction)
        object.__setattr__(self, "_travel", travel)
        object.__setattr__(self, "_direction_xyz", tuple(direction.tolist()))
        object.__setattr__(self, "_start_xyz", tuple(start.tolist()))

    @property
    def travel_m(self) -> float:
        """Total travel [m] (inf when unlimited)."""
        return self._travel

    @property
    def duration_s(self) -> float:
        """Time at which the point stops [s] (inf when unlimited)."""
        return self.travel_m / self.speed_m_s

    def position(self, t: float, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Position at time t.

        Args:
            t: Time since the start [s], ≥ 0.
            out: Optional preallocated (3,) float64 array; when given nothing is allocated.

        Returns:
            ``out`` (or a new array) holding p(t) [m].
        """
        if not t >= 0.0:
            raise ValueError(f"t must be ≥ 0, got {t!r}")
        if out is None:
            out = np.empty(3)
        s = min(self.speed_m_s * t, self.travel_m)
        np.multiply(self.direction, s, out=out)
        out += self.start
        return out

    def position_floats(self, t: float) -> tuple[float, float, float]:
        """:meth:`position` as three floats (the 1 kHz loop; the same arithmetic, no array)."""
        s = min(self.speed_m_s * t, self._travel)
        (d0, d1, d2), (s0, s1, s2) = self._direction_xyz, self._start_xyz
        return d0 * s + s0, d1 * s + s1, d2 * s + s2

    def velocity(self, t: float, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Velocity at time t [m/s] (zero once stopped)."""
        if out is None:
            out = np.empty(3)
        moving = 0.0 <= t < self.duration_s
        np.multiply(self.direction, self.speed_m_s if moving else 0.0, out=out)
        return out
