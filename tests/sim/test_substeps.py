"""Pose-scheduled sub-steps (``physics.substep_zones``): which poses sub-step, and what Bullet does
with a sub-step count switched between two steps."""

from __future__ import annotations

import math
from pathlib import Path

import pybullet as p
import pytest
import yaml

from stiffrl.config import (
    BoreZone,
    ChamferEndZone,
    MouthZone,
    SubstepZonesConfig,
    TaskError,
    TouchdownZone,
    load_task,
    task_from_yaml_text,
)
from stiffrl.sim import world
from stiffrl.sim.substeps import SubstepSchedule
from stiffrl.sim.units import Units

TASKS = Path(__file__).resolve().parents[2] / "tasks"

# tasks/peg.yaml's peg and bore: r = 5.025 mm, chamfer 0.5 mm, bore 10.07 mm across flats
R_PEG, CHAMFER, R_HOLE = 5.025e-3, 0.5e-3, 5.035e-3
RIM = R_HOLE - (R_PEG - CHAMFER)  # 0.51 mm: the tip face's edge on the rim


def schedule(chamfer_end: bool = True, mouth: bool = True) -> SubstepSchedule:
    cfg = SubstepZonesConfig(
        chamfer_end=ChamferEndZone(substeps=10, above_mm=0.1, below_mm=0.3) if chamfer_end else None,
        mouth=MouthZone(substeps=3, band_mm=0.35, above_mm=0.1, below_mm=0.3) if mouth else None,
    )
    return SubstepSchedule.from_config(cfg, R_PEG, CHAMFER, R_HOLE)


def test_the_rim_radius_is_where_the_tip_face_edge_meets_the_bore() -> None:
    assert schedule().rim_radius_m == pytest.approx(0.51e-3, abs=1e-12)


@pytest.mark.parametrize(
    ("depth_mm", "expected"),
    [
        (-1.0, 1),  # above the hole: the chamfer end 1.5 mm over the top face
        (0.0, 1),  # tip centre at the top face, centred: the chamfer end 0.5 mm up (> 0.1)
        (0.39, 1),  # chamfer end 0.11 mm up
        (0.41, 10),  # 0.09 mm up: the rim is about to pass onto the cylinder
        (0.5, 10),  # the chamfer end at the top face
        (0.79, 10),  # 0.29 mm down
        (0.81, 1),  # 0.31 mm down: the side is on the wall, the plain step again
        (5.0, 1),  # deep in the bore
    ],
)
def test_an_upright_centred_peg_sub_steps_only_while_its_chamfer_end_crosses_the_top_face(
    depth_mm: float, expected: int
) -> None:
    assert schedule(mouth=False).substeps(0.0, 0.0, -depth_mm * 1e-3, 1.0) == expected


def test_a_tilt_widens_the_chamfer_end_zone_by_r_sin_theta() -> None:
    """The circle where the chamfer ends spans ±r·sin θ in height: at 2° ±0.175 mm. Its centre 0.4 mm
    below the top face is out of the zone upright (highest point −0.4 < −0.3 mm) and in it at 2°
    (highest point −0.225 mm)."""
    s = schedule(mouth=False)
    rz = -(0.4e-3 + CHAMFER)  # tip centre depth such that the chamfer end's centre is 0.4 mm down
    assert s.substeps(0.0, 0.0, rz, 1.0) == 1
    # the end's centre moves up by c·(1 − cos θ) = 0.15 µm: immaterial here
    assert s.substeps(0.0, 0.0, rz, math.cos(math.radians(2.0))) == 10
    assert s.substeps(0.0, 0.0, rz, math.cos(math.radians(0.5))) == 1  # ±0.044 mm: not enough


@pytest.mark.parametrize(
    ("lateral_mm", "depth_mm", "expected"),
    [
        (0.51, 0.0, 3),  # the tip face's edge on the rim
        (0.85, 0.02, 3),  # the tip face on a 0.16 mm crescent of the top face: within the band
        (0.87, 0.0, 1),  # beyond the band (0.51 + 0.35 mm): the search on the top face
        (3.0, 0.0, 1),
        (0.3, 0.25, 3),  # the chamfer sliding on the rim
        (0.05, 0.79, 3),  # the chamfer's end 0.29 mm down
        (0.05, 0.81, 1),  # 0.31 mm down: in the bore
        (0.51, -0.09, 3),  # about to land on the rim
        (0.51, -0.11, 1),  # above it
    ],
)
def test_the_mouth_zone_runs_from_the_rim_band_to_the_chamfer_end_and_no_further(
    lateral_mm: float, depth_mm: float, expected: int
) -> None:
    s = schedule(chamfer_end=False)
    a = lateral_mm * 1e-3 / math.sqrt(2.0)
    assert s.substeps(a, -a, -depth_mm * 1e-3, 1.0) == expected


def test_the_mouth_zone_starts_where_a_tilted_tip_face_edge_is_near_the_top_face() -> None:
    """A 2°-tilted part landing on the rim: its tip face's edge hangs 0.158 mm below the centre, so
    the zone's height is that of the edge, not of the centre."""
    s = schedule(chamfer_end=False)
    az = math.cos(math.radians(2.0))
    assert s.substeps(RIM, 0.0, 0.25e-3, az) == 3  # the edge 0.092 mm over the top face
    assert s.substeps(RIM, 0.0, 0.25e-3, 1.0) == 1  # upright, the edge 0.25 mm over it
    assert s.substeps(RIM, 0.0, 0.27e-3, az) == 1  # the edge 0.112 mm over it


def test_a_pose_in_both_zones_takes_the_larger_count_and_no_zone_means_one_step() -> None:
    rz = -0.45e-3  # centred, the chamfer end 0.05 mm over the top face: in both zones
    assert schedule().substeps(0.0, 0.0, rz, 1.0) == 10
    assert schedule(chamfer_end=False).substeps(0.0, 0.0, rz, 1.0) == 3
    assert schedule(chamfer_end=False, mouth=False).substeps(0.0, 0.0, rz, 1.0) == 1


def test_the_approach_zone_is_a_second_wider_mouth_with_its_own_count() -> None:
    """``approach``: the mouth's test with its own band and count; inside both the larger wins."""
    cfg = SubstepZonesConfig(
        mouth=MouthZone(substeps=10, band_mm=0.6, above_mm=0.1, below_mm=0.3),
        approach=MouthZone(substeps=5, band_mm=2.0, above_mm=0.1, below_mm=0.3),
    )
    s = SubstepSchedule.from_config(cfg, R_PEG, CHAMFER, R_HOLE)
    mouth_only = SubstepSchedule.from_config(
        cfg.model_copy(update={"approach": None}), R_PEG, CHAMFER, R_HOLE
    )
    on_face = 0.0  # the tip face resting on the top face
    assert s.substeps(RIM + 0.5e-3, 0.0, on_face, 1.0) == 10  # in both: the mouth's 10
    assert s.substeps(0.0, RIM + 1.5e-3, on_face, 1.0) == 5  # the approach only
    assert mouth_only.substeps(0.0, RIM + 1.5e-3, on_face, 1.0) == 1
    assert s.substeps(RIM + 2.1e-3, 0.0, on_face, 1.0) == 1  # beyond both bands
    assert s.substeps(0.0, RIM + 1.5e-3, 0.2e-3, 1.0) == 1  # 0.2 mm over the top face: above both


def test_the_bore_zone_holds_for_a_tilted_part_in_the_bore_only() -> None:
    """``bore``: the tip centre under the top face down to depth_mm, on the axis, tilted ≥ min_tilt."""
    cfg = SubstepZonesConfig(bore=BoreZone(substeps=4, depth_mm=3.5, min_tilt_deg=0.05))
    s = SubstepSchedule.from_config(cfg, R_PEG, CHAMFER, R_HOLE)
    tilt = lambda deg: math.cos(math.radians(deg))  # noqa: E731
    assert s.substeps(5e-6, 0.0, -2.0e-3, tilt(0.2)) == 4  # 2 mm deep, 0.2°
    assert s.substeps(5e-6, 0.0, -2.0e-3, tilt(0.04)) == 1  # nearly upright
    assert s.substeps(5e-6, 0.0, -2.0e-3, 1.0) == 1  # upright
    assert s.substeps(5e-6, 0.0, -3.6e-3, tilt(0.2)) == 1  # deeper than the zone
    assert s.substeps(5e-6, 0.0, 0.0, tilt(0.2)) == 1  # on the top face
    assert s.substeps(RIM + 1e-4, 0.0, -0.2e-3, tilt(0.2)) == 1  # the chamfer on the rim: not the bore


def _peg_dict() -> dict:
    return yaml.safe_load((TASKS / "peg.yaml").read_text())


def task_from_dict(raw: dict):  # type: ignore[no-untyped-def]
    return task_from_yaml_text(yaml.safe_dump(raw))


def test_zones_need_the_plain_global_step_and_a_peg_task() -> None:
    raw = _peg_dict()
    raw["physics"]["substep_zones"] = {"mouth": {"substeps": 3}}
    assert task_from_dict(raw).physics.substep_zones.mouth.band_mm == 0.35  # type: ignore[union-attr]
    raw["physics"]["substeps"] = 3
    with pytest.raises(TaskError, match="substep_zones"):
        task_from_dict(raw)
    raw["physics"]["substeps"] = 1
    raw["physics"]["substep_zones"] = {"mouth": {"substeps": 1}}
    with pytest.raises(TaskError, match="substeps"):
        task_from_dict(raw)
    gear = load_task(TASKS / "gear.yaml").model_dump(mode="json")
    gear["physics"]["substeps"] = 1
    gear["physics"]["substep_zones"] = {"mouth": {"substeps": 3}}
    with pytest.raises(TaskError, match="peg_in_hole"):
        task_from_dict(gear)


@pytest.mark.parametrize("n", [3, 10])
def test_a_sub_step_count_switched_between_steps_takes_n_steps_and_holds_the_applied_force(n: int) -> None:
    """What the mode relies on: ``numSubSteps`` set between two steps makes the next step n
    semi-implicit Euler steps of dt/n (a body accelerated at a from rest moves a·dt²·(n+1)/(2n),
    against a·dt² for one step), with a force applied before the step acting in every sub-step, and
    0 switches back to one whole step."""
    s = world.PhysicsSettings()
    u: Units = s.units
    c = world.connect(s)
    try:
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=5.0, physicsClientId=c)
        body = p.createMultiBody(0.1, shape, basePosition=[0, 0, 1000.0], physicsClientId=c)
        p.changeDynamics(body, -1, linearDamping=0, angularDamping=0, maxJointVelocity=1e5, physicsClientId=c)
        dt, g = s.time_step_s, 9.81

        def step_from_rest(sub: int, lift_N: float) -> float:
            p.resetBasePositionAndOrientation(body, [0, 0, 1000.0], [0, 0, 0, 1], physicsClientId=c)
            p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
            p.setPhysicsEngineParameter(numSubSteps=sub if sub > 1 else 0, physicsClientId=c)
            p.applyExternalForce(
                body, -1, [0, 0, lift_N * u.force], [0, 0, 1000.0], p.WORLD_FRAME, physicsClientId=c
            )
            p.stepSimulation(physicsClientId=c)
            return p.getBasePositionAndOrientation(body, physicsClientId=c)[0][2] / u.length - 1.0

        lift = 0.1 * 9.81 * 3.0  # net acceleration 2 g upward, only while the force acts
        assert step_from_rest(1, 0.0) == pytest.approx(-g * dt * dt, rel=1e-9)
        assert step_from_rest(n, 0.0) == pytest.approx(-g * dt * dt * (n + 1) / (2 * n), rel=1e-9)
        assert step_from_rest(n, lift) == pytest.approx(2 * g * dt * dt * (n + 1) / (2 * n), rel=1e-9)
        assert step_from_rest(1, lift) == pytest.approx(2 * g * dt * dt, rel=1e-9)
    finally:
        world.disconnect(c)


def test_the_touchdown_zone_holds_while_the_lowest_point_is_just_over_the_top_face() -> None:
    cfg = SubstepZonesConfig(touchdown=TouchdownZone(substeps=3, height_mm=0.05))
    s = SubstepSchedule.from_config(cfg, R_PEG, CHAMFER, R_HOLE)
    far = (-3e-3, 3e-3)  # over the top face
    assert s.substeps(*far, 0.04e-3, 1.0) == 3
    assert s.substeps(*far, 0.06e-3, 1.0) == 1  # higher
    assert s.substeps(*far, 0.0, 1.0) == 1  # resting on the face
    assert s.substeps(*far, -0.5e-6, 1.0) == 1  # pressed 0.5 µm in
    # tilted 2°: the tip face's edge is (r − c)·sin θ = 0.158 mm below its centre
    az = math.cos(math.radians(2.0))
    assert s.substeps(*far, 0.2e-3, az) == 3
    assert s.substeps(*far, 0.15e-3, az) == 1  # the edge already 8 µm into the face: landed


def _first_substepped_tick(lookahead_ticks: int) -> tuple[int, float]:
    """The tick at which an episode held in K4 first sub-steps in the touchdown zone, and the part's
    vertical speed then (m/s)."""
    from stiffrl.envs.insertion import InsertionEnv

    base = load_task(TASKS / "peg.yaml")
    zones = SubstepZonesConfig(
        touchdown=TouchdownZone(substeps=3, height_mm=0.05), lookahead_ticks=lookahead_ticks
    )
    physics = base.physics.model_copy(update={"substep_zones": zones})
    env = InsertionEnv(base.model_copy(update={"physics": physics}), diagnostics=False)
    try:
        env.reset(seed=0, options={"offset_mm": (-3.0, 3.0), "hole_error_mm": (0.0, 0.0), "tilt_deg": 0.0})
        ep = env.episode
        k4 = base.action_names.index("K4")
        for _ in range(5):  # 100 ms in whole agent steps: the part still 0.5 mm over the face
            ep.run(k4)
        assert not ep.summary.substep_ticks
        while not ep.done and ep.tick < 1000:
            ep.run(k4, ticks=1)  # then tick by tick (each call is one agent step of the 150)
            if ep.summary.substep_ticks:
                return ep.tick, ep.cell.part_velocity_xyz()[2]
    finally:
        env.close()
    raise AssertionError("the part never reached the touchdown zone")


def test_lookahead_enters_a_zone_as_many_ticks_earlier_as_it_looks_ahead() -> None:
    """Until the first sub-stepped tick the two runs are the same (the lookahead changes only that
    decision), so the part descending at constant speed v reaches the zone's 0.05 mm band carried
    n ticks ahead exactly n ticks earlier (± 1 for the sampling)."""
    tick0, v0 = _first_substepped_tick(0)
    tick8, v8 = _first_substepped_tick(8)
    assert v0 < -1e-3 and v8 < -1e-3  # descending at the reference's speed (≈ 10 mm/s)
    assert abs((tick0 - tick8) - 8) <= 1
