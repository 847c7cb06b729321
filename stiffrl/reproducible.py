"""The same seed gives the same numbers on every x86-64 CPU: pinning the libraries' CPU kernels.

numpy's OpenBLAS and torch's MKL, oneDNN and ATen choose their kernels at run time from the CPU.
On a CPU with AVX-512 they take other kernels than on one with AVX2 alone, and those round
differently in the last bit: the 1 kHz loop's BLAS products and LAPACK solve (the admittance update,
the IK step) drift apart by an ulp, a contact-rich episode turns that into another trajectory, and
the learner's updates into another policy. Measured (docs/results.md, "Reproducibility across
machines"): on an AVX-512 machine all 4 fingerprinted episodes of ``benchmarks/trace_hashes.py``
changed and ``stiffrl train tasks/peg.yaml --seed 1`` learnt another run from episode 0; with the
kernels pinned to the AVX2 ones every fingerprint was the one recorded before, and the training run
was, column for column, the one an AVX2-only CPU computes (emulated by the libraries' own switches).

:func:`pin_cpu_kernels` sets the libraries' own switches, before they load: ``OPENBLAS_CORETYPE``
(read when OpenBLAS loads, i.e. at numpy's import), ``MKL_CBWR`` (MKL's conditional numerical
reproducibility), ``ATEN_CPU_CAPABILITY`` and ``ONEDNN_MAX_CPU_ISA``. ``stiffrl/__init__.py`` calls
it first, so any program that imports stiffrl before numpy and torch — the ``stiffrl`` command, its
worker processes (which inherit the environment), a local Ray instance's workers — runs the pinned
kernels (a Ray cluster's nodes need the same variables in their own environment). A value
already in the environment wins; ``STIFFRL_NATIVE_KERNELS=1`` turns the pinning off (and is set for
the workers of a program that had loaded numpy or torch before stiffrl, so that they compute as it
does). It applies only where the pinned kernels can run (x86-64 with AVX2 and FMA); elsewhere the
libraries keep their choice and results may differ from the recorded ones in the last bits (and
then in trajectories).
:func:`kernel_report` says what is in force; results and training files record it
(``cpu_kernels``).

This module imports nothing beyond the standard library: it runs before numpy.
"""

from __future__ import annotations

import ctypes
import functools
import os
import platform
import sys
from collections.abc import Mapping, MutableMapping
from pathlib import Path

#: The switches and the AVX2 kernels they select.
PINS: dict[str, str] = {
    "OPENBLAS_CORETYPE": "Haswell",
    "MKL_CBWR": "AVX2",
    "ATEN_CPU_CAPABILITY": "avx2",
    "ONEDNN_MAX_CPU_ISA": "AVX2",
}
#: The library that reads each switch when it loads (after that, setting it changes nothing).
READ_BY: dict[str, str] = {k: "numpy" if k == "OPENBLAS_CORETYPE" else "torch" for k in PINS}
#: Set to 1 to keep the libraries' own kernel choice.
OPT_OUT = "STIFFRL_NATIVE_KERNELS"
#: CPU features the pinned kernels need.
REQUIRED_FLAGS = frozenset({"avx2", "fma"})


def _cpuinfo_field(name: str, cpuinfo: Path) -> str | None:
    try:
        with cpuinfo.open(encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith(name):
                    return line.partition(":")[2].strip()
    except OSError:
        pass
    return None


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> frozenset[str]:
    """The CPU's feature flags as Linux lists them (empty where there is no ``/proc/cpuinfo``)."""
    return frozenset((_cpuinfo_field("flags", cpuinfo) or "").split())


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name and widest vector extension, e.g. ``Intel(R) Xeon(R) Processor,
    AVX-512`` (``platform.processor()`` where there is no ``/proc/cpuinfo``)."""
    name = _cpuinfo_field("model name", cpuinfo) or platform.processor() or platform.machine()
    flags = cpu_flags(cpuinfo)
    widest = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else None
    return f"{name}, {widest}" if widest else name


def pins_for(environ: Mapping[str, str], machine: str, flags: frozenset[str]) -> dict[str, str]:
    """The switches to set: those of :data:`PINS` not already in ``environ``, where the pinned
    kernels can run on ``machine`` with ``flags``, unless :data:`OPT_OUT` is 1."""
    if environ.get(OPT_OUT, "") == "1":
        return {}
    if machine.lower() not in ("x86_64", "amd64") or not REQUIRED_FLAGS <= flags:
        return {}
    return {k: v for k, v in PINS.items() if k not in environ}


def pin_cpu_kernels(environ: MutableMapping[str, str] = os.environ) -> dict[str, str]:
    """Set the kernel switches in ``environ`` (:func:`pins_for`); returns what it set.

    A library loaded before this call has chosen its kernels already; its switches are left unset
    and :data:`OPT_OUT` is set to 1, so that the worker processes (which inherit ``environ``) keep the
    libraries' choice too and compute as this process does. Its results may then differ from the
    recorded ones in the last bits; :func:`kernel_report` shows it.
    """
    pins = pins_for(environ, platform.machine(), cpu_flags())
    held = [k for k in pins if READ_BY[k] in sys.modules]
    for k in held:
        del pins[k]
    if held:
        pins[OPT_OUT] = "1"
    environ.update(pins)
    return pins


def openblas_core() -> str | None:
    """The kernel family numpy's OpenBLAS runs (e.g. ``Haswell``, ``SkylakeX``), or ``None`` where
    numpy is not loaded or its BLAS is not a recognisable OpenBLAS."""
    numpy = sys.modules.get("numpy")
    if numpy is None or not getattr(numpy, "__file__", None):
        return None
    return _read_openblas_core(Path(numpy.__file__).parent)


@functools.cache  # once per process: the loaded library's kernels cannot change
def _read_openblas_core(root: Path) -> str | None:
    candidates = sorted((root.parent / "numpy.libs").glob("*openblas*")) + sorted(
        root.glob("**/*openblas*.so*")
    )
    for lib_path in candidates:
        try:
            lib = ctypes.CDLL(str(lib_path))
        except OSError:
            continue
        for symbol in (
            "scipy_openblas_get_corename64_",
            "scipy_openblas_get_corename",
            "openblas_get_corename",
        ):
            fn = getattr(lib, symbol, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                name = fn()
                return name.decode(errors="replace").strip() if name else None
    return None


def kernel_report() -> str:
    """One line on the CPU and the kernels in force, for results files and ``stiffrl bench``: the
    OpenBLAS core and each torch-side switch, e.g. ``openblas Haswell; MKL_CBWR=AVX2;
    ATEN_CPU_CAPABILITY=avx2; ONEDNN_MAX_CPU_ISA=AVX2; cpu Intel(R) Xeon(R) Processor, AVX-512``;
    ``native`` for a switch left unset."""
    parts = [f"openblas {openblas_core() or 'unknown'}"]
    parts += [f"{k}={os.environ.get(k, 'native')}" for k in PINS if k != "OPENBLAS_CORETYPE"]
    parts.append(f"cpu {cpu_model()}")
    return "; ".join(parts)
