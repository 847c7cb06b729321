"""The top-face solver mode and the contact diagnostics: what they change and what they must not."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from stiffrl.config import load_task
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.sim.contact import contact_wrench
from stiffrl.sim.world import PhysicsSettings
from stiffrl.testing import rigs

TASKS = Path(__file__).resolve().parents[2] / "tasks"


@pytest.mark.parametrize("iterations", [20, 500])
def test_top_face_contact_holds_a_chamfered_peg_at_the_surface_settings(iterations: int) -> None:
    """A chamfered peg pressed on the block's top face (5 N down, 0.3 N sideways, μ = 0.1): static
    friction must carry the side load exactly (sticking: 0.3 < 0.1 × 5.98 N), the peg must not creep
    by more than a µm, and the face must not sink in — with the surface mode's 20 iterations and no
    SAT as with the full 500 + SAT."""
    sat = iterations == 500
    s = dataclasses.replace(PhysicsSettings(), enable_sat=sat, num_solver_iterations=iterations)
    cell = rigs.build_cell(
        dataclasses.replace(s, contact_breaking_threshold=1e-4),
        tip_chamfer_m=0.5e-3,
        tip_xy_m=(-3e-3, 3e-3),
        friction=0.1,
        start_gap_m=1e-6,
    )
    u, c, peg = s.units, cell.client, cell.peg_id
    try:

        def push(fx: float) -> None:
            pos = p.getBasePositionAndOrientation(peg, physicsClientId=c)[0]
            p.applyExternalForce(
                peg, -1, [fx * u.force, 0, -5 * u.force], pos, p.WORLD_FRAME, physicsClientId=c
            )
            p.stepSimulation(physicsClientId=c)

        for _ in range(50):
            push(0.0)
        x0 = p.getBasePositionAndOrientation(peg, physicsClientId=c)[0][0] / u.length
        ratios, depths = [], []
        for _ in range(300):
            push(0.3)
            w, n, depth = contact_wrench(c, peg, cell.hole_id, (0.0, 0.0, 0.0), u)
            assert n > 0
            ratios.append(-w[0] / w[2])
            depths.append(depth)
        x1 = p.getBasePositionAndOrientation(peg, physicsClientId=c)[0][0] / u.length
    finally:
        p.disconnect(c)
    weight = 0.1 * 9.81
    assert np.mean(ratios[50:]) == pytest.approx(0.3 / (5.0 + weight), rel=0.02)
    assert abs(x1 - x0) < 2e-6
    assert max(depths) < 1e-6


def test_the_cell_switches_solver_settings_and_diagnostics_do_not_change_the_dynamics() -> None:
    task = load_task(TASKS / "peg.yaml")
    assert task.physics.surface is not None
    traj = {}
    for diagnostics in (True, False):
        env = InsertionEnv(task, diagnostics=diagnostics)
        try:
            obs, info = env.reset(seed=5, options={"offset_mm": (-3.0, 3.0), "hole_error_mm": (0.0, 0.0)})
            cell = env.episode.cell
            modes, rows = [], [obs]
            for _ in range(40):  # 0.8 s: the tip lands and slides on the top face
                obs, _, done, _, info = env.step(0)
                rows.append(obs)
                params = p.getPhysicsEngineParameters(physicsClientId=cell.client)
                modes.append(params["numSolverIterations"])
                if done:
                    break
            traj[diagnostics] = np.array(rows)
            if diagnostics:
                assert info["peak_contact_force_N"] > 0.0
                assert info["max_penetration_geometric_m"] is not None
            else:
                assert info["peak_contact_force_N"] == 0.0
                assert info["max_penetration_geometric_m"] is None
        finally:
            env.close()
        # surface mode once the tip is on the top face, 3 mm from the bore
        assert modes[-1] == task.physics.surface.solver_iterations
    assert np.array_equal(traj[True], traj[False])


def test_full_settings_return_at_the_bore() -> None:
    """The oracle inserts; by the time the peg is in the bore the full solver count is back."""
    task = load_task(TASKS / "peg.yaml")
    env = InsertionEnv(task)
    from stiffrl.agents.baselines import OraclePolicy

    policy = OraclePolicy(task)
    try:
        obs, info = env.reset(seed=3)
        policy.reset(np.random.default_rng(0))
        seen = set()
        done = False
        while not done:
            obs, _, done, _, info = env.step(policy.act(obs, info))
            seen.add(
                p.getPhysicsEngineParameters(physicsClientId=env.episode.cell.client)["numSolverIterations"]
            )
        assert info["success"], info["failure_reason"]
        full = env.episode.cell.solver_modes[0][0]
        assert seen == {full, task.physics.surface.solver_iterations}
        assert (
            p.getPhysicsEngineParameters(physicsClientId=env.episode.cell.client)["numSolverIterations"]
            == full
        )
    finally:
        env.close()
