"""stiffrl: admittance control with RL-selected non-diagonal stiffness for precision assembly."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("stiffrl")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"
