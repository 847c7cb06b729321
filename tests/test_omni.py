"""tasks/peg-omni.yaml: the four-quadrant action set (issue 15, item 4)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from stiffrl.config import load_task
from stiffrl.experiments.design import design_and_analyse
from stiffrl.experiments.rollout import make_jobs, run_episodes

TASKS = Path(__file__).resolve().parents[1] / "tasks"
OMNI = TASKS / "peg-omni.yaml"
_TOWARD = re.compile(r"slide toward ([+-][xy])(?: and ([+-][xy]))?")


def _note_direction(note: str) -> np.ndarray | None:
    """The unit x-y direction a matrix's note says it slides (None: the note names no slide)."""
    m = _TOWARD.match(note)
    if m is None:
        return None
    v = np.zeros(2)
    for word in filter(None, m.groups()):
        v["xy".index(word[1])] += 1.0 if word[0] == "+" else -1.0
    return v / np.linalg.norm(v)


def test_every_action_deflects_the_way_its_note_says() -> None:
    """The deflection K⁻¹·(+1 N f_z) of `stiffrl design-stiffness` points where the note says:
    8 slide directions 45° apart, each 1.375 mm sideways (K2's), and K4 straight up."""
    task = load_task(OMNI)
    reports = {r.name: r for r in design_and_analyse(OMNI, None).reports}
    assert list(reports) == task.action_names and len(reports) == 9
    seen = []
    for name in task.action_names:
        note = task.stiffness.matrices[name].note
        assert note is not None, name
        d = reports[name].fz_deflection[:3]
        lateral = np.hypot(d[0], d[1])
        want = _note_direction(note)
        if want is None:
            assert name == "K4" and note.startswith("insertion")
            assert lateral < 1e-12 and d[2] > 0
            continue
        assert lateral == pytest.approx(1.375e-3, rel=1e-9), name
        assert d[2] == pytest.approx(2.625e-3, rel=1e-9), name
        np.testing.assert_allclose(d[:2] / lateral, want, atol=1e-9, err_msg=name)
        seen.append(round(math.degrees(math.atan2(want[1], want[0]))) % 360)
        assert reports[name].symmetric and all(reports[name].stable_at.values()), name
    assert sorted(seen) == [0, 45, 90, 135, 180, 225, 270, 315]


def test_omni_starts_over_the_believed_hole_with_a_disc_error() -> None:
    task = load_task(OMNI)
    assert tuple(task.initial.offset.center_mm) == (0.0, 0.0)
    err = task.initial.hole_error
    assert err.distribution == "disc" and err.radius_mm == 3.0
    draws = np.array([err.draw(np.random.default_rng(i)) for i in range(2000)])
    r = np.hypot(draws[:, 0], draws[:, 1])
    assert r.max() <= 3.0 and r.max() > 2.9
    # every quadrant drawn about equally (uniform over the disc)
    quadrant = (draws[:, 0] > 0).astype(int) * 2 + (draws[:, 1] > 0).astype(int)
    assert np.bincount(quadrant, minlength=4).min() > 400


@pytest.mark.slow
def test_the_oracle_inserts_where_the_paper_quadrant_has_no_matrix() -> None:
    """A hole toward −x and +y of the start (no matrix of K1–K4 slides that way): the direction
    oracle slides there with K1-x+y and inserts."""
    task = load_task(OMNI)
    (rec,) = run_episodes(
        task, "oracle", make_jobs(3, 1, {"hole_error_mm": (-1.8, 1.6), "tilt_deg": 0.0}), record=True
    )
    assert rec.summary["success"], rec.summary
    names = [task.action_names[a] for a in rec.actions.tolist()]
    assert "K1-x+y" in names and names[-1] == "K4"
    assert not {"K1", "K2", "K3"} & set(names)
