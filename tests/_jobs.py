"""Jobs for the backend tests that need no simulator: workers that die on purpose.

Module-level so that spawned worker processes can import them by reference.
"""

from __future__ import annotations

import os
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
