"""stiffrl as a library: the shipped tasks, and a wheel that works outside the checkout."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.config import TaskError, load_task, resolve_task_path, shipped_tasks, shipped_tasks_dir

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def test_every_task_file_ships_and_a_name_finds_it() -> None:
    on_disk = sorted(p.stem for p in (ROOT / "tasks").glob("*.yaml"))
    assert shipped_tasks() == on_disk and "peg" in on_disk and "gear" in on_disk
    assert resolve_task_path("peg") == shipped_tasks_dir() / "peg.yaml"
    assert resolve_task_path("peg.yaml") == shipped_tasks_dir() / "peg.yaml"
    # a name resolves to the same task as its file; a path is never reinterpreted
    assert load_task("gear").to_yaml() == load_task(ROOT / "tasks" / "gear.yaml").to_yaml()
    assert resolve_task_path("some/dir/peg.yaml") == Path("some/dir/peg.yaml")


def test_a_local_file_wins_over_a_shipped_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "peg.yaml").write_text("extends: " + str(ROOT / "tasks" / "peg.yaml") + "\nname: mine\n")
    assert load_task("peg.yaml").name == "mine"
    assert load_task("peg").name == "peg"  # no file named 'peg': the shipped task


def test_an_unknown_name_is_one_line_listing_the_shipped_tasks(tmp_path: Path) -> None:
    with pytest.raises(TaskError, match=r"nope: no such file, nor a shipped task .*shipped: gear"):
        load_task("nope")
    res = runner.invoke(app, ["validate", "nope"])
    assert res.exit_code == 2 and "shipped: " in res.output and "Traceback" not in res.output


def _venv_with_the_deps_but_not_stiffrl(where: Path) -> Path:
    """A fresh environment that sees this one's dependencies (torch, pybullet …) through a path
    entry, but not its stiffrl: .pth files of a folder reached that way are not run, so the
    checkout's editable install stays out."""
    venv.EnvBuilder(with_pip=False, symlinks=True).create(where)
    py = where / "bin" / "python"
    site = subprocess.run(
        [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    Path(site, "deps-of-the-test-runner.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return py


@pytest.mark.slow
def test_the_wheel_works_outside_the_checkout(tmp_path: Path) -> None:
    """Build the wheel, install it into a fresh environment, and from another folder: the shipped
    task validates, `gym.make` finds its task, and stiffrl is the installed copy."""
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", dist, ROOT],
        check=True,
        capture_output=True,
    )
    (wheel,) = dist.glob("stiffrl-*.whl")
    py = _venv_with_the_deps_but_not_stiffrl(tmp_path / "env")
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index", "-q", wheel],
        check=True,
        capture_output=True,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    script = (
        "import gymnasium as gym, stiffrl, stiffrl.envs\n"
        "e = gym.make('stiffrl/PegInHole-v0'); o, _ = e.reset(seed=0); e.close()\n"
        "print(stiffrl.__file__); print(o.shape)\n"
    )
    res = subprocess.run([py, "-c", script], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert str(tmp_path / "env") in res.stdout and str(ROOT) not in res.stdout
    assert "(8,)" in res.stdout
    cli = subprocess.run(
        [tmp_path / "env" / "bin" / "stiffrl", "validate", "gear"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 0, cli.stderr
    assert cli.stdout.startswith("ok gear: task gear (gear)")
