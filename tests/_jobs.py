"""Jobs for the backend tests that need no simulator: workers that die on purpose.

Module-level so that spawned worker processes can import them by reference.
"""

from __future__ import annotations

import os
from collections.abc import Generator
from pathlib import Path


class Folder:
    """A worker's state: the folder where it marks the jobs it started."""

    def __init__(self, folder: str) -> None:
        self.folder = Path(folder)


def die_once(state: Folder, job: int) -> tuple[int, int]:
    """Return (job, job²); job 2 first kills its worker process (once: it leaves a mark)."""
    marker = state.folder / f"started-{job}"
    if job == 2 and not marker.exists():
        marker.touch()
        os._exit(3)
    return job, job * job


def die_always(state: Folder, job: int) -> int:
    """Kill this worker process on job 1; other jobs return themselves."""
    if job == 1:
        os._exit(3)
    return job


def pid(state: Folder, job: int) -> int:
    """The worker process's id."""
    return os.getpid()


def square(state: Folder, job: int) -> tuple[int, int]:
    """(job, job²), in whatever process runs it."""
    return job, job * job


def square_steps(state: Folder, job: int) -> Generator[None, None, tuple[int, int]]:
    """:func:`square` in three pieces; marks the jobs this process ran (``here-JOB`` in the folder)."""
    for _ in range(3):
        yield
    (state.folder / f"here-{job}-{os.getpid()}").touch()
    return job, job * job


def die_once_steps(state: Folder, job: int) -> Generator[None, None, tuple[int, int]]:
    """:func:`die_once`'s result in two pieces, never dying (this process must live)."""
    yield
    yield
    return job, job * job


def fail_on_3_steps(state: Folder, job: int) -> Generator[None, None, tuple[int, int]]:
    """:func:`square`'s result in pieces; job 3 raises."""
    yield
    if job == 3:
        raise RuntimeError("job 3 failed here")
    return job, job * job


def state_id_steps(state: Folder, job: int) -> Generator[None, None, tuple[int, int, int]]:
    """The id of this process's state (with :func:`state_id`, its pool twin)."""
    yield
    return job, os.getpid(), id(state)


def state_id(state: Folder, job: int) -> tuple[int, int, int]:
    """The worker's pid and the id of its state."""
    return job, os.getpid(), id(state)


def marked_square(state: Folder, job: int) -> tuple[int, int]:
    """(job, job²), leaving ``ran-JOB`` in the folder."""
    (state.folder / f"ran-{job}").touch()
    return job, job * job


def marked_square_steps(state: Folder, job: int) -> Generator[None, None, tuple[int, int]]:
    """:func:`marked_square` in two pieces."""
    yield
    (state.folder / f"ran-{job}").touch()
    return job, job * job
