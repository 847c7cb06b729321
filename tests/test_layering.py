"""The layering, as import-linter contracts in pyproject.toml ([tool.importlinter]): checked here,
so that `pytest` (and CI, which runs it) fails when an import breaks them."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _lint_imports(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    code = "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"
    return subprocess.run(
        [sys.executable, "-c", code, "--no-cache", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def test_import_contracts_are_kept() -> None:
    res = _lint_imports()
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 broken" in res.stdout
    n = len(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"])
    assert n >= 8 and f"{n} kept" in res.stdout  # every contract of pyproject.toml was checked


def test_a_broken_contract_fails(tmp_path: Path) -> None:
    """The check can fail: a contract the code does not keep (plots read results through io)."""
    config = tmp_path / "broken.toml"
    config.write_text(
        '[tool.importlinter]\nroot_package = "stiffrl"\n\n'
        "[[tool.importlinter.contracts]]\n"
        'name = "plots without io (false on purpose)"\ntype = "forbidden"\n'
        'source_modules = ["stiffrl.plots"]\nforbidden_modules = ["stiffrl.io"]\n'
    )
    res = _lint_imports(str(config))
    assert res.returncode != 0
    assert "1 broken" in res.stdout
