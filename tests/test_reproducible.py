"""The CPU-kernel pinning that makes a seed give the same numbers on every x86-64 CPU
(stiffrl/reproducible.py): which switches are set where, and that a process importing stiffrl
first runs numpy's OpenBLAS on the pinned kernels and hands the switches to its children."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from stiffrl.reproducible import OPT_OUT, PINS, cpu_flags, cpu_model, kernel_report, openblas_core, pins_for

AVX2 = frozenset({"sse2", "avx", "avx2", "fma"})


def test_pins_are_set_on_an_avx2_x86_machine_and_an_existing_value_wins() -> None:
    assert pins_for({}, "x86_64", AVX2) == PINS
    assert pins_for({}, "AMD64", AVX2 | {"avx512f"}) == PINS
    mine = {"OPENBLAS_CORETYPE": "SkylakeX", "PATH": "/bin"}
    got = pins_for(mine, "x86_64", AVX2)
    assert "OPENBLAS_CORETYPE" not in got
    assert got == {k: v for k, v in PINS.items() if k != "OPENBLAS_CORETYPE"}


def test_no_pins_where_the_kernels_cannot_run_or_when_turned_off() -> None:
    assert pins_for({}, "aarch64", AVX2) == {}  # no Haswell kernels on ARM
    assert pins_for({}, "x86_64", frozenset({"sse2", "avx"})) == {}  # no AVX2
    assert pins_for({}, "x86_64", frozenset({"avx2"})) == {}  # AVX2 without FMA
    assert pins_for({}, "x86_64", frozenset()) == {}  # flags unknown
    assert pins_for({OPT_OUT: "1"}, "x86_64", AVX2) == {}
    assert pins_for({OPT_OUT: "0"}, "x86_64", AVX2) == PINS


def test_cpu_flags_read_the_flags_line(tmp_path: Path) -> None:
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: X\nflags\t\t: fpu sse2 avx avx2 fma\n\nprocessor\t: 1\n")
    assert cpu_flags(info) == frozenset({"fpu", "sse2", "avx", "avx2", "fma"})
    assert cpu_flags(tmp_path / "absent") == frozenset()


def _child(code: str, **env: str) -> dict:
    clean = {k: v for k, v in os.environ.items() if k not in PINS and k != OPT_OUT}
    out = subprocess.run(
        [sys.executable, "-c", code], env={**clean, **env}, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


CHILD = """
import json, os, subprocess, sys
import stiffrl, numpy
from stiffrl.reproducible import PINS, openblas_core
grandchild = subprocess.run([sys.executable, "-c", "import os, json; print(json.dumps(dict(os.environ)))"],
                            capture_output=True, text=True, check=True)
print(json.dumps({"core": openblas_core(), "env": {k: os.environ.get(k) for k in PINS},
                  "inherited": {k: json.loads(grandchild.stdout).get(k) for k in PINS}}))
"""


@pytest.mark.skipif(
    pins_for({}, platform.machine(), cpu_flags()) != PINS, reason="the pinned kernels cannot run on this CPU"
)
def test_importing_stiffrl_first_pins_openblas_and_the_children_inherit_it() -> None:
    got = _child(CHILD)
    assert got["env"] == PINS
    assert got["inherited"] == PINS  # worker processes (multiprocessing, Ray) start pinned
    if got["core"] is None:
        pytest.skip("numpy's BLAS here is not an OpenBLAS that names its kernels")
    assert got["core"] == "Haswell"
    # and the switch is what did it: turned off, OpenBLAS keeps its own choice (whatever that is)
    off = _child(CHILD, **{OPT_OUT: "1"})
    assert off["env"] == {k: None for k in PINS}


def test_kernel_report_names_every_switch() -> None:
    report = kernel_report()
    assert report.startswith("openblas ") and report.endswith(f"; cpu {cpu_model()}")
    for k in PINS:
        if k != "OPENBLAS_CORETYPE":
            assert f"{k}=" in report
    assert openblas_core() == openblas_core()  # read once, then the same answer


PRELOADED = """
import json, os, subprocess, sys
import numpy, torch
import stiffrl
from stiffrl.reproducible import openblas_core
code = "import stiffrl, numpy, torch, json; from stiffrl.reproducible import openblas_core; " \\
       "print(json.dumps([openblas_core(), torch.backends.cpu.get_cpu_capability()]))"
grandchild = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
print(json.dumps({"mine": [openblas_core(), torch.backends.cpu.get_cpu_capability()],
                  "child": json.loads(grandchild.stdout),
                  "env": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "STIFFRL_NATIVE_KERNELS")}}))
"""


def test_a_process_that_loaded_numpy_and_torch_first_hands_its_own_kernels_to_its_children() -> None:
    """Where stiffrl cannot pin (the libraries chose already), the children compute as the parent
    does, so ``--workers 1`` and ``2`` still agree."""
    got = _child(PRELOADED)
    assert got["child"] == got["mine"]
    if pins_for({}, platform.machine(), cpu_flags()):  # where stiffrl would have pinned
        assert got["env"] == {"OPENBLAS_CORETYPE": None, OPT_OUT: "1"}


def test_cpu_model_names_the_widest_vector_extension(tmp_path: Path) -> None:
    info = tmp_path / "cpuinfo"
    info.write_text("model name\t: Some CPU\nflags\t\t: sse2 avx avx2 fma avx512f\n")
    assert cpu_model(info) == "Some CPU, AVX-512"
    info.write_text("model name\t: Other CPU\nflags\t\t: sse2 avx avx2 fma\n")
    assert cpu_model(info) == "Other CPU, AVX2"
    info.write_text("model name\t: Old CPU\nflags\t\t: sse2\n")
    assert cpu_model(info) == "Old CPU"
