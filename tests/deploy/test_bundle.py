"""`stiffrl export`: the bundle, its check at export time, and refusal of damaged bundles at serve start."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from stiffrl.agents.dqn import load_policy
from stiffrl.cli import app
from stiffrl.config import load_task
from stiffrl.control.stiffness import action_set, resolve_stiffness_set
from stiffrl.deploy import bundle as bl
from stiffrl.deploy.client import PolicyClient
from stiffrl.experiments import export as ex

TASKS = Path(__file__).resolve().parents[2] / "tasks"
SMOKE = TASKS / "peg-smoke.yaml"

runner = CliRunner()


def test_export_writes_a_checked_bundle(bundle_dir: Path, run_dir: Path) -> None:
    m = json.loads((bundle_dir / "manifest.json").read_text())
    assert m["format"] == bl.BUNDLE_FORMAT and m["schema_version"] == bl.SCHEMA_VERSION
    assert sorted(os.listdir(bundle_dir)) == ["manifest.json", "policy.onnx", "task.yaml", "verification.npz"]
    v = m["verification"]
    assert v["states"] >= 10_000 and v["actions_equal"] and v["max_abs_q_diff"] <= 1e-5
    assert v["recorded_states"] > 0  # the training run's replay buffer
    assert v["recorded_states"] + v["drawn_states"] == v["states"]
    for name, digest in m["files"].items():
        assert bl.sha256_file(bundle_dir / name) == digest
    task = load_task(SMOKE)
    assert m["task"]["sha256"] == bl.sha256_file(bundle_dir / "task.yaml")
    assert (bundle_dir / "task.yaml").read_text() == task.to_yaml()
    assert [a["name"] for a in m["actions"]] == task.action_names
    for a, (_, k) in zip(m["actions"], action_set(task.stiffness), strict=True):
        assert np.array_equal(np.array(a["K"]), k.base)
        d = np.array(a["D"])
        assert np.allclose(d, d.T) and np.all(np.linalg.eigvalsh(d) > 0)
    assert m["periods"] == {"controller_s": 0.001, "admittance_s": 0.001, "agent_s": 0.02}
    assert m["admittance"]["damping_ratio"] == task.admittance.damping_ratio
    assert m["watchdog"]["safe_action"] == "K4" and m["watchdog"]["safe_action_index"] == 3
    # the ONNX network, run here without torch, takes torch's greedy action on the stored states
    b = bl.load_bundle(bundle_dir)
    engine = bl.OnnxPolicy(b)
    policy = load_policy(run_dir / "best.pt")
    with np.load(bundle_dir / "verification.npz") as data:
        states = data["states"][:300]
    assert [engine.act(s) for s in states] == [policy.act(s) for s in states]
    assert bl.check_against_recorded(b, engine)["states"] >= 10_000


def test_manifest_carries_k5s_time_varying_terms() -> None:
    task = load_task(TASKS / "gear.yaml")
    m = ex.manifest_for(task, "0" * 64)
    k5 = m["actions"][4]
    assert k5["name"] == "K5"
    (term,) = k5["time_varying"]
    assert (term["row_axis"], term["col_axis"], term["amplitude"]) == ("rz", "z", 200.0)
    assert term["omega_rad_s"] == pytest.approx(2 * np.pi)
    assert m["time_varying_clock"] == task.stiffness.time_varying_clock == "episode"  # gear.yaml's, issue 18
    assert all(a["time_varying"] == [] for a in m["actions"][:4])
    action = bl.Action(4, "K5", np.array(k5["K"]), ((5, 2, 200.0, 2 * np.pi, 0.0),), np.eye(6))
    k_tv = resolve_stiffness_set(task.stiffness)["K5"]
    for t in (0.0, 0.13, 0.25, 0.9):
        assert np.allclose(action.k_at(t), k_tv.at(t))


def test_export_refuses_a_position_method_task(run_dir: Path, tmp_path: Path) -> None:
    res = runner.invoke(
        app,
        [
            "export",
            str(run_dir / "best.pt"),
            "--out",
            str(tmp_path / "b"),
            "--task",
            str(TASKS / "peg-conventional.yaml"),
        ],
    )
    assert res.exit_code == 2
    assert "method 'position'" in res.output
    assert not (tmp_path / "b").exists()


def test_export_refuses_a_task_with_other_state_scales(run_dir: Path, tmp_path: Path) -> None:
    """The manifest's scales are the task's: a task that scales the state otherwise than the training
    task would ship a controller that feeds the network numbers on another scale."""
    scaled = TASKS.parent / "benchmarks" / "peg" / "state-scaled.yaml"
    res = runner.invoke(
        app, ["export", str(run_dir / "best.pt"), "--out", str(tmp_path / "b"), "--task", str(scaled)]
    )
    assert res.exit_code == 2
    line = res.output.strip()
    assert "\n" not in line and "trained with state.force_scale_N [20.0, 20.0, 40.0]" in line, line
    assert not (tmp_path / "b").exists()


def test_a_failed_check_writes_nothing(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An ONNX model that is not the policy's network: the check at export catches it."""
    import torch

    from stiffrl.agents.dqn import QNetwork

    other = QNetwork(8, 4, [16], generator=torch.Generator().manual_seed(99)).eval()
    real = ex._onnx_bytes
    monkeypatch.setattr(ex, "_onnx_bytes", lambda net: real(other))
    res = runner.invoke(app, ["export", str(run_dir / "best.pt"), "--out", str(tmp_path / "b")])
    assert res.exit_code == 2
    assert "export check failed" in res.output and "nothing written" in res.output
    assert list(tmp_path.iterdir()) == []  # not even the temporary folder


def test_an_ensemble_exports_as_one_network_that_averages(run_dir: Path, tmp_path: Path) -> None:
    """`stiffrl ensemble` of best.pt and the checkpoint's network → one ONNX graph with the mean Q."""
    import torch

    from stiffrl.agents.dqn import QNetwork, save_ensemble

    best = load_policy(run_dir / "best.pt")
    other = QNetwork(
        best.obs_dim, best.n_actions, best.net.hidden, generator=torch.Generator().manual_seed(7)
    )
    folder = tmp_path / "run"
    folder.mkdir()
    shutil.copy(run_dir / "latest.pt", folder / "latest.pt")  # the recorded states of the check
    save_ensemble(folder / "ens.pt", [best.net, other], best.meta)
    out = tmp_path / "bundle"
    res = runner.invoke(app, ["export", str(folder / "ens.pt"), "--out", str(out)])
    assert res.exit_code == 0, res.output
    m = json.loads((out / "manifest.json").read_text())
    assert m["network"]["members"] == 2 and m["verification"]["actions_equal"]
    engine = bl.OnnxPolicy(bl.load_bundle(out))
    with np.load(out / "verification.npz") as data:
        states = data["states"][:300]
    with torch.no_grad():
        mean_q = (best.net(torch.from_numpy(states)) + other(torch.from_numpy(states))).numpy() / 2
    np.testing.assert_allclose(engine.q_values(states), mean_q, rtol=0, atol=1e-5)
    assert [engine.act(s) for s in states] == list(np.argmax(mean_q, axis=1))


def test_export_refuses_an_existing_out_without_force(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "b"
    out.mkdir()
    res = runner.invoke(app, ["export", str(run_dir / "best.pt"), "--out", str(out)])
    assert res.exit_code == 2 and "exists already" in res.output
    res = runner.invoke(app, ["export", str(run_dir / "best.pt"), "--out", str(out), "--force", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["actions_equal"] is True
    assert bl.load_bundle(out).manifest["network"]["n_actions"] == 4


def _damaged(bundle_dir: Path, tmp_path: Path, how: str) -> Path:
    d = tmp_path / how
    shutil.copytree(bundle_dir, d)
    if how == "missing":
        (d / "policy.onnx").unlink()
    elif how == "altered":
        data = bytearray((d / "policy.onnx").read_bytes())
        data[-5] ^= 0x01
        (d / "policy.onnx").write_bytes(bytes(data))
    elif how == "schema":
        m = json.loads((d / "manifest.json").read_text())
        m["schema_version"] = 2
        (d / "manifest.json").write_text(json.dumps(m))
    elif how == "task":
        (d / "task.yaml").write_text((d / "task.yaml").read_text() + "\n# edited\n")
    elif how == "nomanifest":
        (d / "manifest.json").unlink()
    return d


@pytest.mark.parametrize(
    ("how", "message"),
    [
        ("missing", "policy.onnx is missing"),
        ("altered", "sha256 mismatch"),
        ("schema", "bundle schema version 2, this stiffrl reads version 1"),
        ("task", "task.yaml: sha256 mismatch"),
        ("nomanifest", "not a policy bundle"),
    ],
)
def test_serve_refuses_a_damaged_bundle_with_one_line(
    bundle_dir: Path, tmp_path: Path, how: str, message: str
) -> None:
    d = _damaged(bundle_dir, tmp_path, how)
    res = runner.invoke(app, ["serve", str(d), "--port", "0"])
    assert res.exit_code == 2
    assert message in res.output
    assert len(res.output.strip().splitlines()) == 1 and "Traceback" not in res.output


def test_serve_refuses_a_public_address_without_a_token(bundle_dir: Path, tmp_path: Path) -> None:
    res = runner.invoke(app, ["serve", str(bundle_dir), "--host", "0.0.0.0", "--port", "0"])
    assert res.exit_code == 2
    assert "needs a shared token (--token-file FILE)" in res.output
    empty = tmp_path / "token"
    empty.write_text("\n")
    res = runner.invoke(
        app, ["serve", str(bundle_dir), "--host", "0.0.0.0", "--port", "0", "--token-file", str(empty)]
    )
    assert res.exit_code == 2 and "is empty" in res.output


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_stiffrl_serve_runs_without_torch_or_pybullet(bundle_dir: Path) -> None:
    """The real command in a process where importing torch or pybullet fails; SIGTERM stops it."""
    port = _free_port()
    code = (
        "import sys\n"
        "for m in ('torch', 'pybullet', 'h5py'): sys.modules[m] = None\n"
        "from stiffrl.cli import run; sys.exit(run(['serve', sys.argv[1], '--port', sys.argv[2]]))"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(bundle_dir), str(port)], stderr=subprocess.PIPE, text=True
    )
    try:
        for _ in range(100):
            try:
                client = PolicyClient("127.0.0.1", port, timeout_s=1.0)
                break
            except ConnectionError:
                if proc.poll() is not None:
                    break
                time.sleep(0.1)
        else:
            pytest.fail("the server did not start")
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        with client:
            assert client.request(np.zeros(8)).action in range(4)
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    lines = err.strip().splitlines()
    assert "serving" in lines[0] and f"127.0.0.1:{port}" in lines[0]
    assert sum("1 requests" in line for line in lines) == 1  # one line for the one connection


@pytest.mark.parametrize(("module", "command"), [("onnx", "export"), ("onnxruntime", "serve")])
def test_a_missing_optional_dependency_is_one_line(
    module: str,
    command: str,
    run_dir: Path,
    bundle_dir: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    args = (
        [str(run_dir / "best.pt"), "--out", str(tmp_path / "b")] if command == "export" else [str(bundle_dir)]
    )
    res = runner.invoke(app, [command, *args])
    assert res.exit_code == 2
    assert f"{module} is not installed" in res.output and "stiffrl[deploy]" in res.output


def test_the_manifest_state_formulas_reproduce_the_observation(bundle: bl.Bundle, smoke_task: Any) -> None:
    """A controller that normalises its measurements as docs/bundle.md says sends what the policy saw."""
    from stiffrl.envs.insertion import InsertionEnv

    env = InsertionEnv(smoke_task)
    try:
        obs, _ = env.reset(seed=11)
        ep = env.episode
        for step in range(15):
            mine = bundle.normalised_state(ep.tip - ep.nominal_hole, ep.pz_initial, ep.wrench)
            assert np.allclose(mine, obs, rtol=1e-6, atol=1e-7), step
            obs, *_ = env.step(step % 4)
            if ep.done:
                break
        assert step >= 10 and np.any(np.abs(obs[3:6]) > 0.0)  # moved, and the sensor read a force
    finally:
        env.close()
