"""stiffrl: admittance control with RL-selected non-diagonal stiffness for precision assembly."""

# First, before numpy and torch load: their CPU kernels pinned, so a seed gives the same numbers on
# every x86-64 CPU (stiffrl/reproducible.py).
from stiffrl.reproducible import pin_cpu_kernels

pin_cpu_kernels()

from importlib.metadata import PackageNotFoundError, version  # noqa: E402

try:
    __version__ = version("stiffrl")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"
