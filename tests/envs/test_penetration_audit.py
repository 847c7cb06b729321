"""diagnostics.penetration_check: the per-tick overlap audit measures without changing the dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from stiffrl.config import MouthZone, SubstepZonesConfig, load_task
from stiffrl.experiments import rollout as ro
from stiffrl.io.results import Results, read_summary, write_results


@pytest.mark.slow
def test_every_tick_audit_sees_at_least_the_sampled_check_and_changes_nothing_else() -> None:
    task = load_task("tasks/peg-paper-kr50.yaml")
    audited = task.model_copy(
        update={"diagnostics": task.diagnostics.model_copy(update={"penetration_check": "every_tick"})}
    )
    job = ro.make_jobs(1, 1)  # seed 1, episode 0: the cylinder's end catches the rim (README "Penetration")
    (sampled,) = ro.run_episodes(task, "oracle", job, record=True)
    (every,) = ro.run_episodes(audited, "oracle", job, record=True)
    a, b = dict(sampled.summary), dict(every.summary)
    geo_a, geo_b = a.pop("max_penetration_geometric_m"), b.pop("max_penetration_geometric_m")
    assert a == b  # the same episode: diagnostics never touch the dynamics
    for name, trace in sampled.traces.items():
        np.testing.assert_array_equal(trace, every.traces[name], err_msg=name)
    assert a["success"]
    # the audit checks every contact tick, a superset of the sampled ticks, and here finds far more
    assert geo_b >= geo_a
    assert geo_b > 20e-6


@pytest.mark.slow
def test_with_three_substeps_the_overlap_shrinks_to_a_few_um_at_every_tick() -> None:
    """The per-tick overlap of the default 1 ms step (tens of µm at the bore's mouth, above) is the
    step's: with 3 Bullet sub-steps the same episode stays under 6 µm at every tick (5.41 µm measured
    since the audit covers ticks without contact points; under 5 µm on the contact ticks alone)."""
    task = load_task("tasks/peg-paper-kr50.yaml")
    fine = task.model_copy(
        update={
            "physics": task.physics.model_copy(update={"substeps": 3}),
            "diagnostics": task.diagnostics.model_copy(update={"penetration_check": "every_tick"}),
        }
    )
    (rec,) = ro.run_episodes(fine, "oracle", ro.make_jobs(1, 1), record=False)
    assert rec.summary["success"]
    assert 0.0 < rec.summary["max_penetration_geometric_m"] < 6e-6


def _with_mouth_zone(task, substeps: int = 10):  # type: ignore[no-untyped-def]
    zones = SubstepZonesConfig(mouth=MouthZone(substeps=substeps))
    return task.model_copy(update={"physics": task.physics.model_copy(update={"substep_zones": zones})})


@pytest.mark.slow
def test_the_mouth_zone_brings_a_chamfer_end_release_under_5_um_where_one_step_does_not(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """tasks/peg.yaml, oracle, seed 1, episode 2 at 0°: at the 1 ms step the rim passes the chamfer's
    end and the released peg swings tens of µm into the wall within one step (docs/physics.md,
    "Sub-steps where the step matters"). With 10 sub-steps at the bore's mouth only, every tick stays
    under 5 µm, the episode succeeds as fast, and fewer than one tick in ten runs sub-stepped; the
    results file records how many did."""
    task = load_task("tasks/peg.yaml")
    audited = task.model_copy(
        update={"diagnostics": task.diagnostics.model_copy(update={"penetration_check": "every_tick"})}
    )
    job = ro.make_jobs(1, 1, {"tilt_deg": 0.0}, start=2)
    (plain,) = ro.run_episodes(audited, "oracle", job)
    (zoned,) = ro.run_episodes(_with_mouth_zone(audited), "oracle", job)
    a, b = plain.summary, zoned.summary
    assert a["success"] and b["success"]
    assert a["max_penetration_geometric_m"] > 20e-6
    assert 0.0 < b["max_penetration_geometric_m"] < 5e-6
    assert abs(a["execution_time_s"] - b["execution_time_s"]) < 0.02
    ticks = round(b["t_end_s"] / task.dt)
    assert 0 < b["substep_ticks"] < 0.1 * ticks
    assert "substep_ticks" not in a
    out = tmp_path / "zoned.h5"
    write_results(out, Results({"kind": "evaluation"}, [plain, zoned]), traces=False)
    assert list(read_summary(out)["substep_ticks"]) == [-1, b["substep_ticks"]]
