"""Imported before every test module: stiffrl first, so that numpy's and torch's CPU kernels are
pinned in the test process as in the ``stiffrl`` command (stiffrl/reproducible.py)."""

import stiffrl  # noqa: F401
