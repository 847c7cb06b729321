"""The one place stiffrl imports pybullet: quietly, and only when a simulator is needed.

pybullet's C extension prints ``pybullet build time: ...`` when it is imported, straight to a file
descriptor of the process (standard error for the 3.2 wheels; standard output in some builds), not
through ``sys.stdout``/``sys.stderr``: it would land in every command's output and in any pipe a
user reads. The import here points file descriptors 1 and 2 at ``/dev/null`` for its duration
(flushing C's buffered streams before they are restored).

Every module of :mod:`stiffrl.sim` does ``from stiffrl.sim._bullet import p`` (and
``pybullet_data`` from here), so nothing outside ``sim/`` imports pybullet and a command that needs
no simulator (``validate``, ``design-stiffness``) never loads it.
"""

from __future__ import annotations

import ctypes
import os
import sys
from types import ModuleType


def _flush_c_streams() -> None:
    """Flush the C library's stdio buffers (the banner waits there when the fd is a pipe or file)."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to load by name (not a POSIX system)
        pass


def _quiet_import() -> tuple[ModuleType, ModuleType]:
    """Import ``pybullet`` and ``pybullet_data`` with file descriptors 1 and 2 sent to ``/dev/null``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in saved:
            os.dup2(devnull, fd)
        import pybullet
        import pybullet_data

        _flush_c_streams()
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)
    return pybullet, pybullet_data


p, pybullet_data = _quiet_import()

__all__ = ["p", "pybullet_data"]
