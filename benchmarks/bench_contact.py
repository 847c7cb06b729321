"""Contact benchmark: cost of a physics step, and the contact checks that chose the world configuration.

Usage::

    python benchmarks/bench_contact.py            # µs per stepSimulation: free / sliding / jammed
    python benchmarks/bench_contact.py --wrench   # contact_wrench: float loops vs numpy
    python benchmarks/bench_contact.py --table    # the configuration table of docs/physics.md (minutes)

Run one at a time on an idle core: the numbers are wall-clock times.
"""

from __future__ import annotations

import stiffrl  # noqa: F401 - first, before numpy and torch: it pins their CPU kernels (stiffrl/reproducible.py)

# isort: split
import argparse
import dataclasses
import math
import statistics
import time

import pybullet as p

from stiffrl.sim.contact import contact_wrench, contact_wrench_numpy, jam_depth_geometric_m
from stiffrl.sim.units import Units
from stiffrl.sim.world import PhysicsSettings
from stiffrl.testing.rigs import (
    ForceLimitedServo,
    PegInHoleCell,
    RigidHold,
    build_cell,
    drive_insert,
    push_insert,
)

MM = 1e-3
#: Steps of the 10 N push (3 s): a sustained push makes the wedge creep, so the depth is read at a fixed time.
PUSH_STEPS = 3000
HOLE_D_M = 10.07 * MM
PEG_D_M = 10.05 * MM


def _time_steps(cell: PegInHoleCell, n: int, before_step=None) -> float:
    """Median µs of ``stepSimulation`` over ``n`` steps (in blocks of 50, to read through noise)."""
    blocks = []
    for _ in range(n // 50):
        elapsed = 0.0
        for _ in range(50):
            if before_step is not None:
                before_step()
            t0 = time.perf_counter()
            p.stepSimulation(physicsClientId=cell.client)
            elapsed += time.perf_counter() - t0
        blocks.append(elapsed / 50)
    return 1e6 * statistics.median(blocks)


def bench_steps(settings: PhysicsSettings, n: int = 1000) -> dict[str, float]:
    """µs per step with the peg free in the air, sliding down the bore wall, and jammed at 2°."""
    out = {}
    # Free: the peg hangs 5 mm above the hole, no contact point.
    cell = build_cell(settings, start_gap_m=5 * MM)
    hold = RigidHold(cell.client, cell.peg_id, cell.peg.com_from_tip_m, settings.units)
    out["free"] = _time_steps(cell, n)
    hold.remove()
    cell.close()

    # Sliding: an upright peg pressed sideways against face 0 (1 N) while pushed down the bore (5 mm/s).
    cell = build_cell(settings, start_gap_m=-1 * MM, tip_xy_m=(9e-6, 0.0))
    hold = RigidHold(
        cell.client, cell.peg_id, cell.peg.com_from_tip_m, settings.units, free_axes=[[0, 0, 1], [1, 0, 0]]
    )
    servo = ForceLimitedServo(
        cell.client,
        cell.peg_id,
        settings.units,
        (0, 0, -1),
        5e-3,
        10.0,
        0.11,
        settings.time_step_s,
        settings.gravity_m_s2,
    )
    com = lambda: p.getBasePositionAndOrientation(cell.peg_id, physicsClientId=cell.client)[0]  # noqa: E731

    def press() -> None:
        servo.apply()
        p.applyExternalForce(
            cell.peg_id,
            -1,
            [1.0 * settings.units.force, 0, 0],
            com(),
            p.WORLD_FRAME,
            physicsClientId=cell.client,
        )

    for _ in range(50):
        press()
        p.stepSimulation(physicsClientId=cell.client)
    out["sliding"] = _time_steps(cell, n, press)
    hold.remove()
    cell.close()

    # Jammed: tilted 2°, pushed into the wedge with 10 N and held there.
    cell = build_cell(settings, tilt_deg=2.0)
    push_insert(cell, max_force_n=10.0)
    hold = RigidHold(
        cell.client, cell.peg_id, cell.peg.com_from_tip_m, settings.units, free_axes=[[0, 0, 1], [1, 0, 0]]
    )
    servo = ForceLimitedServo(
        cell.client,
        cell.peg_id,
        settings.units,
        (0, 0, -1),
        2e-3,
        10.0,
        0.11,
        settings.time_step_s,
        settings.gravity_m_s2,
    )
    out["jammed"] = _time_steps(cell, n, servo.apply)
    out["jammed_points"] = len(p.getContactPoints(cell.peg_id, cell.hole_id, physicsClientId=cell.client))
    hold.remove()
    cell.close()
    return out


def bench_wrench(settings: PhysicsSettings, repeats: int = 2000) -> None:
    """µs per contact_wrench call (float loops vs numpy) in the jammed state."""
    for tilt, label in ((2.0, "jammed 2°"), (0.0, "pressed flat on the top face")):
        if tilt:
            cell = build_cell(settings, tilt_deg=tilt)
            push_insert(cell, max_force_n=10.0)
        else:
            cell = build_cell(settings, peg_diameter_m=10.2 * MM, start_gap_m=2e-6)
            push_insert(cell, max_force_n=10.0, lateral_free=False, speed_m_s=0.5e-3)
        tip, _ = cell.tip()
        n_points = len(p.getContactPoints(cell.peg_id, cell.hole_id, physicsClientId=cell.client))
        for fn in (contact_wrench, contact_wrench_numpy):
            t0 = time.perf_counter()
            for _ in range(repeats):
                fn(cell.client, cell.peg_id, cell.hole_id, tip, settings.units)
            us = 1e6 * (time.perf_counter() - t0) / repeats
            print(f"{label:30s} {n_points:3d} points  {fn.__name__:22s} {us:7.1f} µs")
        t0 = time.perf_counter()
        for _ in range(repeats):
            p.getContactPoints(cell.peg_id, cell.hole_id, physicsClientId=cell.client)
        us = 1e6 * (time.perf_counter() - t0) / repeats
        print(f"{'':30s} {'':10s} {'getContactPoints alone':22s} {us:7.1f} µs")
        cell.close()


@dataclasses.dataclass
class Row:
    """One configuration's results."""

    name: str
    entry_mm: float
    stay_out_um: float
    stay_out_pen_um: float
    jam05_mm: float
    jam2_mm: float
    jam_pen_um: float
    push05_mm: float
    push2_mm: float
    push_pen_um: float
    us_contact: float


def decision_suite(name: str, settings: PhysicsSettings) -> Row:
    """The checks of docs/physics.md for one configuration."""
    # 20 µm clearance, vertical, pushed with 10 N at 5 mm/s: enters to the bore depth?
    cell = build_cell(settings)
    entry = push_insert(cell, max_force_n=10.0, speed_m_s=5e-3)
    cell.close()
    # −5 µm interference (peg 10.075 mm), pushed with 20 N, landing at 0.5 mm/s: stays out?
    cell = build_cell(settings, peg_diameter_m=10.075 * MM, start_gap_m=5e-6)
    stay = push_insert(cell, max_force_n=20.0, speed_m_s=0.5e-3, lateral_free=False)
    cell.close()
    jams, pushes = {}, {}
    for tilt in (0.5, 2.0):
        cell = build_cell(settings, tilt_deg=tilt)
        jams[tilt] = drive_insert(cell, stop_force_n=5.0)
        cell.close()
        cell = build_cell(settings, tilt_deg=tilt)
        pushes[tilt] = push_insert(cell, max_force_n=10.0, max_steps=PUSH_STEPS)
        cell.close()
    us = [r.us_per_contact_step for r in (*jams.values(), *pushes.values(), stay)]
    return Row(
        name=name,
        entry_mm=entry.depth_m / MM,
        stay_out_um=stay.depth_m / 1e-6,
        stay_out_pen_um=stay.final_geometric_penetration_m / 1e-6,
        jam05_mm=jams[0.5].depth_m / MM,
        jam2_mm=jams[2.0].depth_m / MM,
        jam_pen_um=max(r.max_geometric_penetration_m for r in jams.values()) / 1e-6,
        push05_mm=pushes[0.5].depth_m / MM,
        push2_mm=pushes[2.0].depth_m / MM,
        push_pen_um=max(r.final_geometric_penetration_m for r in pushes.values()) / 1e-6,
        us_contact=statistics.mean(us),
    )


def table_configurations() -> dict[str, PhysicsSettings]:
    """The configurations measured for docs/physics.md (unlisted fields: the defaults)."""
    m, mm = Units(1.0), Units(1000.0)
    base = PhysicsSettings()
    r = dataclasses.replace
    # The prototype's metre world: margin 0 on peg and hole, contactBreakingThreshold 1e-4.
    metres = r(base, units=m, collision_margin_m=0.0, contact_breaking_threshold=1e-4)
    millimetres = r(base, units=mm, collision_margin_m=1e-6)
    return {
        "m, margin 0, SI 50": r(metres, num_solver_iterations=50),
        "m, margin 0, SI 200": r(metres, num_solver_iterations=200),
        "m, margin 0, SI 500": r(metres, num_solver_iterations=500),
        "m, margin 0, Dantzig": r(metres, constraint_solver="dantzig"),
        "mm, margin 1 µm, SI 50": r(millimetres, num_solver_iterations=50),
        "mm, margin 1 µm, SI 200": r(millimetres, num_solver_iterations=200),
        "mm, margin 1 µm, SI 500 (default)": r(millimetres, num_solver_iterations=500),
        "mm, margin 1 µm, SI 500, breaking 1e-4": r(millimetres, contact_breaking_threshold=1e-4),
        "mm, margin 0, SI 500": r(millimetres, collision_margin_m=0.0),
        "mm, margin 1 µm, Dantzig": r(millimetres, constraint_solver="dantzig"),
    }


def print_table(only: list[str] | None = None) -> None:
    """Run the decision suite over the configurations and print a markdown table."""
    g05 = jam_depth_geometric_m(HOLE_D_M, PEG_D_M, math.radians(0.5)) / MM
    g2 = jam_depth_geometric_m(HOLE_D_M, PEG_D_M, math.radians(2.0)) / MM
    print(f"geometric jam depth: 0.5° {g05:.4f} mm, 2° {g2:.4f} mm")
    print(
        "| configuration | entry depth (mm) | stay-out depth / overlap (µm) | jam 0.5° mm (err) "
        "| jam 2° mm (err) | max jam overlap (µm) | 10 N push, 0.5° / 2° mm (err), overlap µm "
        "| µs/step in contact |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, settings in table_configurations().items():
        if only and not any(o in name for o in only):
            continue
        r = decision_suite(name, settings)
        print(
            f"| {r.name} | {r.entry_mm:.3f} | {r.stay_out_um:.2f} / {r.stay_out_pen_um:.2f} "
            f"| {r.jam05_mm:.3f} ({100 * (r.jam05_mm / g05 - 1):+.1f} %) "
            f"| {r.jam2_mm:.3f} ({100 * (r.jam2_mm / g2 - 1):+.1f} %) | {r.jam_pen_um:.2f} "
            f"| {r.push05_mm:.3f} ({100 * (r.push05_mm / g05 - 1):+.0f} %) / {r.push2_mm:.3f} "
            f"({100 * (r.push2_mm / g2 - 1):+.0f} %), {r.push_pen_um:.1f} | {r.us_contact:.0f} |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--table", action="store_true", help="run the configuration table (minutes)")
    parser.add_argument(
        "--only", nargs="*", help="with --table: configurations whose name contains one of these"
    )
    parser.add_argument("--wrench", action="store_true", help="time contact_wrench, float loops vs numpy")
    args = parser.parse_args()
    if args.table:
        print_table(args.only)
        return
    settings = PhysicsSettings()
    if args.wrench:
        bench_wrench(settings)
        return
    print(f"default PhysicsSettings: {settings}")
    result = bench_steps(settings)
    for key in ("free", "sliding", "jammed"):
        print(f"stepSimulation {key:8s} {result[key]:8.1f} µs")
    print(f"contact points when jammed: {result['jammed_points']}")
    print(f"real-time factor of physics alone, jammed: {1e6 * settings.time_step_s / result['jammed']:.1f}x")


if __name__ == "__main__":
    main()
