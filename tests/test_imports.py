"""What a command loads: no simulator where none is needed, and never pybullet's build banner."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter (nothing imported yet), from the repository root."""
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120, check=False
    )


def test_validate_and_design_stiffness_never_import_pybullet() -> None:
    res = _python(
        "import json, sys\n"
        "from typer.testing import CliRunner\n"
        "from stiffrl.cli import app\n"
        "codes = [CliRunner().invoke(app, args).exit_code for args in (\n"
        "    ['validate', 'tasks/peg.yaml'], ['validate', 'tasks/gear.yaml'],\n"
        "    ['design-stiffness', 'tasks/peg.yaml'], ['design-stiffness', 'tasks/gear.yaml'])]\n"
        "print(json.dumps({'codes': codes, 'loaded': sorted(m for m in ('pybullet', 'torch', 'h5py')\n"
        "    if m in sys.modules)}))\n"
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["codes"] == [0, 0, 0, 0]
    assert "pybullet" not in out["loaded"]
    assert "torch" not in out["loaded"]


def test_importing_the_simulator_prints_nothing() -> None:
    """pybullet's C extension prints its build time when imported; stiffrl's import swallows it."""
    bare = _python("import pybullet")
    if "pybullet build time" not in bare.stdout + bare.stderr:
        pytest.skip("this pybullet prints no banner: nothing to swallow")
    res = _python("import stiffrl.sim.cells, sys; assert 'pybullet' in sys.modules")
    assert res.returncode == 0, res.stderr
    assert res.stdout == ""
    assert res.stderr == ""
