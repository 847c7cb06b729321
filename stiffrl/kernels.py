"""Which implementation of the 1 kHz loop's float arithmetic runs: compiled or pure Python.

``stiffrl._kernels`` (C, built at install when a compiler is present) transcribes the loop's
pure-Python float code — forward kinematics and Jacobian, the IK pose error, the command rotation,
the joint PD + DOB, the grasp spring-damper, the wrist sensor, the contact-wrench sum and the
joint-state unpacking — operation for operation, so
its results are bit-identical to the Python references (``tests/test_kernels.py`` checks each one and
a whole episode). Set ``STIFFRL_PURE_PYTHON=1`` to run the references; ``stiffrl bench`` reports
which ran.
"""

from __future__ import annotations

import os
from types import ModuleType


def _load() -> ModuleType | None:
    if os.environ.get("STIFFRL_PURE_PYTHON", "").strip().lower() in ("1", "true", "yes", "on"):
        return None
    try:
        from stiffrl import _kernels
    except ImportError:
        return None
    return _kernels


#: The compiled module, or ``None`` when the pure-Python references run.
KERNELS: ModuleType | None = _load()


def implementation() -> str:
    """``"c"`` when the compiled kernels run, ``"python"`` otherwise."""
    return "c" if KERNELS is not None else "python"
