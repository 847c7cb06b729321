"""diagnostics.penetration_check: the per-tick overlap audit measures without changing the dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from stiffrl.config import load_task
from stiffrl.experiments import rollout as ro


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
def test_with_three_substeps_the_overlap_stays_under_5_um_at_every_tick() -> None:
    """The per-tick overlap of the default 1 ms step (tens of µm at the bore's mouth, above) is the
    step's: with 3 Bullet sub-steps the same episode keeps every contact tick under 5 µm."""
    task = load_task("tasks/peg-paper-kr50.yaml")
    fine = task.model_copy(
        update={
            "physics": task.physics.model_copy(update={"substeps": 3}),
            "diagnostics": task.diagnostics.model_copy(update={"penetration_check": "every_tick"}),
        }
    )
    (rec,) = ro.run_episodes(fine, "oracle", ro.make_jobs(1, 1), record=False)
    assert rec.summary["success"]
    assert 0.0 < rec.summary["max_penetration_geometric_m"] < 5e-6
