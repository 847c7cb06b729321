"""The training loop: it learns, it is deterministic, a resumed run equals an uninterrupted one."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import h5py
import numpy as np
import pytest
import torch
from gymnasium import spaces

from stiffrl.agents.dqn import load_policy
from stiffrl.analysis import learning_curve, t_quantile
from stiffrl.config import DQNConfig, PrioritizedConfig
from stiffrl.experiments.train import (
    TrainError,
    eval_episode_seed,
    evaluate_greedy,
    load_checkpoint,
    run_info,
    run_name,
    train,
    train_episode_seed,
)
from stiffrl.io.trainlog import TrainLog, TrainLogError, differing_columns, read_trainlog
from stiffrl.reproducible import kernel_report

torch.set_num_threads(1)


class Corridor(gym.Env[np.ndarray, np.int64]):
    """1-D corridor 0…L, one-hot observation; action 2 moves right, 0 left, others stay.

    Starts uniformly in 0…L−2; a move fails with probability ``slip`` (from ``np_random``, so the
    reset seed matters). Reaching L: success, reward 1 − t/max_steps, ``execution_time_s`` = 0.02 t.
    Step ``max_steps``: failure, reward −1 (terminated, like InsertionEnv's step limit).
    """

    def __init__(self, length: int = 5, max_steps: int = 20, n_actions: int = 3, slip: float = 0.1) -> None:
        self.length, self.max_steps, self.slip = length, max_steps, slip
        self.action_space = spaces.Discrete(n_actions)
        self.observation_space = spaces.Box(0.0, 1.0, (length + 1,), np.float32)
        self.x = self.t = 0

    def _obs(self) -> np.ndarray:
        o = np.zeros(self.length + 1, np.float32)
        o[self.x] = 1.0
        return o

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.x, self.t = int(self.np_random.integers(0, self.length - 1)), 0
        return self._obs(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        move = {0: -1, 2: 1}.get(int(action), 0)
        if self.np_random.random() < self.slip:
            move = 0
        self.x = min(max(self.x + move, 0), self.length)
        self.t += 1
        if self.x == self.length:
            return (
                self._obs(),
                1.0 - self.t / self.max_steps,
                True,
                False,
                {"success": True, "execution_time_s": 0.02 * self.t},
            )
        if self.t >= self.max_steps:
            return self._obs(), -1.0, True, False, {"success": False}
        return self._obs(), 0.0, False, False, {"success": False}


class Interrupting(Corridor):
    """Raises KeyboardInterrupt (as Ctrl-C would) at its ``at_step``-th step or ``at_reset``-th reset."""

    def __init__(self, at_step: int | None = None, at_reset: int | None = None) -> None:
        super().__init__()
        self.at_step, self.at_reset, self.n_steps, self.n_resets = at_step, at_reset, 0, 0

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict]:
        self.n_resets += 1
        if self.n_resets == self.at_reset:
            raise KeyboardInterrupt
        return super().reset(**kwargs)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.n_steps += 1
        if self.n_steps == self.at_step:
            raise KeyboardInterrupt
        return super().step(action)


# Tiny and busy: learning from step 11, a 50-row buffer that wraps, target syncs every 5 steps.
TINY = DQNConfig(
    hidden=[16, 16],
    buffer_size=50,
    batch_size=8,
    target_sync_steps=5,
    learning_starts=10,
    epsilon_decay=0.8,
    eval_every_episodes=3,
    eval_episodes=3,
)

TOY = DQNConfig(
    hidden=[32, 32],
    learning_rate=3e-3,
    gamma=0.95,
    buffer_size=2000,
    batch_size=32,
    target_sync_steps=50,
    epsilon_decay=0.97,
    learning_starts=200,  # > the first 10 episodes' steps: the first evaluation sees the initial net
    eval_every_episodes=10,
    eval_episodes=10,
)


def _same(a: object, b: object) -> bool:
    """Recursive exact equality; tensors bitwise, NaN equal to NaN."""
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def _assert_same_run(d1: Path, d2: Path) -> None:
    """Identical logs (but wall_s), evaluations, agent state (nets, optimiser, buffer, RNGs), best.pt."""
    l1, l2 = read_trainlog(d1 / "train.h5"), read_trainlog(d2 / "train.h5")
    e1, e2 = l1.episodes(), l2.episodes()
    assert e1.keys() == e2.keys()
    assert differing_columns(e1, e2) == []
    v1, v2 = l1.evals(), l2.evals()
    assert v1["wall_s"].shape == v2["wall_s"].shape  # the run's clock at each evaluation
    assert differing_columns(v1, v2) == []
    assert _same(l1.steps(), l2.steps())
    c1, c2 = load_checkpoint(d1 / "latest.pt"), load_checkpoint(d2 / "latest.pt")
    assert _same(c1["agent"], c2["agent"])
    assert c1["episodes_done"] == c2["episodes_done"]
    assert _same(c1["best"], c2["best"])
    b1, b2 = (torch.load(d / "best.pt", weights_only=True) for d in (d1, d2))
    key = "members" if "members" in b1 else "weights"  # an ensemble (dqn.bootstrap's heads) or one net
    assert _same(b1[key], b2[key])


def _run(run_dir: Path, episodes: int = 6, seed: int = 0, cfg: DQNConfig = TINY, **kw: Any) -> Any:
    kw.setdefault("record_steps", True)
    return train(kw.pop("factory", Corridor), "corridor", cfg, episodes, seed, run_dir, **kw)


# ----------------------------------------------------------------------------------- learning
def test_dqn_learns_the_corridor(tmp_path: Path) -> None:
    res = train(Corridor, "corridor", TOY, 150, 3, tmp_path, meta={"normalisation": "one-hot position"})
    log = read_trainlog(tmp_path / "train.h5")
    ev = log.evals()
    # evaluations after 10, 20, …, 150 episodes; the first one is the untrained network's
    assert ev["episode"].tolist() == list(range(10, 151, 10))
    assert ev["success_rate"][0] <= 0.2
    assert ev["success_rate"][-3:].mean() >= 0.9
    assert res.best_eval is not None and res.best_eval.success_rate == 1.0
    _, mean, lo, hi = learning_curve(log)
    assert mean[19] < 0.0  # the first 20 episodes mostly fail (−1)
    assert mean[-1] > 0.6  # optimal is ≈ 0.8–0.9 (2–5 steps of 20), less ε and slips
    assert np.all(lo[1:] <= mean[1:]) and np.all(mean[1:] <= hi[1:])
    # best.pt is a policy file that drives the env greedily through the Policy protocol
    policy = load_policy(tmp_path / "best.pt", expect_obs_dim=6, expect_n_actions=3)
    assert policy.meta["normalisation"] == "one-hot position" and policy.meta["task_name"] == "corridor"
    rate, mean_ret, mean_t = evaluate_greedy(
        lambda o: policy.act(o, {}), Corridor(), [eval_episode_seed(j) for j in range(10)]
    )
    assert rate == res.best_eval.success_rate
    assert mean_ret == pytest.approx(res.best_eval.mean_return, abs=1e-12)
    assert 0.02 <= mean_t <= 0.02 * 6  # a greedy success takes 2–5 steps (+ slips) of 20 ms
    assert res.time_in_env_s + res.time_in_learning_s <= res.wall_s
    assert res.episodes_done == 150
    # each evaluation's wall clock: the run's, growing, and the last one within the run's total
    assert np.all(ev["wall_s"] > 0) and np.all(np.diff(ev["wall_s"]) > 0)
    assert ev["wall_s"][-1] <= res.wall_s + 1e-9
    assert ev["wall_s"][-1] == log.attrs["wall_s"]  # the file's clock counts its last evaluation
    assert log.attrs["cpu_kernels"] == kernel_report()  # the numerical kernels it ran (reproducible.py)


# ------------------------------------------------------------------------ determinism, resume
def test_same_seed_gives_identical_runs(tmp_path: Path) -> None:
    _run(tmp_path / "a")
    _run(tmp_path / "b")
    _assert_same_run(tmp_path / "a", tmp_path / "b")
    _run(tmp_path / "c", seed=1)
    ea, ec = (read_trainlog(tmp_path / d / "train.h5").episodes() for d in "ac")
    assert not np.array_equal(ea["return"], ec["return"]) or not np.array_equal(ea["steps"], ec["steps"])


def test_split_run_equals_straight_run(tmp_path: Path) -> None:
    straight = _run(tmp_path / "straight", 6)
    first = _run(tmp_path / "split", 3)
    assert first.episodes_done == 3
    assert load_checkpoint(tmp_path / "split" / "latest.pt")["agent"]["grad_steps"] > 0  # it learnt
    second = _run(tmp_path / "split", 6, resume=True)
    assert second.episodes_done == 6
    assert second.best_eval == straight.best_eval
    _assert_same_run(tmp_path / "straight", tmp_path / "split")
    # resuming a finished run trains nothing and keeps the files
    again = _run(tmp_path / "split", 6, resume=True)
    assert again.episodes_done == 6
    _assert_same_run(tmp_path / "straight", tmp_path / "split")


def test_interrupted_run_resumes_exactly(tmp_path: Path) -> None:
    _run(tmp_path / "straight", 6, eval_env_factory=Corridor)
    # Interrupt mid-way through the first episode that starts with the 50-row buffer already full,
    # so rolling the partial episode back must restore overwritten rows.
    ep = read_trainlog(tmp_path / "straight" / "train.h5").episodes()
    k = next(i for i in range(1, 6) if ep["env_steps"][i - 1] >= TINY.buffer_size and ep["steps"][i] >= 2)
    at = int(ep["env_steps"][k - 1] + ep["steps"][k] // 2 + 1)
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path / "cut", 6, eval_env_factory=Corridor, factory=lambda: Interrupting(at_step=at))
    ck = load_checkpoint(tmp_path / "cut" / "latest.pt")
    log = read_trainlog(tmp_path / "cut" / "train.h5")
    assert ck["episodes_done"] == len(log) == ck["agent"]["episodes"] == k
    # at − 1 steps were observed; the checkpoint holds the state at the end of episode k
    assert ck["agent"]["env_steps"] == log.episodes()["env_steps"][-1] == ep["env_steps"][k - 1] < at - 1
    assert ck["agent"]["buffer"]["size"] == TINY.buffer_size
    _run(tmp_path / "cut", 6, resume=True, eval_env_factory=Corridor)
    _assert_same_run(tmp_path / "straight", tmp_path / "cut")


def test_a_prioritized_run_with_two_gradient_steps_resumes_exactly(tmp_path: Path) -> None:
    """dqn.prioritized and dqn.gradient_steps through a cut and a resume: the same run."""
    cfg = TINY.model_copy(update={"gradient_steps": 2, "prioritized": PrioritizedConfig(beta_steps=40)})
    _run(tmp_path / "straight", 6, cfg=cfg, eval_env_factory=Corridor)
    _run(tmp_path / "uniform", 6, eval_env_factory=Corridor)
    ep = read_trainlog(tmp_path / "straight" / "train.h5").episodes()
    assert (
        ep["mean_loss"].tolist()
        != read_trainlog(tmp_path / "uniform" / "train.h5").episodes()["mean_loss"].tolist()
    )
    k = next(i for i in range(1, 6) if ep["env_steps"][i - 1] >= TINY.buffer_size and ep["steps"][i] >= 2)
    at = int(ep["env_steps"][k - 1] + ep["steps"][k] // 2 + 1)  # inside an episode, the buffer full
    with pytest.raises(KeyboardInterrupt):
        _run(
            tmp_path / "cut", 6, cfg=cfg, eval_env_factory=Corridor, factory=lambda: Interrupting(at_step=at)
        )
    assert "priorities" in load_checkpoint(tmp_path / "cut" / "latest.pt")["agent"]["buffer"]
    _run(tmp_path / "cut", 6, cfg=cfg, eval_env_factory=Corridor, resume=True)
    _assert_same_run(tmp_path / "straight", tmp_path / "cut")


def test_interrupt_during_an_evaluation_resumes_exactly(tmp_path: Path) -> None:
    _run(tmp_path / "straight", 9, eval_env_factory=Corridor)
    # 3 evaluation episodes per evaluation: the 5th reset is inside the second one (after episode 6)
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path / "cut", 9, eval_env_factory=lambda: Interrupting(at_reset=5))
    assert load_checkpoint(tmp_path / "cut" / "latest.pt")["episodes_done"] == 6
    assert read_trainlog(tmp_path / "cut" / "train.h5").evals()["episode"].tolist() == [3]
    _run(tmp_path / "cut", 9, resume=True, eval_env_factory=Corridor)
    assert read_trainlog(tmp_path / "cut" / "train.h5").evals()["episode"].tolist() == [3, 6, 9]
    _assert_same_run(tmp_path / "straight", tmp_path / "cut")


def test_run_folder_rules(tmp_path: Path) -> None:
    with pytest.raises(TrainError, match="nothing to resume"):
        _run(tmp_path / "r", 3, resume=True)
    _run(tmp_path / "r", 3)
    with pytest.raises(TrainError, match="already holds a run"):
        _run(tmp_path / "r", 3)
    with pytest.raises(TrainError, match="seed 0 → 1"):
        _run(tmp_path / "r", 6, seed=1, resume=True)
    with pytest.raises(TrainError, match="gamma"):
        train(Corridor, "corridor", TINY.model_copy(update={"gamma": 0.5}), 6, 0, tmp_path / "r", resume=True)
    with pytest.raises(TrainError, match="task 'corridor' → 'other'"):
        train(Corridor, "other", TINY, 6, 0, tmp_path / "r", resume=True)
    info = run_info(tmp_path / "r")
    assert info["task_name"] == "corridor" and info["seed"] == 0 and info["episodes_done"] == 3
    assert DQNConfig(**info["config"]) == TINY
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(TrainError, match="not a readable training checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")


def test_bad_arguments_are_train_errors(tmp_path: Path) -> None:
    with pytest.raises(TrainError, match="also training seeds"):
        _run(tmp_path / "a", 6, eval_seeds=[train_episode_seed(0, 4)])
    with pytest.raises(TrainError, match="Discrete"):
        train(lambda: gym.make("Pendulum-v1"), "p", TINY, 2, 0, tmp_path / "b")
    with pytest.raises(TrainError, match="episodes"):
        _run(tmp_path / "c", 0)
    with pytest.raises(TrainError, match="meta"):
        _run(tmp_path / "d", 1, meta={"x": object()})


def test_seeds_are_disjoint_and_names_follow_cleanrl() -> None:
    train_seeds = [train_episode_seed(s, i) for s in range(3) for i in range(1000)]
    eval_seeds = [eval_episode_seed(j) for j in range(1000)]
    assert max(train_seeds) < 2**31 <= min(eval_seeds) and max(eval_seeds) < 2**32
    assert len(set(train_seeds)) == 3000 and len(set(eval_seeds)) == 1000
    # rollout/evaluate episodes never replay a training episode of any run (same run seed included)
    from stiffrl.experiments.rollout import episode_seed

    rollout_seeds = [episode_seed(s, i) for s in range(3) for i in range(1000)]
    assert min(rollout_seeds) >= 2**31 and not set(rollout_seeds) & set(train_seeds)
    import datetime as dt

    assert run_name("peg/20um", 7, dt.datetime(2026, 1, 2, 3, 4, 5)) == "peg-20um__7__20260102-030405"


def test_progress_and_episode_info(tmp_path: Path) -> None:
    rows: list[dict[str, Any]] = []
    _run(
        tmp_path,
        6,
        progress=rows.append,
        episode_info=lambda info: {"final_x_frac": 1.0 if info["success"] else 0.0},
    )
    assert [r["episode"] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert [r["eval"] is not None for r in rows] == [False, False, True, False, False, True]
    assert rows[-1]["episodes"] == 6 and rows[-1]["best"] is not None
    assert [r["epsilon"] for r in rows] == pytest.approx([0.8**k for k in range(6)])
    succ = [float(r["success"]) for r in rows]
    assert rows[-1]["rolling_success"] == pytest.approx(np.mean(succ))
    assert rows[-1]["rolling_return"] == pytest.approx(np.mean([r["return"] for r in rows]))
    ep = read_trainlog(tmp_path / "train.h5").episodes()
    assert ep["final_x_frac"].tolist() == succ


# ------------------------------------------------------------------------------------- CartPole
def test_cartpole_smoke(tmp_path: Path) -> None:
    cfg = DQNConfig(learning_starts=50, eval_every_episodes=2, eval_episodes=2, batch_size=32)
    res = train(
        lambda: gym.make("CartPole-v1"), "cartpole", cfg, 4, 0, tmp_path, meta={"task_yaml": "name: x\n"}
    )
    assert {p.name for p in tmp_path.iterdir()} == {"latest.pt", "best.pt", "train.h5"}
    log = read_trainlog(tmp_path / "train.h5")
    ep = log.episodes()
    assert len(log) == 4 and log.evals()["episode"].tolist() == [2, 4]
    assert ep["action_counts"].shape == (4, 2)
    assert ep["action_counts"].sum(axis=1).tolist() == ep["steps"].tolist()
    assert ep["env_steps"].tolist() == np.cumsum(ep["steps"]).tolist()
    assert np.array_equal(ep["return"], ep["steps"].astype(float))  # +1 per step
    assert np.isnan(ep["mean_loss"][0]) and np.isfinite(ep["mean_loss"][-1])
    assert np.all(np.isnan(ep["execution_time_s"])) and not ep["success"].any()
    assert log.attrs["format"] == "stiffrl-trainlog" and log.attrs["schema_version"] == 1
    assert log.attrs["task_name"] == "cartpole" and log.attrs["task_yaml"] == "name: x\n"
    assert DQNConfig.model_validate_json(log.attrs["config"]) == cfg
    assert res.time_in_env_s > 0 and res.time_in_learning_s > 0
    assert load_policy(tmp_path / "best.pt", 4, 2).n_actions == 2


# ------------------------------------------------------------------------------------ trainlog
def _row(i: int, n_actions: int = 2, **kw: Any) -> dict[str, Any]:
    row = {
        "episode": i,
        "return": 0.5 * i,
        "success": i % 2 == 0,
        "steps": 10 + i,
        "execution_time_s": 1.5 if i % 2 == 0 else None,
        "epsilon": 0.9**i,
        "mean_loss": None if i == 1 else 0.1 / i,
        "action_counts": [i, 10] + [0] * (n_actions - 2),
        "wall_s": 0.01,
        "env_steps": 100 * i,
    }
    return {**row, **kw}


def test_trainlog_round_trip(tmp_path: Path) -> None:
    log = TrainLog(3)
    for i in (1, 2, 3):
        log.add_episode(
            _row(i, 3), {"peak_force_N": 5.0 * i} if i > 1 else None, [0, 1, 2][:i], [0.0, -1.0, 1.0][:i]
        )
    log.add_eval(3, 2 / 3, 0.25, None, 3)
    path = tmp_path / "train.h5"
    log.write(path, {"task_name": "peg", "seed": 4, "config": {"gamma": 0.99}})
    assert [p.name for p in tmp_path.iterdir()] == ["train.h5"]
    back = read_trainlog(path)
    ep = back.episodes()
    assert ep["episode"].tolist() == [1, 2, 3] and ep["success"].dtype == bool
    assert np.isnan(ep["execution_time_s"][0]) and ep["execution_time_s"][1] == 1.5
    assert np.isnan(ep["mean_loss"][0]) and ep["mean_loss"][2] == pytest.approx(0.1 / 3)
    assert ep["action_counts"].tolist() == [[1, 10, 0], [2, 10, 0], [3, 10, 0]]
    assert np.isnan(ep["peak_force_N"][0]) and ep["peak_force_N"][1:].tolist() == [10.0, 15.0]
    assert back.evals()["success_rate"].tolist() == [pytest.approx(2 / 3)]
    assert np.isnan(back.evals()["mean_time_s"][0])
    assert np.isnan(back.evals()["wall_s"][0])  # not given
    # a log written before evaluations kept their wall clock still reads (NaN), and so does its state
    import h5py

    with h5py.File(path, "a") as f:
        del f["evals"]["wall_s"]
    assert np.isnan(read_trainlog(path).evals()["wall_s"]).tolist() == [True]
    old = log.state_dict()
    del old["evals"]["wall_s"]
    assert np.isnan(TrainLog.from_state_dict(old).evals()["wall_s"]).tolist() == [True]
    actions, rewards, offsets = back.steps()
    assert actions.tolist() == [0, 0, 1, 0, 1, 2] and offsets.tolist() == [0, 1, 3, 6]
    assert rewards.tolist() == [0.0, 0.0, -1.0, 0.0, -1.0, 1.0]
    assert back.attrs["seed"] == 4 and back.attrs["config"] == '{"gamma": 0.99}'
    assert _same(TrainLog.from_state_dict(back.state_dict()).episodes(), ep)
    back.truncate(2)
    assert len(back) == 2 and back.n_evals == 0 and back.steps()[2].tolist() == [0, 1, 3]
    with pytest.raises(ValueError, match="action_counts"):
        log.add_episode(_row(4, 2))
    with pytest.raises(ValueError, match="lacks steps"):
        log.add_episode({k: v for k, v in _row(4, 3).items() if k != "steps"})
    with pytest.raises(ValueError, match="shadows"):
        log.add_episode(_row(4, 3), {"return": 1.0})


def test_differing_columns_skips_only_the_wall_clock() -> None:
    a = {"episode": np.arange(3), "return": np.array([0.5, np.nan, 1.0]), "wall_s": np.ones(3)}
    b = {**a, "wall_s": np.zeros(3)}
    assert differing_columns(a, b) == []  # NaN equals NaN; the clock is not compared
    assert differing_columns(a, {**b, "return": np.array([0.5, np.nan, 1.5])}) == ["return"]
    assert differing_columns(a, {**b, "episode": np.arange(3.0)}) == ["episode"]  # the dtype counts
    assert differing_columns(a, {k: v for k, v in b.items() if k != "return"}) == ["return"]
    assert differing_columns(a, b, ignore=frozenset()) == ["wall_s"]


def test_read_trainlog_rejects_other_files(tmp_path: Path) -> None:
    with pytest.raises(TrainLogError, match="no such file"):
        read_trainlog(tmp_path / "none.h5")
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(TrainLogError, match="not an HDF5 file"):
        read_trainlog(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.attrs["format"] = "stiffrl-results"
    with pytest.raises(TrainLogError, match="not a stiffrl training log"):
        read_trainlog(tmp_path / "other.h5")
    TrainLog(2).write(tmp_path / "v.h5")
    with h5py.File(tmp_path / "v.h5", "a") as f:
        f.attrs["schema_version"] = 2
    with pytest.raises(TrainLogError, match="schema version 2, this stiffrl reads version 1"):
        read_trainlog(tmp_path / "v.h5")


# ------------------------------------------------------------------------------ learning curve
def test_t_quantiles_match_tables() -> None:
    # two-sided 90 % → 95th percentile of t_ν (standard tables); 95 % → 97.5th
    for nu, t in ((1, 6.3138), (2, 2.9200), (5, 2.0150), (10, 1.8125), (19, 1.7291), (120, 1.6577)):
        assert t_quantile(0.9, nu) == pytest.approx(t, abs=1e-4)
    assert t_quantile(0.95, 10) == pytest.approx(2.2281, abs=1e-4)
    assert t_quantile(0.95, 3) == pytest.approx(3.1824, abs=1e-4)


def test_learning_curve_window_and_band() -> None:
    r = np.array([-1.0, 1.0] * 15 + [0.5] * 20)
    ep, mean, lo, hi = learning_curve({"episode": np.arange(1, 51), "return": r})
    assert ep.tolist() == list(range(1, 51))
    assert np.isnan(lo[0]) and mean[0] == -1.0
    # episode 2: mean 0, s = √2, n = 2: half-width 6.3138·√2/√2
    assert (
        mean[1] == 0.0
        and hi[1] == pytest.approx(6.3138, abs=1e-4)
        and lo[1] == pytest.approx(-6.3138, abs=1e-4)
    )
    # episode 20: a full window of ±1 alternating: mean 0, s = √(20/19), half-width 1.7291·s/√20
    half = 1.7291 * math.sqrt(20 / 19) / math.sqrt(20)
    assert mean[19] == pytest.approx(0.0, abs=1e-12) and hi[19] == pytest.approx(half, abs=1e-4)
    # the last 20 episodes are constant: zero-width band at the value
    assert mean[-1] == lo[-1] == hi[-1] == 0.5
