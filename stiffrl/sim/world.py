"""Physics settings of the pybullet world and the client that applies them.

Bullet's length tolerances (collision margin, contact slop, contact breaking threshold, the GJK/EPA
termination tolerances) are absolute numbers in the world's length unit. A 20 µm clearance therefore
depends on the unit the world is built in, not only on the parameters below: ``docs/physics.md`` holds
the measurements that chose the defaults (a millimetre world, ``length_scale = 1000``).

Every length here is in metres; :func:`connect` converts them with :class:`~stiffrl.sim.units.Units`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from stiffrl.sim._bullet import p
from stiffrl.sim.units import Units


@dataclass(frozen=True)
class PhysicsSettings:
    """Solver and contact parameters of one pybullet world, lengths in SI.

    The defaults are the configuration that passed the contact checks of ``docs/physics.md`` at the
    lowest cost; change them only together with those measurements.

    Attributes:
        units: SI → simulator conversion; ``Units(1000.0)`` builds the world in millimetres, which keeps
            Bullet's unit-absolute tolerances three orders of magnitude below the 20 µm clearance.
        time_step_s: fixed physics step (s); the controllers run at 1 kHz, one tick per step.
        num_sub_steps: Bullet sub-steps per ``stepSimulation`` (0: none). Measured to cost
            proportionally and buy no accuracy in the contact checks.
        num_solver_iterations: sequential-impulse iterations per step (an upper bound: see the residual
            threshold). A rigidly held peg wedged at 0.5–2° needs 500 for < 1 µm penetration at 5 N
            (200: 1.5 µm; 50: 3.6 µm).
        solver_residual_threshold: the solver stops early once the squared velocity residual (sim
            units) falls below this. pybullet's 1e-7 cost nothing in accuracy and cut a peg pressed
            flat on the bore's rim from 2.5 ms to 0.1 ms per step; 0 forces every iteration; 1e-4
            worsened jams in the prototype.
        contact_erp: Baumgarte factor of the contact constraints (fraction of the penetration removed
            per step). 0.9 against pybullet's 0.2 is what kept penetration below 1 µm.
        erp: Baumgarte factor of joints and user constraints.
        friction_erp: Baumgarte factor of the friction constraints.
        global_cfm: constraint force mixing added to every constraint (0: rigid).
        contact_slop_m: penetration Bullet tolerates before pushing bodies apart (m).
        contact_breaking_threshold: pybullet's ``contactBreakingThreshold``, which is **not a length**:
            Bullet multiplies it by the smaller bounding radius of the two shapes (the
            dispatcher's relative-threshold mode), so that part is unit-free (1e-4 → 1.7 µm for a wall
            box of the bore); but the broadphase also pads each moving body's bounding box by the raw
            number in simulator units (1e-4: 0.1 mm in metres, 0.1 µm in millimetres). A contact point
            exists ahead of touch only within both. pybullet's 0.02 (20 µm of padding in a millimetre
            world) is the smallest measured value at which a box resting on a plate did not bounce;
            1e-4 to 5e-3 left it hopping by 25–70 µm. See ``docs/physics.md``.
        restitution_velocity_threshold_m_s: impacts slower than this are inelastic (m/s).
        collision_margin_m: collision margin set on the peg and the hole (m); ``None`` keeps Bullet's
            default of 0.001 simulator units (1 mm in a metre world, 1 µm in a millimetre world).
            Box and cylinder margins round their edges; convex hulls grow by it.
        enable_sat: use the separating-axis test for convex polyhedra (boxes, hulls with
            ``URDF_INITIALIZE_SAT_FEATURES``) globally. In the millimetre world the contact checks
            pass without it too, but in episodes the chamfered peg entering the bore penetrated
            5.8 µm without SAT against 1.2 µm with it (docs/physics.md); SAT between the 192-vertex
            chamfer hull and each wall box doubles the cost of a step on the top face, which is why
            a task's ``physics.surface`` may turn it off there.
        use_split_impulse: resolve penetration in a separate position pass instead of adding energy.
        gravity_m_s2: gravity vector in the world frame (m/s²).
        deterministic_overlapping_pairs: sort the broadphase pairs so that runs repeat exactly.
        constraint_solver: ``"si"``: Bullet's sequential impulse (projected Gauss–Seidel) solver;
            ``"dantzig"``/``"pgs"``: the mixed-LCP multibody solver with a direct Dantzig or a PGS
            LCP backend.
    """

    units: Units = field(default_factory=lambda: Units(1000.0))
    time_step_s: float = 1e-3
    num_sub_steps: int = 0
    num_solver_iterations: int = 500
    solver_residual_threshold: float = 1e-7
    contact_erp: float = 0.9
    erp: float = 0.2
    friction_erp: float = 0.2
    global_cfm: float = 0.0
    contact_slop_m: float = 1e-8
    contact_breaking_threshold: float = 0.02
    restitution_velocity_threshold_m_s: float = 2e-4
    collision_margin_m: float | None = 1e-6
    enable_sat: bool = True
    use_split_impulse: bool = True
    gravity_m_s2: tuple[float, float, float] = (0.0, 0.0, -9.81)
    deterministic_overlapping_pairs: bool = True
    constraint_solver: Literal["si", "pgs", "dantzig"] = "si"

    def __post_init__(self) -> None:
        if self.time_step_s <= 0.0:
            raise ValueError(f"time_step_s must be positive, got {self.time_step_s}")
        if self.num_solver_iterations < 1:
            raise ValueError(f"num_solver_iterations must be >= 1, got {self.num_solver_iterations}")
        if self.num_sub_steps < 0:
            raise ValueError(f"num_sub_steps must be >= 0, got {self.num_sub_steps}")
        if self.collision_margin_m is not None and self.collision_margin_m < 0.0:
            raise ValueError(f"collision_margin_m must be >= 0 or None, got {self.collision_margin_m}")

    @property
    def collision_margin_sim(self) -> float | None:
        """Collision margin in simulator length units, ``None`` for Bullet's default."""
        if self.collision_margin_m is None:
            return None
        return self.collision_margin_m * self.units.length


_SOLVER_TYPES = {
    "si": p.CONSTRAINT_SOLVER_LCP_SI,
    "pgs": p.CONSTRAINT_SOLVER_LCP_PGS,
    "dantzig": p.CONSTRAINT_SOLVER_LCP_DANTZIG,
}


def connect(settings: PhysicsSettings | None = None) -> int:
    """Open a headless pybullet client and apply ``settings``.

    Args:
        settings: physics settings; ``PhysicsSettings()`` when omitted.

    Returns:
        The client id; pass it as ``physicsClientId`` to every later call, since several clients can
        live in one process (e.g. a metre-unit client for robot kinematics beside a scaled one).
    """
    settings = settings or PhysicsSettings()
    client = p.connect(p.DIRECT)
    apply_settings(client, settings)
    return client


def apply_settings(client: int, settings: PhysicsSettings) -> None:
    """Apply ``settings`` to an open client (lengths converted to simulator units).

    Args:
        client: pybullet client id.
        settings: the settings to apply.
    """
    scale = settings.units.length
    p.setPhysicsEngineParameter(
        fixedTimeStep=settings.time_step_s,
        numSubSteps=settings.num_sub_steps,
        numSolverIterations=settings.num_solver_iterations,
        solverResidualThreshold=settings.solver_residual_threshold,
        contactERP=settings.contact_erp,
        erp=settings.erp,
        frictionERP=settings.friction_erp,
        globalCFM=settings.global_cfm,
        contactSlop=settings.contact_slop_m * scale,
        contactBreakingThreshold=settings.contact_breaking_threshold,
        restitutionVelocityThreshold=settings.restitution_velocity_threshold_m_s * scale,
        enableSAT=int(settings.enable_sat),
        useSplitImpulse=int(settings.use_split_impulse),
        deterministicOverlappingPairs=int(settings.deterministic_overlapping_pairs),
        constraintSolverType=_SOLVER_TYPES[settings.constraint_solver],
        physicsClientId=client,
    )
    gx, gy, gz = (g * scale for g in settings.gravity_m_s2)
    p.setGravity(gx, gy, gz, physicsClientId=client)


def disconnect(client: int) -> None:
    """Close a client opened by :func:`connect` (a no-op if it is already closed).

    Args:
        client: pybullet client id.
    """
    if p.isConnected(physicsClientId=client):
        p.disconnect(physicsClientId=client)
