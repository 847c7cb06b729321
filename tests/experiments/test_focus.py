"""``dqn.focus``: training hole errors drawn where recent training episodes failed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_actors import reversed_collector
from test_train import TINY, Corridor, _assert_same_run

from stiffrl.config import DQNConfig, FocusConfig, HoleErrorDistribution, task_from_yaml_text
from stiffrl.experiments.focus import cell_of, draw_focus, failure_rates
from stiffrl.experiments.train import TrainError, _episode_columns, train
from stiffrl.io.trainlog import read_trainlog

SQUARE = HoleErrorDistribution(distribution="square", half_width_mm=3.0)


class HiddenHole(Corridor):
    """The corridor with an unobserved hole error: drawn uniformly in ±3 mm (or given as the
    ``hole_error_mm`` reset option), reported in ``info["hole_error_m"]``; every move slips when
    e_x > 1 mm — the region a uniform draw visits one time in six and the learner fails in."""

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        obs, info = super().reset(seed=seed)
        if options and "hole_error_mm" in options:
            self.err = np.asarray(options["hole_error_mm"], dtype=float)
        else:
            self.err = self.np_random.uniform(-3.0, 3.0, 2)
        self.slip = 1.0 if self.err[0] > 1.0 else 0.05
        return obs, info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, r, term, trunc, info = super().step(action)
        return obs, r, term, trunc, {**info, "hole_error_m": self.err * 1e-3}


FOCUS = TINY.model_copy(
    update={
        "actors": 3,
        "pipeline": True,
        "eval_every_episodes": 6,
        "focus": FocusConfig(fraction=0.6, bins=3, window=5),
    }
)


def _run(run_dir: Path, episodes: int, cfg: DQNConfig = FOCUS, **kw: Any) -> Any:
    return train(
        HiddenHole,
        "hidden-hole",
        cfg,
        episodes,
        4,
        run_dir,
        record_steps=True,
        episode_info=_episode_columns,
        focus_distribution=SQUARE,
        **kw,
    )


_fresh_envs_reversed = reversed_collector(HiddenHole)


# ------------------------------------------------------------------------------------ pieces
def test_cells_cut_the_square_row_by_row() -> None:
    ex = np.array([-3.0, -1.01, -0.99, 0.0, 2.99, 3.0, 3.01, np.nan, 0.0])
    ey = np.array([-3.0, -3.0, -3.0, 0.0, 3.0, 3.0, 0.0, 0.0, -3.5])
    assert cell_of(SQUARE, 3, ex, ey).tolist() == [0, 0, 1, 4, 8, 8, -1, -1, -1]


def test_failure_rates_count_the_last_window_of_each_cell_with_a_prior() -> None:
    cfg = FocusConfig(bins=2, window=3)
    # cell 0 (x<0, y<0): F F S S S (last 3: S S S); cell 3 (x>0, y>0): F F; cells 1, 2 unseen
    ex = [-1, -1, -1, -1, -1, 1, 1]
    ey = [-1, -1, -1, -1, -1, 1, 1]
    ok = [0, 0, 1, 1, 1, 0, 0]
    rates = failure_rates(cfg, SQUARE, ex, ey, ok)
    np.testing.assert_allclose(rates, [1 / 5, 1 / 2, 1 / 2, 3 / 4])


def test_a_focused_draw_lies_in_a_cell_chosen_by_its_failure_rate() -> None:
    cfg = FocusConfig(fraction=1.0, bins=3, window=5)
    rates = np.full(9, 1 / 7)
    rates[5] = 6 / 7  # cell (iy 1, ix 2): x in [1, 3], y in [−1, 1]
    draws = np.array([draw_focus(cfg, SQUARE, 0, i, rates) for i in range(600)])
    cells = cell_of(SQUARE, 3, draws[:, 0], draws[:, 1])
    share = float(np.mean(cells == 5))
    assert 6 / 14 - 0.06 < share < 6 / 14 + 0.06  # 6/7 of a total 14/7
    assert draw_focus(cfg, SQUARE, 0, 7, rates) == draw_focus(cfg, SQUARE, 0, 7, rates)  # its own stream
    half = FocusConfig(fraction=0.3, bins=3)
    focused = [draw_focus(half, SQUARE, 1, i, rates) is not None for i in range(1000)]
    assert 0.25 < np.mean(focused) < 0.35
    # power 3: weights 6³ against 8 × 1³, so cell 5 gets 216/224 of the draws
    sharp = FocusConfig(fraction=1.0, bins=3, window=5, power=3.0)
    draws = np.array([draw_focus(sharp, SQUARE, 0, i, rates) for i in range(600)])
    share = float(np.mean(cell_of(SQUARE, 3, draws[:, 0], draws[:, 1]) == 5))
    assert 216 / 224 - 0.03 < share <= 1.0


# ------------------------------------------------------------------------------------- a run
def test_a_focused_run_draws_where_it_fails_and_is_the_same_however_collected_or_resumed(
    tmp_path: Path,
) -> None:
    _run(tmp_path / "a", 90)
    eps = read_trainlog(tmp_path / "a" / "train.h5").episodes()
    focused = eps["focus"] > 0.5
    assert 0.5 < focused.mean() < 0.7  # fraction 0.6
    hard = eps["hole_error_x_mm"] > 1.0  # one third of the square: the cells ix = 2 of 3
    assert eps["success"][hard].sum() == 0 and eps["success"][~hard].mean() > 0.5
    # uniform draws land there a third of the time; focused ones, once each cell's window holds
    # its failures (rate 6/7 against ≈ 0.4 elsewhere), about half the time
    late = eps["episode"] > 45
    assert abs(hard[~focused].mean() - 1 / 3) < 0.06
    assert hard[focused & late].mean() > 0.42
    # the same run from other envs, out of order, and split at an evaluation and resumed
    _run(tmp_path / "b", 90, collector=_fresh_envs_reversed)
    _assert_same_run(tmp_path / "a", tmp_path / "b")
    _run(tmp_path / "c", 24)
    _run(tmp_path / "c", 90, resume=True)
    _assert_same_run(tmp_path / "a", tmp_path / "c")


def test_focus_needs_the_distribution_actors_and_a_square() -> None:
    with pytest.raises(TrainError, match="focus"):
        train(HiddenHole, "h", FOCUS, 3, 0, Path("/nonexistent/never-made"))
    with pytest.raises(ValueError, match="focus needs actors"):
        DQNConfig(focus=FocusConfig())
    yaml = (Path(__file__).resolve().parents[2] / "tasks" / "peg.yaml").read_text()
    disc = yaml.replace("distribution: square", "distribution: disc").replace(
        "half_width_mm: 3.5", "radius_mm: 3.5"
    )
    with pytest.raises(Exception, match=r"dqn\.focus"):
        task_from_yaml_text(disc + "\ndqn: {actors: 4, focus: {fraction: 0.5}}\n")
