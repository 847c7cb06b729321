"""The task schema: every number a run depends on comes from a validated task file.

A task file is YAML. :func:`load_task` is the only function in stiffrl that reads YAML task files
(:func:`load_design_spec` reads stiffness-design specs through the same reader). Every model is
``frozen`` and ``extra="forbid"``: an unknown key is an error naming its path, never silently
ignored.

Units follow the field names (``_mm``, ``_um``, ``_ms``, ``_deg``); where a name carries no unit the
value is SI. Conversion helpers on the models return SI.

Variants: a task file may say ``extends: other.yaml`` (a path relative to the file). The base is
loaded first and this file's mappings are merged into it key by key; lists and scalars replace; a
stiffness matrix entry (``stiffness.matrices.<name>``) is replaced whole.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Names of the six task-space axes, the row/column order of every 6×6 matrix."""

# Tolerance for "a whole multiple" of the controller period (relative).
_PERIOD_TOL = 1e-9


class TaskError(ValueError):
    """A task or spec file that cannot be used; ``str()`` is the one line shown to the user."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
Vec2 = tuple[FiniteFloat, FiniteFloat]


def _six(value: Any, what: str) -> tuple[float, ...]:
    """Accept a scalar (same on all six axes) or a list of six."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (float(value),) * 6
    if isinstance(value, list | tuple) and len(value) == 6:
        return tuple(value)
    raise ValueError(f"{what} must be a number or a list of 6 numbers")


# --------------------------------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------------------------------
class PegInHoleGeometry(_Model):
    """A cylindrical peg and a cylindrical hole (a regular N-gon of flat walls in the simulator)."""

    kind: Literal["peg_in_hole"] = "peg_in_hole"
    peg_diameter_mm: PositiveFloat
    hole_diameter_mm: PositiveFloat | None = None
    clearance_um: FiniteFloat | None = Field(
        None, description="hole minus peg diameter; negative means interference"
    )
    peg_length_mm: PositiveFloat = 40.0
    peg_mass_kg: PositiveFloat = 0.1
    peg_tip_chamfer_mm: NonNegFloat = 0.0
    peg_collision: Literal["compound", "hull"] = Field(
        "compound",
        description=(
            "a chamfered peg's collision shape: compound = an exact cylinder primitive + a chamfer hull "
            "(their internal caps meet at the chamfer's end, where the bore's rim can catch; README "
            "'Penetration'); hull = one convex hull of chamfer and cylinder (peg_hull_vertices per ring, "
            "radius set so the polygon's area is the circle's)"
        ),
    )
    peg_hull_vertices: int = Field(192, ge=24, le=1024)
    peg_chamfer_vertices: int = Field(
        96,
        ge=8,
        le=1024,
        description=(
            "vertices per ring of the compound peg's chamfer hull (its tip face and its top circle); "
            "the polygon's flats lie r(1 − cos(π/n)) inside the circle (96: 2.7 µm at r = 5 mm)"
        ),
    )
    hole_edge_chamfer_mm: NonNegFloat = 0.0
    hole_depth_mm: PositiveFloat = 20.0
    hole_wall_mm: PositiveFloat = 12.0
    hole_sides: int = Field(16, ge=8, le=256)
    hole_position_m: Vec3 = (0.35, 0.0, 0.10)
    friction: NonNegFloat = 0.3

    @model_validator(mode="after")
    def _diameters(self) -> PegInHoleGeometry:
        if self.hole_diameter_mm is None and self.clearance_um is None:
            raise ValueError("give hole_diameter_mm or clearance_um")
        if self.hole_diameter_mm is not None and self.clearance_um is not None:
            implied = (self.hole_diameter_mm - self.peg_diameter_mm) * 1e3
            if abs(implied - self.clearance_um) > 1e-6:
                raise ValueError(
                    f"clearance_um {self.clearance_um} disagrees with the diameters "
                    f"(hole − peg = {implied:.6g} µm); give one of them"
                )
        if self.peg_tip_chamfer_mm >= self.peg_diameter_mm / 2:
            raise ValueError("peg_tip_chamfer_mm must be smaller than the peg radius")
        if self.hole_diam_m <= 0:
            raise ValueError("the hole diameter implied by clearance_um is not positive")
        return self

    @property
    def hole_diam_m(self) -> float:
        """Hole diameter in metres."""
        if self.hole_diameter_mm is not None:
            return self.hole_diameter_mm * 1e-3
        return self.peg_diameter_mm * 1e-3 + (self.clearance_um or 0.0) * 1e-6

    @property
    def clearance_m(self) -> float:
        """Diametral clearance hole − peg in metres (negative: interference)."""
        return self.hole_diam_m - self.peg_diameter_mm * 1e-3


class GearGeometry(_Model):
    """A grasped spur gear with a bore going onto a fixed shaft, meshing with fixed gears."""

    kind: Literal["gear"] = "gear"
    module_mm: PositiveFloat = 2.0
    teeth: int = Field(20, ge=6)
    face_width_mm: PositiveFloat = 10.0
    backlash_mm: NonNegFloat = 0.1
    tooth_end_chamfer_mm: NonNegFloat = 0.2
    gear_mass_kg: PositiveFloat = 0.1
    bore_diameter_mm: PositiveFloat = 10.07
    bore_segments: int = Field(16, ge=8, le=64)
    shaft_diameter_mm: PositiveFloat = 10.05
    shaft_tip_chamfer_mm: NonNegFloat = 0.5
    shaft_height_above_gears_mm: FiniteFloat = 3.0
    shaft_position_m: Vec3 = (0.35, 0.0, 0.10)
    fixed_gear_teeth: int = Field(20, ge=6)
    fixed_gear_offsets_mm: list[Vec2] = [(-40.0, 0.0), (40.0, 0.0)]
    fixed_gear_phase_range_deg: NonNegFloat = 9.0
    friction: NonNegFloat = 0.3

    @model_validator(mode="after")
    def _fit(self) -> GearGeometry:
        if self.shaft_diameter_mm >= self.bore_diameter_mm + 0.1:
            raise ValueError("shaft_diameter_mm is far larger than bore_diameter_mm")
        root = self.module_mm * (self.teeth - 2.5) / 2
        if self.bore_diameter_mm / 2 >= root:
            raise ValueError("the bore is larger than the gear's root circle")
        centre = self.module_mm * (self.teeth + self.fixed_gear_teeth) / 2
        for dx, dy in self.fixed_gear_offsets_mm:
            if abs(math.hypot(dx, dy) - centre) > 1e-3:
                raise ValueError(
                    f"fixed_gear_offsets_mm ({dx:g}, {dy:g}) is {math.hypot(dx, dy):.4g} mm from the shaft; "
                    f"gears mesh at the centre distance module × (teeth + fixed_gear_teeth)/2 = {centre:g} mm"
                )
        if not self.fixed_gear_offsets_mm:
            raise ValueError("fixed_gear_offsets_mm: at least one fixed gear is needed")
        if self.shaft_tip_chamfer_mm >= self.shaft_diameter_mm / 2:
            raise ValueError("shaft_tip_chamfer_mm must be smaller than the shaft radius")
        if self.shaft_height_above_gears_mm <= self.shaft_tip_chamfer_mm:
            raise ValueError(
                "shaft_height_above_gears_mm must exceed shaft_tip_chamfer_mm: the bore must be on the "
                "shaft before the teeth meet"
            )
        return self

    @property
    def clearance_m(self) -> float:
        """Diametral clearance bore − shaft in metres."""
        return (self.bore_diameter_mm - self.shaft_diameter_mm) * 1e-3


Geometry = Annotated[PegInHoleGeometry | GearGeometry, Field(discriminator="kind")]


# --------------------------------------------------------------------------------------------------
# physics, robot, grasp, sensor
# --------------------------------------------------------------------------------------------------
class SurfaceSolverConfig(_Model):
    """Solver settings for the search phase, when the part's tip face rests on the block's top face.

    That contact is a many-point, sticking one that never meets the solver's residual threshold, so it
    runs every iteration; its accuracy needs (a flat face on a flat face) are far below the bore's.
    """

    solver_iterations: int = Field(..., ge=1, le=10000)
    enable_sat: bool = False


class ChamferEndZone(_Model):
    """Sub-steps while the circle where the part's tip chamfer ends crosses the hole's top face.

    There the part's support passes from the chamfer cone to the cylinder: released from the whole
    preload, the part falls and swings into the wall within one 1 ms step before Bullet has a contact
    point for its side (docs/physics.md, "Sub-steps where the step matters"). The zone holds while the
    highest point of that circle is less than ``below_mm`` under the top face and its lowest point
    less than ``above_mm`` over it (the true pose; a tilt widens the span by r·sin θ).
    """

    substeps: int = Field(..., ge=2, le=100, description="Bullet sub-steps per 1 ms step in the zone")
    above_mm: NonNegFloat = 0.1
    below_mm: NonNegFloat = 0.3


class MouthZone(_Model):
    """Sub-steps while the part is at the bore's mouth: its tip centre within ``band_mm`` beyond the
    distance from the hole axis where the tip face's edge meets the rim (bore radius − tip-face
    radius), the tip face's lowest point less than ``above_mm`` over the top face, and the highest
    point of the circle where its chamfer ends less than ``below_mm`` under it. That is the tip
    face's edge passing the rim, the chamfer sliding on the rim (at 1 ms it hops, falling up to
    ≈0.1 mm into the edge between two steps) and the chamfer's end crossing the top face; not the
    search on the top face, nor the bore."""

    substeps: int = Field(..., ge=2, le=100, description="Bullet sub-steps per 1 ms step in the zone")
    band_mm: NonNegFloat = 0.35
    above_mm: NonNegFloat = 0.1
    below_mm: NonNegFloat = 0.3


class TouchdownZone(_Model):
    """Sub-steps while the lowest point of the part's tip face (its edge, for a tilted part) is over
    the hole's top face by less than ``height_mm``: the landing. Bullet makes no contact point with
    the top face before the part touches it, so a 1 ms step lands up to one step's travel deep
    (4 µm for a 2°-tilted part at the descent's ≈4 mm/s). Resting on the face (lowest point at or
    below it) is outside the zone."""

    substeps: int = Field(..., ge=2, le=100, description="Bullet sub-steps per 1 ms step in the zone")
    height_mm: PositiveFloat = 0.05


class BoreZone(_Model):
    """Sub-steps while the part's tip centre is in the bore, between the top face and ``depth_mm``
    under it, with the part tilted by at least ``min_tilt_deg``: a tilted part straightening in the
    bore strikes the wall within one 1 ms step (docs/physics.md: 6.7–8.8 µm at 1.1–3.0 mm deep,
    0.07–0.5° tilt). An upright part sliding down the bore is outside the zone."""

    substeps: int = Field(..., ge=2, le=100, description="Bullet sub-steps per 1 ms step in the zone")
    depth_mm: PositiveFloat = 3.5
    min_tilt_deg: NonNegFloat = 0.05


class SubstepZonesConfig(_Model):
    """Finer physics steps where the 1 ms step lets the part overlap the hole, the full step elsewhere.

    Decided every tick from the part's true pose relative to the true hole (deterministic); a tick in
    several zones takes the largest count. Peg-in-hole tasks only.
    """

    mouth: MouthZone | None = None
    approach: MouthZone | None = Field(
        None,
        description=(
            "a second mouth zone with its own band and count, usually wider and coarser: a tick in "
            "both takes the larger count (e.g. 10 sub-steps within 0.6 mm of the rim, 3 out to 2 mm)"
        ),
    )
    chamfer_end: ChamferEndZone | None = None
    touchdown: TouchdownZone | None = None
    bore: BoreZone | None = None
    lookahead_ticks: int = Field(
        0,
        ge=0,
        le=20,
        description=(
            "0: the zones are decided from the part's pose after the step; n > 0: also from that pose "
            "carried n steps ahead at the part's velocity (a part moving fast enters a zone within one "
            "step, before a decision from its last pose can see it)"
        ),
    )


class PhysicsConfig(_Model):
    """Bullet settings. Lengths are SI; the simulator converts them to its own unit.

    A value left out (null) takes the measured default of ``stiffrl.sim.world.PhysicsSettings``
    (``docs/physics.md`` has the measurements behind each).
    """

    length_unit: Literal["m", "mm"] = "mm"
    solver_iterations: int | None = Field(None, ge=1, le=10000)
    surface: SurfaceSolverConfig | None = Field(
        None,
        description=(
            "cheaper solver settings while the part's tip rests on the hole's top face (search); "
            "the full settings apply once the tip face can reach into the bore. null: full throughout"
        ),
    )
    contact_erp: FiniteFloat | None = Field(None, gt=0, le=1)
    contact_slop_m: NonNegFloat | None = None
    contact_breaking_threshold: PositiveFloat | None = None
    collision_margin_m: NonNegFloat | None = None
    enable_sat: bool | None = Field(
        None, description="Bullet's separating-axis convex test (null: the measured default, on)"
    )
    substeps: int = Field(1, ge=1, le=100)
    substep_zones: SubstepZonesConfig | None = Field(
        None,
        description=(
            "sub-steps in the zones where the 1 ms step lets the part overlap the hole (the bore's "
            "mouth, the chamfer's end crossing the top face, the landing), the full step elsewhere; "
            "null: the same step throughout (substeps)"
        ),
    )
    contact_stiffness_N_per_m: PositiveFloat | None = Field(
        None, description="finite (soft) contact stiffness of the hole; null: rigid contact"
    )
    contact_damping_Ns_per_m: PositiveFloat | None = None

    @model_validator(mode="after")
    def _soft_contact(self) -> PhysicsConfig:
        if (self.contact_stiffness_N_per_m is None) != (self.contact_damping_Ns_per_m is None):
            raise ValueError("give both contact_stiffness_N_per_m and contact_damping_Ns_per_m, or neither")
        if self.substep_zones is not None and self.substeps != 1:
            raise ValueError(
                "physics.substep_zones: the zones give their own sub-step counts; "
                f"leave physics.substeps at 1 (got {self.substeps})"
            )
        return self


class RobotConfig(_Model):
    """The arm. Only the xArm6 of pybullet_data is available today."""

    model: Literal["xarm6"] = "xarm6"
    base_position_m: Vec3 = (0.0, 0.0, 0.0)
    torque_limit_Nm: tuple[PositiveFloat, ...] = (50.0, 50.0, 32.0, 32.0, 32.0, 20.0)
    tool_offset_mm: PositiveFloat = 40.0

    @field_validator("torque_limit_Nm", mode="before")
    @classmethod
    def _six_limits(cls, v: Any) -> Any:
        return _six(v, "torque_limit_Nm")


class GraspConfig(_Model):
    """How the gripper holds the part: a compliant 6-DOF spring-damper (a rigid weld made impacts
    unphysical, DESIGN §3, so none is offered)."""

    kind: Literal["compliant"] = "compliant"
    translational_stiffness_N_per_m: PositiveFloat = 2.0e4
    translational_damping_ratio: NonNegFloat = 1.0
    tilt_stiffness_Nm_per_rad: PositiveFloat = 5.0
    tilt_damping_ratio: NonNegFloat = 0.7
    torsion_stiffness_Nm_per_rad: PositiveFloat = 0.45
    torsion_damping_ratio: NonNegFloat = 0.7


class SensorConfig(_Model):
    """The wrist force/torque sensor between flange and gripper."""

    tare_s: PositiveFloat = 0.1
    force_noise_N: NonNegFloat = 0.0
    torque_noise_Nm: NonNegFloat = 0.0
    force_bias_N: Vec3 = (0.0, 0.0, 0.0)
    torque_bias_Nm: Vec3 = (0.0, 0.0, 0.0)
    lowpass_hz: PositiveFloat | None = None


# --------------------------------------------------------------------------------------------------
# control
# --------------------------------------------------------------------------------------------------
class ControllerConfig(_Model):
    """Joint PD (acceleration reference) with a disturbance observer, at the controller period."""

    period_ms: PositiveFloat = 1.0
    kp: tuple[PositiveFloat, ...] = (500.0,) * 6
    kd: tuple[NonNegFloat, ...] = (50.0,) * 6
    nominal_inertia: Literal["mass_matrix_diagonal"] | tuple[PositiveFloat, ...] = "mass_matrix_diagonal"
    deriv_filter_hz: PositiveFloat = 12.0
    command_velocity: Literal["difference", "filtered"] = "difference"
    dob_cutoff_rad_s: PositiveFloat = 200.0
    dob_enabled: bool = True
    velocity_source: Literal["sim", "pseudo"] = "sim"

    @field_validator("kp", "kd", mode="before")
    @classmethod
    def _six_gains(cls, v: Any) -> Any:
        return _six(v, "gain")

    @field_validator("nominal_inertia", mode="before")
    @classmethod
    def _six_inertia(cls, v: Any) -> Any:
        if isinstance(v, str):
            return v
        return _six(v, "nominal_inertia")


class AdmittanceConfig(_Model):
    """The admittance model M ẍ + D ẋ + K x = F, computed every ``period_ms`` (zero-order hold)."""

    period_ms: PositiveFloat = 1.0
    discretisation: Literal["exact", "euler"] = "exact"
    mass: tuple[PositiveFloat, ...] = (1.0, 1.0, 1.0, 0.01, 0.01, 0.01)
    damping_ratio: PositiveFloat | None = 2.5
    damping: list[list[FiniteFloat]] | None = None
    reanchor_on_switch: bool = False

    @field_validator("mass", mode="before")
    @classmethod
    def _six_mass(cls, v: Any) -> Any:
        return _six(v, "mass")

    @model_validator(mode="after")
    def _damping(self) -> AdmittanceConfig:
        if (self.damping_ratio is None) == (self.damping is None):
            raise ValueError("give exactly one of damping_ratio and damping")
        if self.damping is not None:
            _square(self.damping, 6, "damping")
        return self

    @property
    def mass_matrix(self) -> np.ndarray:
        """M (6×6): kg on the translational axes, kg·m² on the rotational ones."""
        return np.diag(np.asarray(self.mass, dtype=float))


class TimeVaryingTerm(_Model):
    """K[row, col] += amplitude · sin(omega t + phase)."""

    row: Literal["x", "y", "z", "rx", "ry", "rz"]
    col: Literal["x", "y", "z", "rx", "ry", "rz"]
    amplitude: FiniteFloat
    omega_rad_s: FiniteFloat
    phase_rad: FiniteFloat = 0.0


class Rotation(_Model):
    """A rotation about one world axis."""

    axis: Literal["x", "y", "z"]
    angle_deg: FiniteFloat

    @property
    def angle_rad(self) -> float:
        """The angle (rad)."""
        return math.radians(self.angle_deg)


class DeriveSpec(_Model):
    """A matrix derived from another one of the set by a rotation: K = T K_from Tᵀ."""

    from_: str = Field(alias="from")
    rotate: Rotation


def _square(m: Any, n: int, what: str) -> np.ndarray:
    if (
        not isinstance(m, list | tuple)
        or len(m) != n
        or any(not isinstance(r, list | tuple) or len(r) != n for r in m)
    ):
        raise ValueError(f"{what} must be {n}×{n} (a list of {n} rows of {n} numbers)")
    return np.asarray(m, dtype=float)


def _block(m: Any, what: str) -> np.ndarray:
    """A 3×3 block written in full or as its diagonal."""
    if isinstance(m, list | tuple) and len(m) == 3 and all(isinstance(v, int | float) for v in m):
        return np.diag(np.asarray(m, dtype=float))
    return _square(m, 3, what)


class MatrixSpec(_Model):
    """One stiffness matrix (N/m, N/rad, Nm/m, Nm/rad), written one of three ways.

    ``full``: the 6×6 matrix; ``translational`` (+ optional ``rotational``, default the set's
    ``rotational_default``): 3×3 blocks or their diagonals, off-diagonal blocks zero; ``derive``:
    a rotated copy of another matrix of the set. ``time_varying`` adds sinusoidal entries.
    """

    full: list[list[FiniteFloat]] | None = None
    translational: list[Any] | None = None
    rotational: list[Any] | None = None
    derive: DeriveSpec | None = None
    time_varying: list[TimeVaryingTerm] = []
    note: str | None = None

    @model_validator(mode="after")
    def _one_form(self) -> MatrixSpec:
        forms = [self.full is not None, self.translational is not None, self.derive is not None]
        if sum(forms) != 1:
            raise ValueError("give exactly one of full, translational, derive")
        if self.full is not None:
            _square(self.full, 6, "full")
            if self.rotational is not None:
                raise ValueError("rotational is only used with translational")
        if self.translational is not None:
            _block(self.translational, "translational")
        if self.rotational is not None:
            _block(self.rotational, "rotational")
        return self


class StiffnessSet(_Model):
    """The agent's action set: named stiffness matrices, in action-index order."""

    rotational_default: list[Any] = [50.0, 50.0, 50.0]
    matrices: dict[str, MatrixSpec]
    time_varying_clock: Literal["selection", "episode"] = Field(
        "selection",
        description=(
            "the t of a time-varying K(t): time since that matrix was selected, or episode time "
            "(the paper's 200·sin(ωt) does not say)"
        ),
    )
    actions: list[str] | None = Field(
        None, description="action index → matrix name; default: every matrix in file order"
    )

    @model_validator(mode="after")
    def _resolve_all(self) -> StiffnessSet:
        _block(self.rotational_default, "rotational_default")
        if not self.matrices:
            raise ValueError("at least one matrix is needed")
        for name in self.action_names:
            if name not in self.matrices:
                raise ValueError(f"actions names {name!r}, which is not in matrices")
        if len(set(self.action_names)) != len(self.action_names):
            raise ValueError("actions lists a matrix twice")
        for name in self.matrices:  # raises on a derivation cycle or a singular matrix
            if np.linalg.cond(self.written_matrix(name)) > 1e12:
                raise ValueError(f"matrices.{name}: the matrix is singular")
        return self

    @property
    def action_names(self) -> list[str]:
        """Matrix name of each action index."""
        return list(self.actions) if self.actions is not None else list(self.matrices)

    def source_of(self, name: str) -> str:
        """The matrix a derived matrix is rotated from, following ``derive.from`` to a written one.

        Raises:
            ValueError: a derivation from an unknown matrix, or a cycle.
        """
        chain: tuple[str, ...] = ()
        while True:
            if name in chain:
                raise ValueError(f"matrices: derivation cycle {' → '.join((*chain, name))}")
            if name not in self.matrices:
                raise ValueError(f"matrices.{chain[-1]}.derive.from: no matrix named {name!r}")
            spec = self.matrices[name]
            if spec.derive is None:
                return name
            chain, name = (*chain, name), spec.derive.from_

    def written_matrix(self, name: str) -> np.ndarray:
        """The 6×6 base stiffness of the written matrix ``name`` is derived from (itself if written
        as ``full`` or in blocks; SI). A derived matrix is a rotation of it, T K Tᵀ, with the same
        singular values and the same eigenvalues of its symmetric part, which is all the checks of
        the schema need; :func:`stiffrl.control.stiffness.resolve_stiffness_set` builds the set.
        """
        spec = self.matrices[self.source_of(name)]
        if spec.full is not None:
            return np.asarray(spec.full, dtype=float)
        rot = spec.rotational if spec.rotational is not None else self.rotational_default
        k = np.zeros((6, 6))
        k[:3, :3] = _block(spec.translational, "translational")
        k[3:, 3:] = _block(rot, "rotational")
        return k


class TrajectoryConfig(_Model):
    """The reference: straight down from the start at constant speed.

    ``force_guard_N`` (not the paper's; default None, off): the reference holds its place — its
    clock stops — in every 1 ms tick that follows a 10 ms-mean force reading |F| at or above this, so
    the preload a long search stores in the admittance deviation (K·x_adm, released when the part
    drops into the hole or onto the tooth face) stays near the bound.
    """

    start_height_mm: PositiveFloat = 1.5
    descent_speed_mm_s: PositiveFloat = 5.0
    travel_below_surface_mm: PositiveFloat = 12.0
    settle_s: NonNegFloat = 0.3
    force_guard_N: PositiveFloat | None = None


class OffsetDistribution(_Model):
    """Initial position error of the start relative to the nominal hole."""

    kind: Literal["fixed", "uniform"] = "fixed"
    center_mm: Vec2 = (-3.0, 3.0)
    half_width_mm: Vec2 = (0.0, 0.0)


class HoleErrorDistribution(_Model):
    """The hole's position error: true hole − nominal (believed) hole, x and y, drawn per episode.

    The robot starts at ``offset`` from the *nominal* hole and every position in the state is
    relative to it; the error is never observed (the paper's x-y stage moves the hole unbeknownst to
    the robot). ``square``: ``center_mm`` + uniform ±``half_width_mm`` on each axis; ``disc``:
    ``center_mm`` + uniform over the disc of ``radius_mm`` (uniform in area).

    ``edge_probability`` p with ``edge_band_mm`` w (square only, not the paper's; default None:
    the uniform square alone, drawn exactly as before): each axis independently, with probability
    p, draws its error uniformly from the square's outer band instead, |e − c| in [h − w, h] with
    either sign, so the errors that put the hole farthest along an axis are trained more often
    than a uniform square trains them.
    """

    distribution: Literal["square", "disc"] = "square"
    center_mm: Vec2 = (0.0, 0.0)
    half_width_mm: NonNegFloat | None = None
    radius_mm: NonNegFloat | None = None
    edge_probability: FiniteFloat | None = Field(None, gt=0, lt=1)
    edge_band_mm: PositiveFloat | None = None

    @model_validator(mode="after")
    def _one_size(self) -> HoleErrorDistribution:
        if self.distribution == "square" and (self.half_width_mm is None or self.radius_mm is not None):
            raise ValueError("distribution square takes half_width_mm (and no radius_mm)")
        if self.distribution == "disc" and (self.radius_mm is None or self.half_width_mm is not None):
            raise ValueError("distribution disc takes radius_mm (and no half_width_mm)")
        if (self.edge_probability is None) != (self.edge_band_mm is None):
            raise ValueError("edge_probability and edge_band_mm come together")
        if self.edge_band_mm is not None:
            if self.distribution != "square":
                raise ValueError("edge_probability and edge_band_mm are for distribution square")
            if self.edge_band_mm > float(self.half_width_mm or 0.0):
                raise ValueError(
                    f"edge_band_mm {self.edge_band_mm:g} exceeds half_width_mm {self.half_width_mm:g}"
                )
        return self

    @property
    def max_mm(self) -> float:
        """The largest error on either axis the distribution can draw (mm)."""
        size = self.half_width_mm if self.distribution == "square" else self.radius_mm
        assert size is not None
        return max(abs(self.center_mm[0]), abs(self.center_mm[1])) + size

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One error (x, y) in mm. ``square`` draws exactly what the legacy ``hole_jitter_mm`` drew."""
        c = np.asarray(self.center_mm, dtype=float)
        if self.distribution == "square":
            h = float(self.half_width_mm or 0.0)
            e = rng.uniform(-h, h, 2)
            if self.edge_probability is not None and self.edge_band_mm is not None:
                # after the uniform draw, so p = None leaves the stream as it was
                edge, u = rng.uniform(0.0, 1.0, (2, 2))
                w = self.edge_band_mm
                band = np.where(u < 0.5, -1.0, 1.0) * (h - w + w * (2.0 * u % 1.0))
                e = np.where(edge < self.edge_probability, band, e)
            return e + c
        u, v = rng.uniform(0.0, 1.0, 2)
        r = float(self.radius_mm or 0.0) * math.sqrt(u)
        return c + r * np.array([math.cos(2 * math.pi * v), math.sin(2 * math.pi * v)])


class InitialConfig(_Model):
    """Initial conditions drawn per episode.

    ``hole_jitter_mm: J`` (the legacy key) is read as ``hole_error: {distribution: square,
    half_width_mm: J}``; where a file and the file it extends give both, ``hole_jitter_mm`` wins (it
    can only come from a file written before ``hole_error`` existed). ``tilt_deg`` is one angle, or
    ``[lo, hi]``: uniform in that range per episode. ``tilt_upright_probability`` (not the paper's;
    default None: the range alone): with this probability an episode's part is held upright (0°)
    instead, so a range that starts at 0° also trains the upright grasp as often as asked (a uniform
    range holds exactly 0° with probability zero). It needs a range containing 0°.
    ``tilt_top_probability`` (not the paper's; default None) likewise holds the part at the range's
    top angle with this probability (the paper's 2° experiment, where a uniform 0–2° range puts one
    episode in eight within 0.25° of it); with both, the two sum to less than 1.
    """

    offset: OffsetDistribution = OffsetDistribution()
    hole_error: HoleErrorDistribution = HoleErrorDistribution(distribution="square", half_width_mm=0.5)
    tilt_deg: FiniteFloat | tuple[FiniteFloat, FiniteFloat] = 0.0
    tilt_upright_probability: FiniteFloat | None = Field(None, gt=0, lt=1)
    tilt_top_probability: FiniteFloat | None = Field(None, gt=0, lt=1)

    @model_validator(mode="before")
    @classmethod
    def _legacy_jitter(cls, data: Any) -> Any:
        if isinstance(data, dict) and "hole_jitter_mm" in data:
            data = dict(data)
            jitter = data.pop("hole_jitter_mm")
            data["hole_error"] = {"distribution": "square", "half_width_mm": jitter}
        return data

    @field_validator("tilt_deg")
    @classmethod
    def _tilt_range(cls, v: float | tuple[float, float]) -> float | tuple[float, float]:
        if isinstance(v, tuple) and v[0] > v[1]:
            raise ValueError(f"tilt_deg range [{v[0]}, {v[1]}]: the first must not exceed the second")
        return v

    @model_validator(mode="after")
    def _tilt_shares_need_a_range(self) -> InitialConfig:
        t = self.tilt_deg
        given = list(t) if isinstance(t, tuple) else t
        if self.tilt_upright_probability is not None:
            if not isinstance(t, tuple) or not t[0] <= 0.0 <= t[1]:
                raise ValueError(
                    f"tilt_upright_probability needs tilt_deg a range [lo, hi] containing 0°, not {given}"
                )
        if self.tilt_top_probability is not None:
            if not isinstance(t, tuple) or not t[0] < t[1]:
                raise ValueError(
                    f"tilt_top_probability needs tilt_deg a range [lo, hi] with lo < hi, not {given}"
                )
            both = (self.tilt_upright_probability or 0.0) + self.tilt_top_probability
            if both >= 1.0:
                raise ValueError(
                    f"tilt_upright_probability + tilt_top_probability = {both:g} leaves no episode to the "
                    "range: the two must sum to less than 1"
                )
        return self

    def draw_tilt(self, rng: np.random.Generator) -> float:
        """This episode's tilt (deg): the fixed angle (no draw) or uniform over the range; with
        ``tilt_upright_probability`` p and/or ``tilt_top_probability`` q, first one uniform draw u:
        0° if u < p, the range's top if p ≤ u < p + q, else the range's draw (without p and q
        nothing more is drawn, so every earlier task's streams stay as they were)."""
        if isinstance(self.tilt_deg, tuple):
            lo, hi = self.tilt_deg
            p, q = self.tilt_upright_probability, self.tilt_top_probability
            if p is not None or q is not None:
                u = rng.uniform()
                if u < (p or 0.0):
                    return 0.0
                if u < (p or 0.0) + (q or 0.0):
                    return float(hi)
            return float(rng.uniform(lo, hi))
        return float(self.tilt_deg)


class StateConfig(_Model):
    """The agent's 8-number state and its normalisation (paper eq. for the experiment)."""

    xy_scale_m: PositiveFloat = 0.005
    goal_depth_mm: PositiveFloat = 10.0
    force_scale_N: Vec3 = (20.0, 20.0, 40.0)
    torque_scale_Nm: Vec2 = (1.0, 1.0)
    bound: PositiveFloat = Field(
        10.0,
        description=(
            "the observation space is Box(-bound, bound): each normalised number is clipped to it. "
            "The default 10 is 50 mm laterally, 200/400 N and 10 Nm at the default scales: beyond every "
            "termination limit, so it binds only on a sample past a failure"
        ),
    )

    @field_validator("force_scale_N", "torque_scale_Nm")
    @classmethod
    def _positive(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if any(x <= 0 for x in v):
            raise ValueError("scales must be positive")
        return v

    def depth_obs(self, dz_m: float, dz_initial_m: float) -> float:
        """The state's p_z for the tip ``dz_m`` above the believed hole's top (m, negative below it):
        ``(dz − dz_i) / (dz_i − p_z^g)``, p_z^g = −goal depth; 0 at the start, −1 at the goal."""
        return (dz_m - dz_initial_m) / (dz_initial_m + self.goal_depth_mm * 1e-3)

    def depth_of(self, pz: float, dz_initial_m: float) -> float:
        """The inverse of :meth:`depth_obs`: the tip's height above the believed hole's top (m)."""
        return dz_initial_m + pz * (dz_initial_m + self.goal_depth_mm * 1e-3)


class RewardConfig(_Model):
    """r = 1 − t/K on success, ``failure`` on failure, ``step_cost`` (≤ 0) otherwise.

    ``force_cost_per_N`` (not the paper's; default 0, off): the episode also loses that much per
    newton by which its peak 10 ms-mean contact force exceeded ``force_soft_limit_N``; with
    ``force_cost_at: end`` in its last reward, with ``peak`` in the steps that raise the peak (each
    pays for the newtons it adds: the same total, where the force is caused).

    ``shaping_per_mm`` (not the paper's; default 0, off): potential-based shaping (Ng, Harada & Russell
    1999) with Φ(s) = −``shaping_per_mm`` × the part tip's lateral distance from the *true* hole axis
    (mm), Φ = 0 once the episode has ended: each step also earns γ·Φ(s') − Φ(s), γ the task's
    ``dqn.gamma``. Privileged (the hole error) but only in the reward, never in the observation; an
    episode's shaped return is its unshaped return + γ^T·0 − Φ(s₀), a constant of the start, so the
    ranking of *any* policies — the observation-based ones included — is unchanged.
    """

    horizon_K: int = Field(500, ge=1)
    failure: FiniteFloat = -1.0
    step_cost: FiniteFloat = Field(0.0, le=0.0)
    force_cost_per_N: FiniteFloat = Field(0.0, ge=0.0)
    force_soft_limit_N: PositiveFloat = 10.0
    force_cost_at: Literal["end", "peak"] = "end"
    shaping_per_mm: FiniteFloat = Field(0.0, ge=0.0)


class TerminationConfig(_Model):
    """Episode end: success, damage limits, lateral excursion, or the step limit."""

    max_steps: int = Field(500, ge=1)
    success_depth_mm: PositiveFloat = 10.0
    success_lateral_mm: PositiveFloat = 1.0
    force_limit_N: PositiveFloat = 50.0
    torque_limit_Nm: PositiveFloat = 2.0
    limit_filter_ms: PositiveFloat = 10.0
    lateral_limit_mm: PositiveFloat = 8.0
    contact_threshold_N: PositiveFloat = 0.5
    contact_signal: Literal["raw", "mean"] = Field(
        "raw",
        description=(
            "what contact_threshold_N is compared with: raw = each 1 kHz |F| sample (the paper's "
            "first-sample rule); mean = the limit_filter_ms running mean, for a noisy sensor, whose raw "
            "samples cross 0.5 N in free flight"
        ),
    )
    search_depth_mm: PositiveFloat = 0.5


class AgentConfig(_Model):
    """The decision period of the agent."""

    period_ms: PositiveFloat = 20.0


class FocusConfig(_Model):
    """``dqn.focus``: training episodes drawn where the learner fails (not the paper's).

    The training distribution's hole-error square is cut into ``bins`` × ``bins`` cells; a
    ``fraction`` of the training episodes draws its error uniformly within a cell chosen with
    probability proportional to the cell's failure rate over its last ``window`` training episodes
    ((failures + 1) / (episodes + 2), so an unseen cell counts as 1/2) — prioritised sampling of
    the task's own distribution in the space of the unobserved hole error. The other episodes, and
    every held-out evaluation, draw from the task's distribution as before. ``power`` sharpens the
    choice: a cell's weight is its failure rate to that power (1: in proportion).
    """

    fraction: FiniteFloat = Field(0.5, gt=0, le=1)
    bins: int = Field(7, ge=1, le=50)
    window: int = Field(20, ge=1)
    power: FiniteFloat = Field(1.0, gt=0, le=20)


class PrioritizedConfig(_Model):
    """``dqn.prioritized``: proportional prioritised replay (Schaul et al. 2016; not the paper's).

    A transition is drawn with probability p_i^α / Σ p^α, p_i = |TD error| + ``epsilon`` from the
    last time it was learnt (a new one: the largest priority so far), and its loss weighted by
    (N P(i))^−β over the minibatch's largest such weight; β rises linearly from ``beta_start`` to
    1 over ``beta_steps`` gradient steps.
    """

    alpha: FiniteFloat = Field(0.6, ge=0, le=1)
    beta_start: FiniteFloat = Field(0.4, ge=0, le=1)
    beta_steps: int = Field(100_000, ge=1)
    epsilon: PositiveFloat = 1e-6


class BootstrapConfig(_Model):
    """``dqn.bootstrap``: bootstrapped DQN (Osband et al. 2016; not the paper's) — ``heads``
    Q-networks learnt side by side, each training episode acted (ε-greedily) by one of them drawn
    per episode, so an exploring episode follows one consistent guess of Q for its whole length
    ("deep" exploration) instead of dithering step by step. Every transition enters a head's loss
    with probability ``mask_probability`` (its bootstrap mask, drawn when stored); the heads share the
    minibatch, not their weights, targets or clipping. The greedy policy (evaluations, best.pt) is
    argmax of the heads' mean Q — a policy file of ``heads`` members.
    """

    heads: int = Field(5, ge=2, le=32)
    mask_probability: FiniteFloat = Field(0.5, gt=0, le=1)


class TemporalExplorationConfig(_Model):
    """``dqn.temporal_exploration``: temporally-extended ε-greedy, "εz-greedy" (Dabney, Ostrovski &
    Barreto 2021; not the paper's). With probability ε an exploring actor draws a uniform random
    action *and a duration* n ~ zeta(``mu``) (P(n) ∝ n^−mu, n ≥ 1, capped at ``max_steps``) and
    repeats the action for n agent steps before choosing again; otherwise it acts greedily. Plain
    ε-greedy is n = 1: a random action for one 20 ms step, which never holds one stiffness long
    enough to slide the peg millimetres away (the far corner of the hole-error grid needs K1 held
    for ≈ 100 steps). Heavy-tailed durations explore both the short switches and the long holds.
    """

    mu: FiniteFloat = Field(2.0, gt=1, le=10)
    max_steps: int = Field(10_000, ge=1)


class DQNConfig(_Model):
    """DQN hyperparameters (DESIGN §5)."""

    hidden: list[Annotated[int, Field(ge=1)]] = [64, 64]
    learning_rate: PositiveFloat = 1e-3
    gamma: FiniteFloat = Field(0.99, gt=0, le=1)
    buffer_size: int = Field(50_000, ge=1)
    batch_size: int = Field(64, ge=1)
    target_sync_steps: int = Field(500, ge=1)
    epsilon_start: FiniteFloat = Field(1.0, ge=0, le=1)
    epsilon_decay: FiniteFloat = Field(0.98, gt=0, le=1)
    epsilon_min: FiniteFloat = Field(0.02, ge=0, le=1)
    learning_starts: int = Field(500, ge=0)
    train_every_steps: int = Field(1, ge=1)
    gradient_steps: int = Field(
        1,
        ge=1,
        le=64,
        description=(
            "not the paper's: gradient steps taken each time one is due (every train_every_steps "
            "env steps), each on its own minibatch — the replay ratio. target_sync_steps and "
            "average_tau count gradient steps. 1: one step, the paper's DQN"
        ),
    )
    grad_clip: PositiveFloat | None = 10.0
    double: bool = Field(
        False,
        description=(
            "Double DQN target (van Hasselt et al. 2016): the online network picks the next action, "
            "the target network values it — less overestimation of the action that merely waits"
        ),
    )
    n_step: int = Field(
        1,
        ge=1,
        le=100,
        description=(
            "n-step returns: a transition stores Σ_{k<n} γ^k r and bootstraps from the state n steps on "
            "(γ^n); 1 is plain DQN. Tails shorter than n at a terminal are stored with no bootstrap"
        ),
    )
    prioritized: PrioritizedConfig | None = Field(
        None,
        description=(
            "not the paper's: prioritised replay of transitions by their last TD error "
            "(PrioritizedConfig); null: uniform replay, the paper's"
        ),
    )
    bootstrap: BootstrapConfig | None = Field(
        None,
        description=(
            "not the paper's: bootstrapped DQN, several Q-networks, one acting per training episode "
            "(BootstrapConfig); needs actors ≥ 2 and uniform replay; null: one network, the paper's"
        ),
    )
    temporal_exploration: TemporalExplorationConfig | None = Field(
        None,
        description=(
            "not the paper's: an exploring actor repeats its random action for a heavy-tailed number "
            "of steps (εz-greedy, TemporalExplorationConfig); needs actors ≥ 2; null: ε-greedy, "
            "one random action a step, the paper's"
        ),
    )
    eval_every_episodes: int = Field(50, ge=1)
    eval_episodes: int = Field(10, ge=1)
    actors: int = Field(
        1,
        ge=1,
        description=(
            "training episodes collected per round with the same weights (in parallel with "
            "train --workers), then learnt from in order; 1: the classic loop, weights updated every "
            "step. The result depends on this and the seed, never on the number of processes"
        ),
    )
    pipeline: bool = Field(
        False,
        description=(
            "actors > 1: collect round r+1 while the learner learns round r, so round r+1 acts with "
            "the weights from before round r was learnt (one round stale, the usual asynchronous-actor "
            "schedule) and no core waits for the learner; false: every round acts with the weights "
            "after all earlier rounds. Deterministic either way"
        ),
    )

    demo_every: int = Field(
        0,
        ge=0,
        description=(
            "not the paper's: every N-th training episode (indices N−1, 2N−1, …) is acted by the "
            "privileged oracle instead of ε-greedily — a demonstration whose transitions the learner "
            "takes like any other (its observations are the same 8 numbers; the oracle's knowledge of "
            "the true hole is in its actions only). Counted in the run's episodes; 0: off. Needs "
            "actors ≥ 2"
        ),
    )

    average_tau: FiniteFloat | None = Field(
        None,
        gt=0,
        le=1,
        description=(
            "not the paper's: the greedy policy (held-out evaluations, best.pt, snapshots) is an "
            "exponential moving average of the online network's weights, θ̄ ← θ̄ + τ (θ − θ̄) after "
            "every gradient step (Polyak averaging); exploration and learning use the online network "
            "as before, so the training episodes are unchanged. null: the online network itself"
        ),
    )

    focus: FocusConfig | None = Field(
        None,
        description=(
            "not the paper's: a fraction of the training episodes draws its hole error where recent "
            "training episodes failed (FocusConfig); needs actors ≥ 2 and a square "
            "initial.hole_error; null: every training episode draws from the task's distribution"
        ),
    )

    keep_snapshots: bool = Field(
        False,
        description=(
            "not the paper's: every greedy evaluation also writes the evaluated network to the run "
            "folder's snapshots/epNNNNN.pt (a policy file, its evaluation in the metadata), for an "
            "ensemble of one run's networks (stiffrl ensemble RUN_DIR). Changes nothing else of the run"
        ),
    )

    @model_validator(mode="after")
    def _pipeline_needs_rounds(self) -> DQNConfig:
        if self.pipeline and self.actors < 2:
            raise ValueError(
                "pipeline: true needs actors ≥ 2 (actors: 1 is the classic loop, which acts with the "
                "latest weights at every step)"
            )
        if self.demo_every and self.actors < 2:
            raise ValueError("demo_every needs actors ≥ 2 (the demonstrations are actor episodes)")
        if self.focus is not None and self.actors < 2:
            raise ValueError("focus needs actors ≥ 2 (the focused draws are made per round of actors)")
        if self.bootstrap is not None and self.actors < 2:
            raise ValueError("bootstrap needs actors ≥ 2 (each actor episode is acted by one head)")
        if self.temporal_exploration is not None and self.actors < 2:
            raise ValueError(
                "temporal_exploration needs actors ≥ 2 (the held random actions are the actors')"
            )
        if self.bootstrap is not None and self.prioritized is not None:
            raise ValueError("bootstrap and prioritized together are not supported (one TD error per head)")
        return self

    def is_demo(self, index: int) -> bool:
        """Is training episode ``index`` (0-based) a demonstration (``demo_every``)?"""
        return bool(self.demo_every) and (index + 1) % self.demo_every == 0


class OracleRoles(_Model):
    """Which action the oracle takes in each situation (action names of the task)."""

    both_off: str = "K1"
    y_aligned: str = "K2"
    x_aligned: str = "K3"
    captured: str = "K4"


class OracleConfig(_Model):
    """The privileged ``oracle`` baseline (not the paper's): it switches K from the *true* position.

    In both modes ``roles.captured`` (K4) once the tip is within ``capture_radius_mm`` of the hole
    axis on both axes or below the hole top by ``inserted_depth_mm`` (unless that is null).
    Otherwise, ``mode: roles`` (the default, the hole toward +x/−y as in the paper):
    ``roles.y_aligned`` (K2, slide +x) when aligned in y within ``align_mm``; ``roles.x_aligned``
    (K3, slide −y) when aligned in x; ``roles.both_off`` (K1) otherwise. ``mode: direction`` (any
    action set): the action whose lateral motion — the deflection K⁻¹·(+1 N f_z) of a matrix, the
    direction of a ``position`` action — points closest to the hole, an axis within ``align_mm``
    counting as aligned (zero).
    """

    align_mm: PositiveFloat = 0.3
    capture_radius_mm: PositiveFloat = 0.4
    inserted_depth_mm: PositiveFloat | None = Field(
        0.05,
        description=(
            "roles.captured once the tip is this far below the hole top, wherever it is laterally; "
            "null: only the lateral capture counts (a tilted tip's centre dips below the top while "
            "its edge still rests on the rim)"
        ),
    )
    mode: Literal["roles", "direction"] = Field(
        "roles",
        description=(
            "roles: the four roles below (the hole toward +x/−y); direction: the action that moves "
            "the tip closest to the hole's direction, roles.captured once captured"
        ),
    )
    roles: OracleRoles = OracleRoles()
    alignment_action: str | None = Field(
        None, description="gear tasks: the matrix (e.g. K5) chosen once the tip is alignment_depth_mm down"
    )
    alignment_depth_mm: PositiveFloat = 0.7


class PositionActions(_Model):
    """The conventional method (``method: position``): each action moves the reference.

    Every ``agent.period_ms`` the agent picks a direction; the lateral reference moves ``step_mm``
    that way, spread evenly over the period (a ramp, not a jump), on top of the descending
    trajectory, while the admittance model runs one fixed ``stiffness`` (a name in
    ``stiffness.matrices``). The increments accumulate: the reference stays where the agent put it.
    """

    stiffness: str = Field(min_length=1)
    step_mm: PositiveFloat = 0.1
    directions: dict[str, Vec2] = Field(
        ..., description="action name → lateral direction (x, y); normalised, (0, 0) = hold"
    )

    @model_validator(mode="after")
    def _dirs(self) -> PositionActions:
        if not self.directions:
            raise ValueError("directions: at least one action is needed")
        return self

    def velocities(self, period_s: float) -> list[tuple[float, float, float]]:
        """Reference velocity (m/s) of each action, in action order."""
        out = []
        for dx, dy in self.directions.values():
            n = math.hypot(dx, dy)
            s = self.step_mm * 1e-3 / period_s / n if n > 0 else 0.0
            out.append((dx * s, dy * s, 0.0))
        return out


class SpiralConfig(_Model):
    """The scripted spiral search (``--policy spiral``), the industrial baseline (not the paper's).

    Under one fixed ``stiffness`` it moves the reference over the *nominal* hole at
    ``approach_speed_mm_s`` (``center: start``: stays where it starts), descends until the F/T
    reading's f_z exceeds ``press_force_N``, then
    holds that height and runs an Archimedean spiral (radius grows ``pitch_mm`` a turn) at
    ``speed_mm_s`` along the path, until the tip (from the joint angles) drops ``drop_mm`` below
    where the spiral started: the hole is found, the lateral motion stops and the descent resumes.
    """

    stiffness: str = "K4"
    center: Literal["nominal", "start"] = Field(
        "nominal",
        description="spiral about the nominal hole (moving there first) or about the start position",
    )
    approach_speed_mm_s: PositiveFloat = 20.0
    press_force_N: PositiveFloat = 3.0
    pitch_mm: PositiveFloat = 0.5
    speed_mm_s: PositiveFloat = 5.0
    drop_mm: PositiveFloat = 0.2


class DiagnosticsConfig(_Model):
    """What the episode measures besides the dynamics (never changes the dynamics)."""

    penetration_check: Literal["records", "every_tick"] = Field(
        "records",
        description=(
            "when the geometric part-hole overlap is computed: records = wherever Bullet's reported "
            "contact depth sets a new episode maximum above 1 µm (cheap; can miss short events); "
            "every_tick = every tick, with or without contact points (the true worst per episode; "
            "≈1–2 ms a tick near the hole)"
        ),
    )


class DeployConfig(_Model):
    """The controller in the loop (``--policy tcp://HOST:PORT``): its watchdog on the policy server.

    Every agent step the simulated controller sends the state and waits at most
    ``reply_deadline_ms`` of wall-clock time for the reply (the simulation is paused meanwhile, so
    only the network and the server count). A late reply or a lost connection is a watchdog event:
    the episode records it and applies ``on_late_reply`` / ``on_lost_connection``.
    """

    safe_action: str = Field(
        "K4",
        description=(
            "the action the watchdog switches to (assumption: K4, the paper's insertion matrix, stiff "
            "laterally and compliant along z; the paper's cell has no watchdog)"
        ),
    )
    reply_deadline_ms: PositiveFloat | None = Field(
        None,
        description=(
            "wall-clock budget from sending a request to its reply, ms; null = agent.period_ms, the "
            "paper's 20 ms NN-computer budget (assumption: the paper gives the period, not a deadline)"
        ),
    )
    on_late_reply: Literal["keep_last", "safe"] = Field(
        "keep_last",
        description="a reply later than the deadline: keep the last K (assumption), or switch to safe_action",
    )
    on_lost_connection: Literal["keep_last", "safe"] = Field(
        "safe",
        description="the server gone: switch to safe_action for the rest of the step (assumption), or keep K",
    )
    reconnect: bool = Field(
        True, description="after a lost connection, try to reconnect (once per agent step) (assumption)"
    )


class Task(_Model):
    """A whole task: geometry, scene, control, action set, episode and learning settings."""

    name: str = Field(min_length=1)
    description: str = ""
    seed: int = 0
    geometry: Geometry
    physics: PhysicsConfig = PhysicsConfig()
    robot: RobotConfig = RobotConfig()
    grasp: GraspConfig = GraspConfig()
    sensor: SensorConfig = SensorConfig()
    controller: ControllerConfig = ControllerConfig()
    admittance: AdmittanceConfig = AdmittanceConfig()
    stiffness: StiffnessSet
    trajectory: TrajectoryConfig = TrajectoryConfig()
    initial: InitialConfig = InitialConfig()
    state: StateConfig = StateConfig()
    reward: RewardConfig = RewardConfig()
    termination: TerminationConfig = TerminationConfig()
    agent: AgentConfig = AgentConfig()
    dqn: DQNConfig = DQNConfig()
    oracle: OracleConfig = OracleConfig()
    diagnostics: DiagnosticsConfig = DiagnosticsConfig()
    deploy: DeployConfig = DeployConfig()
    method: Literal["stiffness", "position"] = Field(
        "stiffness",
        description=(
            "stiffness: each action selects a stiffness matrix (the paper's method); position: each "
            "action moves the reference under one fixed stiffness (the conventional method, see position)"
        ),
    )
    position: PositionActions | None = None
    spiral: SpiralConfig = SpiralConfig()

    @model_validator(mode="after")
    def _method(self) -> Task:
        if self.method == "position":
            if self.position is None:
                raise ValueError(
                    "position: method 'position' needs a position section (stiffness, step_mm, directions)"
                )
            if self.position.stiffness not in self.stiffness.matrices:
                raise ValueError(f"position.stiffness: no matrix named {self.position.stiffness!r}")
            if self.trajectory.force_guard_N is not None:
                raise ValueError(
                    "trajectory.force_guard_N: not with method 'position' (the conventional baseline "
                    "plans its heights on the unguarded schedule)"
                )
        if self.spiral.stiffness not in self.stiffness.matrices:
            raise ValueError(f"spiral.stiffness: no matrix named {self.spiral.stiffness!r}")
        if self.dqn.focus is not None and self.initial.hole_error.distribution != "square":
            raise ValueError(
                "dqn.focus: needs initial.hole_error with distribution square (its cells cut the square), "
                f"not {self.initial.hole_error.distribution!r}"
            )
        if self.physics.substep_zones is not None and self.geometry.kind != "peg_in_hole":
            raise ValueError(
                "physics.substep_zones: zones are defined for peg_in_hole geometry, "
                f"not {self.geometry.kind!r}"
            )
        names = self.action_names
        if "safe_action" in self.deploy.model_fields_set and self.deploy.safe_action not in names:
            raise ValueError(
                f"deploy.safe_action: no action named {self.deploy.safe_action!r} "
                f"(actions: {', '.join(names)})"
            )
        roles = self.oracle.roles.model_dump()
        if self.oracle.mode == "direction":  # only the captured role is used
            roles = {"captured": roles["captured"]}
        for role, name in roles.items():
            if name not in names and (
                self.oracle.roles != OracleRoles() or self.oracle.mode == "direction"
            ):  # the defaults name K1–K4
                raise ValueError(
                    f"oracle.roles.{role}: no action named {name!r} (actions: {', '.join(names)})"
                )
        return self

    @model_validator(mode="after")
    def _periods(self) -> Task:
        base = self.controller.period_ms
        for label, period in (
            ("admittance.period_ms", self.admittance.period_ms),
            ("agent.period_ms", self.agent.period_ms),
        ):
            ratio = period / base
            if abs(ratio - round(ratio)) > _PERIOD_TOL * max(1.0, ratio) or round(ratio) < 1:
                raise ValueError(
                    f"{label} = {period} is not a whole multiple of controller.period_ms = {base}"
                )
        return self

    @model_validator(mode="after")
    def _damped_stiffness(self) -> Task:
        # D = 2ζ·√(M K) exists only for a positive-definite (symmetric part of) K: catch it here, with
        # the matrix named, rather than as a linear-algebra error in the middle of an episode.
        zeta = self.admittance.damping_ratio
        if zeta is None:
            return self
        matrices = self.stiffness.matrices
        extras = (self.spiral.stiffness, self.position.stiffness if self.position else None)
        used = [n for n in (*self.stiffness.action_names, *extras) if n in matrices]
        for name in dict.fromkeys(used):
            # K0, the time average of a K(t), is what the damping is designed from; a derived
            # matrix's symmetric part has the eigenvalues of its source's
            k_nom = self.stiffness.written_matrix(name)
            smallest = float(np.linalg.eigvalsh(0.5 * (k_nom + k_nom.T)).min())
            if not smallest > 0.0:
                raise ValueError(
                    f"stiffness.matrices.{name}: not positive definite (smallest eigenvalue of its "
                    f"symmetric part {smallest:.4g}), so admittance.damping_ratio cannot give it a damping "
                    "(D = 2ζ√(MK)); fix the matrix or give admittance.damping explicitly"
                )
        return self

    # ---------------------------------------------------------------- derived quantities (SI)
    @property
    def dt(self) -> float:
        """Controller period in seconds (also the physics step)."""
        return self.controller.period_ms * 1e-3

    @property
    def ticks_per_action(self) -> int:
        """Controller ticks per agent step."""
        return round(self.agent.period_ms / self.controller.period_ms)

    @property
    def ticks_per_admittance(self) -> int:
        """Controller ticks per admittance-model update."""
        return round(self.admittance.period_ms / self.controller.period_ms)

    @property
    def action_names(self) -> list[str]:
        """Name of each action index: stiffness names, or the position method's directions."""
        if self.method == "position":
            assert self.position is not None
            return list(self.position.directions)
        return self.stiffness.action_names

    @property
    def n_actions(self) -> int:
        """Size of the discrete action set."""
        return len(self.action_names)

    def to_yaml(self) -> str:
        """The resolved task as YAML (what a run folder stores beside its results)."""
        # keep explicit nulls: a null that overrides a default (admittance.damping_ratio with an explicit
        # damping) must survive the round trip to worker processes and run folders
        data = self.model_dump(mode="json", by_alias=True)
        return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


# --------------------------------------------------------------------------------------------------
# stiffness design specs (stiffrl design-stiffness --spec)
# --------------------------------------------------------------------------------------------------
class DesignAxis(_Model):
    """The desired deformation under the expected wrench on one axis."""

    wrench: FiniteFloat = Field(description="expected force (N) or moment (Nm) on this axis")
    deformation_mm_mrad: tuple[FiniteFloat, ...] = Field(
        description="desired deformation: x, y, z in mm and rx, ry, rz in mrad"
    )

    @field_validator("deformation_mm_mrad")
    @classmethod
    def _len6(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if len(v) != 6:
            raise ValueError("deformation_mm_mrad needs 6 numbers (x y z mm, rx ry rz mrad)")
        return v

    @field_validator("wrench")
    @classmethod
    def _nonzero(cls, v: float) -> float:
        if v == 0:
            raise ValueError("the expected wrench must not be zero")
        return v


class DesignSpec(_Model):
    """A stiffness design: the deformation wanted on each of the six axes, then a rotation."""

    name: str = "K"
    axes: dict[Literal["x", "y", "z", "rx", "ry", "rz"], DesignAxis]
    rotate: Rotation | None = None
    note: str | None = None

    @model_validator(mode="after")
    def _all_axes(self) -> DesignSpec:
        missing = [a for a in AXES if a not in self.axes]
        if missing:
            raise ValueError(f"axes is missing {', '.join(missing)} (all six are needed)")
        return self

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(deformations (6×6, SI, column j for axis j), wrenches (6,))."""
        scale = np.array([1e-3] * 6)  # mm → m, mrad → rad
        defo = np.column_stack([np.asarray(self.axes[a].deformation_mm_mrad) * scale for a in AXES])
        return defo, np.array([self.axes[a].wrench for a in AXES])


# --------------------------------------------------------------------------------------------------
# the reader
# --------------------------------------------------------------------------------------------------
def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TaskError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise TaskError(f"{path}: is a directory, not a task file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TaskError(f"{path}: cannot be read ({exc.__class__.__name__}: {exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise TaskError(f"{path}: not valid YAML{where}: {problem}") from None
    if data is None:
        raise TaskError(f"{path}: the file is empty")
    if not isinstance(data, dict):
        raise TaskError(f"{path}: the top level must be a mapping of keys, not a {type(data).__name__}")
    return data


def _merge(base: dict[str, Any], over: dict[str, Any], path: tuple[str, ...] = ()) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        old = out.get(key)
        # A matrix entry is replaced whole, and so is a mapping whose ``kind`` or ``distribution``
        # changes (a gear geometry does not inherit a peg's diameters, a disc not a square's half-width).
        whole = path == ("stiffness", "matrices") or (
            isinstance(value, dict)
            and isinstance(old, dict)
            and any(value.get(tag, old.get(tag)) != old.get(tag) for tag in ("kind", "distribution"))
        )
        if isinstance(value, dict) and isinstance(old, dict) and not whole:
            out[key] = _merge(out[key], value, (*path, str(key)))
        else:
            out[key] = value
    return out


def _resolve_extends(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    data = _read_yaml(path)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise TaskError(f"{path}: extends: must be a file path")
    parent_path = (path.parent / parent).resolve()
    if parent_path in seen:
        raise TaskError(f"{path}: extends: cycle through {parent_path}")
    return _merge(_resolve_extends(parent_path, (*seen, path.resolve())), data)


_FIELD_PATH = re.compile(r"^[a-z_]+(\.[A-Za-z0-9_]+)+: ")


def _format_error(path: Path, exc: ValidationError) -> str:
    # An unknown key is the likeliest typo and explains the "missing" errors that follow it: show it first.
    errs = sorted(exc.errors(include_url=False), key=lambda e: e["type"] != "extra_forbidden")
    first = errs[0]
    loc = ".".join(str(p) for p in first["loc"] if not (isinstance(p, str) and p in _UNION_TAGS))
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    elif first["type"] == "missing":
        msg = "required key is missing"
    msg = msg.removeprefix("Value error, ")
    more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
    if not loc and (_FIELD_PATH.match(msg) or msg.split(": ", 1)[0] in Task.model_fields):
        # a whole-task check that names its own field (a section, or section.key)
        return f"{path}: {msg}{more}"
    return f"{path}: {loc or '<top level>'}: {msg}{more}"


_UNION_TAGS = {"peg_in_hole", "gear"}


def _validate(model: type[BaseModel], path: Path, data: dict[str, Any]) -> Any:
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise TaskError(_format_error(path, exc)) from None
    except (ValueError, TypeError, ArithmeticError) as exc:  # from numeric checks inside validators
        raise TaskError(f"{path}: {exc}") from None


def shipped_tasks_dir() -> Path:
    """The folder of the task files shipped with stiffrl (package data ``stiffrl.tasks``).

    In a source checkout (an editable install) it is the repository's ``tasks/``; from a wheel, the
    installed copy. Both are plain folders, so ``extends:`` between shipped tasks resolves.
    """
    from importlib.resources import files

    return Path(str(files("stiffrl.tasks")))


def shipped_tasks() -> list[str]:
    """The names of the shipped task files (``peg``, ``gear``, …), sorted."""
    return sorted(p.stem for p in shipped_tasks_dir().glob("*.yaml"))


def resolve_task_path(spec: str | Path) -> Path:
    """The file a task argument names: a path as given, else a shipped task's name.

    ``tasks/peg.yaml`` (an existing file) is used as it is. A bare name that is not a file —
    ``peg`` or ``peg.yaml`` — names the task shipped with stiffrl, so the same commands work from
    an installed wheel outside the checkout. Anything else is returned unchanged (reading it then
    reports that no such file exists).
    """
    path = Path(spec)
    if path.exists() or len(path.parts) != 1:
        return path
    name = path.name if path.suffix in (".yaml", ".yml") else f"{path.name}.yaml"
    shipped = shipped_tasks_dir() / name
    return shipped if shipped.is_file() else path


def load_task(path: str | Path) -> Task:
    """Read and validate a task file (following ``extends``), or a shipped task by name.

    Args:
        path: a task file, or the name of a task shipped with stiffrl (``peg``; see
            :func:`resolve_task_path` and :func:`shipped_tasks`).

    Raises:
        TaskError: the file is missing, not YAML, or fails validation; the message names the file,
            the field's path and the reason, on one line.
    """
    given = Path(path)
    path = resolve_task_path(given)
    if not path.exists() and len(given.parts) == 1:
        raise TaskError(
            f"{given}: no such file, nor a shipped task of that name (shipped: {', '.join(shipped_tasks())})"
        )
    return _validate(Task, path, _resolve_extends(path))


def load_design_spec(path: str | Path) -> DesignSpec:
    """Read and validate a stiffness design spec.

    Raises:
        TaskError: as :func:`load_task`.
    """
    path = Path(path)
    return _validate(DesignSpec, path, _read_yaml(path))


def task_from_yaml_text(text: str, name: str = "<string>") -> Task:
    """Validate a task given as YAML text (used when a task travels with its results)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise TaskError(f"{name}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise TaskError(f"{name}: the top level must be a mapping")
    return _validate(Task, Path(name), data)
