"""Rendering and videos: frames of the real scene, and filming never changes the episode."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.config import load_task
from stiffrl.envs.insertion import InsertionEnv
from stiffrl.experiments.rollout import make_jobs, make_policy, run_episode
from stiffrl.sim.camera import PART_RGBA, CameraSpec

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def test_render_returns_a_frame_of_the_scene_with_the_part_in_it() -> None:
    env = InsertionEnv("peg-smoke", render_mode="rgb_array", camera=CameraSpec(width=160, height=120))
    try:
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
        # the held part is drawn orange: some pixels are near its colour (red high, blue low)
        r, _g, b = (frame[..., i].astype(int) for i in range(3))
        part = (r > 150) & (b < 90) & (r - b > 100)
        assert 20 < part.sum() < frame.shape[0] * frame.shape[1] // 2
        assert PART_RGBA[0] > PART_RGBA[2]
        # and the picture changes when the peg moves
        for _ in range(10):
            env.step(0)
        assert not np.array_equal(env.render(), frame)
    finally:
        env.close()


def test_no_render_mode_renders_nothing_and_a_bad_mode_is_refused() -> None:
    env = InsertionEnv("peg-smoke")
    try:
        assert env.render() is None
    finally:
        env.close()
    with pytest.raises(ValueError, match="render_mode 'human'"):
        InsertionEnv("peg-smoke", render_mode="human")
    with pytest.raises(ValueError, match="16–4096 pixels"):
        CameraSpec(width=4)


@pytest.mark.slow
def test_filming_an_episode_leaves_it_unchanged(tmp_path: Path) -> None:
    """The filmed episode's record equals the unfilmed one's, and the video holds one frame per
    agent step plus the first."""
    imageio = pytest.importorskip("imageio.v3")
    from stiffrl.experiments.video import film_episode

    task = load_task("peg-smoke")
    job = make_jobs(3, 1)[0]
    env = InsertionEnv(task)
    try:
        plain = run_episode(env, make_policy(task, "random"), job, record=False)
    finally:
        env.close()
    out = tmp_path / "ep.gif"
    filmed, frames = film_episode(task, "random", job, out, camera=CameraSpec(width=96, height=72))
    assert filmed.summary == plain.summary and filmed.actions.tolist() == plain.actions.tolist()
    assert frames == plain.summary["steps"] + 1
    video = imageio.imread(out)
    assert video.shape == (frames, 72, 96, 3)


def test_rollout_video_option_writes_an_mp4_and_refuses_other_types(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    bad = runner.invoke(app, ["rollout", "peg-smoke", "--video", str(tmp_path / "x.avi")])
    assert bad.exit_code == 2 and "--video" in bad.output and ".mp4 or .gif" in bad.output
    assert not (tmp_path / "x.avi").exists()
    out = tmp_path / "ep.mp4"
    res = runner.invoke(app, ["rollout", "peg-smoke", "--policy", "fixed:K4", "--video", str(out)])
    assert res.exit_code == 0, res.output
    assert out.stat().st_size > 1000 and "filmed episode 0" in res.output
    assert not list(tmp_path.glob(".ep.mp4.*"))  # no temporary file left
