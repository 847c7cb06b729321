"""The command line: exit codes, one-line errors, JSON shapes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from stiffrl.cli import app
from stiffrl.config import load_task
from stiffrl.control.stiffness import action_set

ROOT = Path(__file__).resolve().parents[1]
TASKS = ROOT / "tasks"
runner = CliRunner()


def test_help_lists_the_commands() -> None:
    res = runner.invoke(app, ["--help"])
    assert res.exit_code == 0
    for cmd in ("validate", "design-stiffness"):
        assert cmd in res.output


def test_validate_ok() -> None:
    res = runner.invoke(app, ["validate", str(TASKS / "peg.yaml")])
    assert res.exit_code == 0, res.output
    assert "20.0 µm" in res.output


@pytest.mark.parametrize(
    "text",
    ["", "[1, 2]\n", "name: x\ngeometry: {kind: peg_in_hole, peg_diameter_mm: -1}\n", "{a: [\n"],
)
def test_bad_task_exits_2_with_one_line(tmp_path: Path, text: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    for cmd in (["validate", str(p)], ["design-stiffness", str(p)]):
        res = runner.invoke(app, cmd)
        assert res.exit_code == 2, res.output
        lines = [ln for ln in res.output.splitlines() if ln.strip()]
        assert len(lines) == 1, res.output
        assert str(p) in lines[0]
        assert "Traceback" not in res.output


def test_design_stiffness_json_shape() -> None:
    res = runner.invoke(app, ["design-stiffness", str(TASKS / "peg.yaml"), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    names = [m["name"] for m in data["matrices"]]
    assert names == ["K1", "K2", "K3", "K4"]
    for m in data["matrices"]:
        assert set(m) >= {"name", "K", "compliance", "symmetric", "min_eig_sym", "stable_at"}
        assert set(m["stable_at"]) == {"1", "2", "5", "20"}
        k = np.array(m["K"])
        np.testing.assert_allclose(np.array(m["compliance"]) @ k, np.eye(6), atol=1e-9)
    k1 = data["matrices"][0]
    np.testing.assert_allclose(k1["fz_deflection_mm"], [0.972, -0.972, 2.625], atol=1e-3)


def test_design_from_spec_writes_a_valid_variant_task(tmp_path: Path) -> None:
    out = tmp_path / "designed.yaml"
    spec = ROOT / "docs" / "examples" / "k1-from-k2.yaml"
    res = runner.invoke(
        app,
        [
            "design-stiffness",
            str(TASKS / "peg-paper-kr50.yaml"),
            "--spec",
            str(spec),
            "--out",
            str(out),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["designed"] == ["K1"]
    task = load_task(out)
    # the designed K1 replaced the derived one and equals it (same recipe, two routes)
    derived = action_set(load_task(TASKS / "peg-paper-kr50.yaml").stiffness)[0][1].base
    designed = dict(action_set(task.stiffness))["K1"].base
    np.testing.assert_allclose(designed, derived, atol=1e-6)


def test_design_stiffness_bad_usage_exits_2(tmp_path: Path) -> None:
    res = runner.invoke(app, ["design-stiffness"])
    assert res.exit_code == 2
    res = runner.invoke(app, ["design-stiffness", str(TASKS / "peg.yaml"), "--periods", "1,x"])
    assert res.exit_code == 2
    assert "--periods" in res.output
    res = runner.invoke(app, ["design-stiffness", str(TASKS / "peg.yaml"), "--matrix", "K9"])
    assert res.exit_code == 2
    assert "K9" in res.output
    spec = tmp_path / "s.yaml"
    spec.write_text(
        "name: S\naxes:\n"
        + "".join(
            f"  {a}: {{wrench: 1, deformation_mm_mrad: [1, 1, 1, 1, 1, 1]}}\n"
            for a in ("x", "y", "z", "rx", "ry", "rz")
        )
    )
    res = runner.invoke(app, ["design-stiffness", "--spec", str(spec)])
    assert res.exit_code == 2
    assert "singular" in res.output


def test_the_console_command_reports_a_bad_option_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    from stiffrl.cli import run

    assert run(["train", str(TASKS / "peg.yaml"), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: stiffrl train: Invalid value for '--workers'")
    assert "\n" not in err
    assert run(["nosuchcommand"]) == 2
    assert capsys.readouterr().err.strip() == "error: stiffrl: No such command 'nosuchcommand'."
    assert run(["--version"]) == 0
    assert run(["validate", str(TASKS / "peg.yaml")]) == 0
    assert run(["validate", "/no/such/task.yaml"]) == 2
