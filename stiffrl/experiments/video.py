"""Film one episode: the same episode a rollout runs, rendered once per agent step."""

from __future__ import annotations

from pathlib import Path

from stiffrl.config import Task
from stiffrl.experiments.rollout import EpisodeJob, PolicySource, make_policy, run_episode
from stiffrl.io.results import EpisodeRecord
from stiffrl.io.video import open_video
from stiffrl.sim.camera import CameraSpec


def film_episode(
    task: Task,
    policy_spec: str | PolicySource,
    job: EpisodeJob,
    path: str | Path,
    camera: CameraSpec | None = None,
) -> tuple[EpisodeRecord, int]:
    """Run episode ``job`` with the policy and write its video to ``path`` (.mp4 or .gif).

    One frame after the reset and one after every agent step (``render_fps`` = 1 / agent period, so
    the video plays in real time). Rendering does not change the episode: the record equals the one
    :func:`~stiffrl.experiments.rollout.run_episode` gives without a camera.

    Returns:
        The episode's record and the number of frames written.

    Raises:
        VideoError: an unsupported file type or a missing optional dependency (before any work).
        ValueError: a bad policy spec.
    """
    from stiffrl.envs.insertion import InsertionEnv

    policy = make_policy(task, policy_spec)
    env = InsertionEnv(task, render_mode="rgb_array", camera=camera)
    try:
        with open_video(path, fps=env.metadata["render_fps"]) as video:
            record = run_episode(env, policy, job, record=False, observer=lambda e: video.append(e.render()))
            frames = video.frames
    finally:
        env.close()
    return record, frames
