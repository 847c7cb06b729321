"""Unit scaling between SI (used everywhere outside ``stiffrl.sim``) and the simulator's units.

Bullet's collision margin and contact thresholds are absolute numbers in whatever length unit the
world uses, so the world may be built in millimetres (``length_scale = 1000``) to keep them far below
a 20 µm clearance. Masses stay in kilograms and time in seconds; every other quantity scales with the
power of length it carries. Only ``stiffrl.sim`` ever sees simulator units.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Units:
    """Conversion factors from SI to simulator units for a world of length unit ``1/length_scale`` m.

    :param length_scale: simulator length units per metre (1.0: metres, 1000.0: millimetres).
    """

    length_scale: float = 1.0

    @property
    def length(self) -> float:
        """Factor for lengths, positions, linear velocities and accelerations (m → sim)."""
        return self.length_scale

    @property
    def force(self) -> float:
        """Factor for forces (kg·m/s² → kg·unit/s²)."""
        return self.length_scale

    @property
    def torque(self) -> float:
        """Factor for torques and moments (kg·m²/s² → kg·unit²/s²)."""
        return self.length_scale**2

    @property
    def inertia(self) -> float:
        """Factor for moments of inertia (kg·m² → kg·unit²)."""
        return self.length_scale**2

    @property
    def linear_stiffness(self) -> float:
        """Factor for N/m stiffness: force per length, so scale-free."""
        return 1.0

    @property
    def angular_stiffness(self) -> float:
        """Factor for Nm/rad stiffness (a torque per radian)."""
        return self.length_scale**2


SI = Units(1.0)
MILLIMETRE = Units(1000.0)
