"""``stiffrl export``: a policy file → a policy bundle (docs/bundle.md), checked at export time.

The network is exported with torch's TorchScript-based ONNX exporter (``dynamo=False``: it needs
only the ``onnx`` package, where the newer exporter also needs ``onnxscript``), then run with
onnxruntime on at least :data:`MIN_CHECK_STATES` states against torch: the greedy actions must be
identical and Q within :data:`~stiffrl.deploy.bundle.Q_TOLERANCE`, or nothing is written. The
states are those the training run recorded (the replay buffer of ``RUN_DIR/latest.pt``), topped
up with states drawn about them (counts reported). The bundle is written to a temporary folder
beside ``--out`` and renamed into place.
"""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stiffrl import __version__
from stiffrl.config import Task, TaskError, task_from_yaml_text
from stiffrl.control.stiffness import action_set, damping_from_ratio
from stiffrl.deploy.bundle import (
    BUNDLE_FORMAT,
    MANIFEST,
    NETWORK,
    Q_TOLERANCE,
    SCHEMA_VERSION,
    TASK_FILE,
    VERIFICATION,
    BundleError,
    require_onnxruntime,
    sha256_file,
)

MIN_CHECK_STATES = 10_000
OPSET = 17
STATE_NAMES = ("p_x", "p_y", "p_z", "f_x", "f_y", "f_z", "tau_x", "tau_y")
AXES = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True)
class ExportReport:
    """What :func:`export_bundle` wrote and checked."""

    out: Path
    task_name: str
    n_actions: int
    states_checked: int
    states_recorded: int
    states_drawn: int
    max_abs_q_diff: float
    actions_equal: bool
    single_state_checked: int
    onnxruntime_version: str
    files: dict[str, str]


def _require_onnx() -> Any:
    try:
        import onnx
    except ImportError:
        raise BundleError(
            'onnx is not installed: pip install "stiffrl[deploy]" (or pip install onnx)'
        ) from None
    return onnx


def manifest_for(task: Task, task_sha256: str) -> dict[str, Any]:
    """The manifest fields that come from the task (actions, admittance, periods, state, watchdog).

    Raises:
        BundleError: a task whose actions are not stiffness matrices (``method: position``).
    """
    if task.method != "stiffness":
        raise BundleError(
            f"task {task.name!r}: method {task.method!r}; a bundle carries a stiffness action set "
            "(method: stiffness)"
        )
    adm = task.admittance
    m = adm.mass_matrix
    actions = []
    for i, (name, k) in enumerate(action_set(task.stiffness)):
        k0 = np.array(k.base)
        if adm.damping_ratio is not None:
            d = damping_from_ratio(m, k0, adm.damping_ratio)
        else:
            assert adm.damping is not None
            d = np.asarray(adm.damping, dtype=float)
        actions.append(
            {
                "index": i,
                "name": name,
                "K": k0.tolist(),
                "time_varying": [
                    {
                        "row": t.row,
                        "col": t.col,
                        "row_axis": AXES[t.row],
                        "col_axis": AXES[t.col],
                        "amplitude": t.amplitude,
                        "omega_rad_s": t.omega_rad_s,
                        "phase_rad": t.phase_rad,
                    }
                    for t in k.terms
                ],
                "D": d.tolist(),
            }
        )
    st = task.state
    names = task.action_names
    safe = task.deploy.safe_action
    return {
        "task": {"name": task.name, "file": TASK_FILE, "sha256": task_sha256},
        "state": {
            "order": list(STATE_NAMES),
            "dtype": "float32",
            "xy_scale_m": st.xy_scale_m,
            "goal_depth_m": st.goal_depth_mm * 1e-3,
            "force_scale_N": list(st.force_scale_N),
            "torque_scale_Nm": list(st.torque_scale_Nm),
            "formulas": {
                "p_x": "(tip_x - hole_x) / xy_scale_m",
                "p_y": "(tip_y - hole_y) / xy_scale_m",
                "p_z": "(dz - dz_initial) / (dz_initial + goal_depth_m), dz = tip_z - hole_top_z",
                "f_x": "F_x / force_scale_N[0]",
                "f_y": "F_y / force_scale_N[1]",
                "f_z": "F_z / force_scale_N[2]",
                "tau_x": "tau_x / torque_scale_Nm[0]",
                "tau_y": "tau_y / torque_scale_Nm[1]",
            },
        },
        "actions": actions,
        "time_varying_clock": task.stiffness.time_varying_clock,
        "admittance": {
            "model": "M x'' + D x' + K x = F (6 axes: x y z m, rx ry rz rad; F in N and Nm at the tip)",
            "mass": list(adm.mass),
            "damping_ratio": adm.damping_ratio,
            "damping": adm.damping,
            "discretisation": adm.discretisation,
            "reanchor_on_switch": adm.reanchor_on_switch,
        },
        "periods": {
            "controller_s": task.controller.period_ms * 1e-3,
            "admittance_s": adm.period_ms * 1e-3,
            "agent_s": task.agent.period_ms * 1e-3,
        },
        "trajectory": {
            "start_height_m": task.trajectory.start_height_mm * 1e-3,
            "descent_speed_m_s": task.trajectory.descent_speed_mm_s * 1e-3,
            "travel_below_surface_m": task.trajectory.travel_below_surface_mm * 1e-3,
            "force_guard_N": task.trajectory.force_guard_N,
        },
        "watchdog": {
            "safe_action": safe if safe in names else None,
            "safe_action_index": names.index(safe) if safe in names else None,
            "reply_deadline_s": (task.deploy.reply_deadline_ms or task.agent.period_ms) * 1e-3,
            "on_late_reply": task.deploy.on_late_reply,
            "on_lost_connection": task.deploy.on_lost_connection,
        },
    }


def _recorded_states(run_dir: Path) -> np.ndarray:
    """The observations the training run recorded: its replay buffer (obs and next_obs), if any."""
    from stiffrl.experiments.train import LATEST, TrainError, load_checkpoint

    path = run_dir / LATEST
    if not path.is_file():
        return np.zeros((0, 8), dtype=np.float32)
    try:
        ck = load_checkpoint(path)
        buf = ck["agent"]["buffer"]
        states = np.concatenate([buf["obs"].numpy(), buf["next_obs"].numpy()])
    except (TrainError, KeyError, TypeError, AttributeError, ValueError):
        return np.zeros((0, 8), dtype=np.float32)
    states = np.asarray(states, dtype=np.float32).reshape(-1, 8)
    return states[np.all(np.isfinite(states), axis=1)]


def check_states(recorded: np.ndarray, n: int = MIN_CHECK_STATES, seed: int = 0) -> tuple[np.ndarray, int]:
    """``recorded`` (unique rows) topped up to ``n`` states; returns (states, how many were drawn).

    Drawn states: half near recorded ones (each coordinate jittered by 5 % of that coordinate's
    spread), half uniform over the recorded box widened by half its size (over [−2, 2]⁸ when
    nothing was recorded), so the check covers the states a controller will send and beyond.
    """
    rng = np.random.default_rng(seed)
    rec = np.unique(np.asarray(recorded, dtype=np.float32).reshape(-1, 8), axis=0)
    missing = max(0, n - len(rec))
    if missing == 0:
        return rec, 0
    if len(rec):
        lo, hi = rec.min(axis=0), rec.max(axis=0)
        span = np.maximum(hi - lo, 1e-3)
        near = rec[rng.integers(0, len(rec), missing // 2)] + rng.normal(0, 0.05, (missing // 2, 8)) * span
        box = rng.uniform(lo - span / 2, hi + span / 2, (missing - missing // 2, 8))
    else:
        near = np.zeros((0, 8))
        box = rng.uniform(-2.0, 2.0, (missing, 8))
    drawn = np.concatenate([near, box]).astype(np.float32)
    return np.concatenate([rec, drawn]), missing


def _onnx_bytes(net: Any) -> bytes:
    import torch

    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notices
        torch.onnx.export(
            net,
            (torch.zeros(1, net.obs_dim),),
            buf,
            dynamo=False,
            input_names=["state"],
            output_names=["q"],
            dynamic_axes={"state": {0: "batch"}, "q": {0: "batch"}},
            opset_version=OPSET,
        )
    return buf.getvalue()


def resolve_task(policy_path: Path, meta: dict[str, Any], task: Task | None) -> Task:
    """The task of the export: ``task`` if given, else the policy file's ``task_yaml``, else the run
    folder's task.yaml.

    Raises:
        BundleError: none of them is there.
    """
    if task is not None:
        return task
    text = meta.get("task_yaml")
    where = f"{policy_path} (task_yaml)"
    if not text and (policy_path.parent / TASK_FILE).is_file():
        text, where = (
            (policy_path.parent / TASK_FILE).read_text(encoding="utf-8"),
            str(policy_path.parent / TASK_FILE),
        )
    if not text:
        raise BundleError(
            f"{policy_path}: the policy file names no task and its folder has no task.yaml; give --task"
        )
    try:
        return task_from_yaml_text(str(text), where)
    except TaskError as exc:
        raise BundleError(str(exc)) from None


def export_bundle(
    policy_path: str | Path,
    out: str | Path,
    task: Task | None = None,
    min_states: int = MIN_CHECK_STATES,
    force: bool = False,
) -> ExportReport:
    """Export ``policy_path`` (``RUN_DIR/best.pt``) as a bundle folder ``out``.

    Args:
        policy_path: a policy file (or training checkpoint) of stiffrl.
        out: the bundle folder to write (must not exist, unless ``force``).
        task: the task (default: the policy file's own, else ``task.yaml`` beside it).
        min_states: how many states the ONNX check runs at least.
        force: replace an existing ``out``.

    Raises:
        BundleError: missing onnx/onnxruntime, a bad policy file or task, ``out`` existing, or a
            failed check (ONNX and torch disagree): one line; nothing is written then.
    """
    import torch

    from stiffrl.agents.dqn import PolicyFileError, QEnsemble, load_policy
    from stiffrl.experiments.rollout import state_mismatch  # not at the top: serve needs no h5py

    policy_path, out = Path(policy_path), Path(out)
    onnx = _require_onnx()
    ort = require_onnxruntime()
    if out.exists() and not force:
        raise BundleError(f"--out {out}: exists already; give another folder or --force")
    try:
        policy = load_policy(policy_path)
    except PolicyFileError as exc:
        raise BundleError(str(exc)) from None
    t = resolve_task(policy_path, policy.meta, task)
    if policy.n_actions != t.n_actions or policy.obs_dim != 8:
        raise BundleError(
            f"{policy_path}: {policy.obs_dim} observations and {policy.n_actions} actions; "
            f"task {t.name!r} has 8 and {t.n_actions}"
        )
    why = state_mismatch(policy.meta, t)
    if why is not None:  # the manifest would tell the controller the wrong scales
        raise BundleError(f"{policy_path}: {why}")
    task_yaml = t.to_yaml()
    net = policy.net.cpu().eval()
    model_bytes = _onnx_bytes(net)
    try:
        onnx.checker.check_model(onnx.load_from_string(model_bytes))
    except Exception as exc:  # onnx's ValidationError and friends
        raise BundleError(f"the exported ONNX model does not pass onnx.checker ({exc})") from None

    recorded = _recorded_states(policy_path.parent)
    states, drawn = check_states(recorded, min_states)
    with torch.no_grad():
        q_torch = net(torch.from_numpy(states)).numpy()
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    session = ort.InferenceSession(model_bytes, sess_options=opts, providers=["CPUExecutionProvider"])
    q_onnx = session.run(["q"], {"state": states})[0]
    diff = float(np.max(np.abs(q_onnx - q_torch)))
    equal = bool(np.array_equal(np.argmax(q_onnx, axis=1), np.argmax(q_torch, axis=1)))
    # the server runs one state at a time: check that path too
    n_single = min(500, len(states))
    single = np.array([session.run(["q"], {"state": states[i : i + 1]})[0][0] for i in range(n_single)])
    diff = max(diff, float(np.max(np.abs(single - q_torch[:n_single]))))
    equal = equal and bool(np.array_equal(np.argmax(single, axis=1), np.argmax(q_torch[:n_single], axis=1)))
    if not (diff <= Q_TOLERANCE and equal) or not math.isfinite(diff):
        raise BundleError(
            f"export check failed: onnxruntime and torch differ on {len(states)} states "
            f"(max |ΔQ| {diff:.3g}, greedy actions {'equal' if equal else 'differ'}); nothing written"
        )

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        (tmp / NETWORK).write_bytes(model_bytes)
        (tmp / TASK_FILE).write_text(task_yaml, encoding="utf-8")
        with (tmp / VERIFICATION).open("wb") as f:
            np.savez(f, states=states, q_torch=q_torch.astype(np.float32))
        files = {name: sha256_file(tmp / name) for name in (NETWORK, TASK_FILE, VERIFICATION)}
        manifest: dict[str, Any] = {
            "format": BUNDLE_FORMAT,
            "schema_version": SCHEMA_VERSION,
            "stiffrl_version": __version__,
            "source": {"policy_file": str(policy_path), "policy_sha256": sha256_file(policy_path)},
            "network": {
                "file": NETWORK,
                "format": f"onnx opset {OPSET}",
                "input": "state",
                "output": "q",
                "obs_dim": 8,
                "n_actions": t.n_actions,
                "hidden": list(net.hidden),
                "activation": "relu",
                "members": len(net.members) if isinstance(net, QEnsemble) else 1,  # > 1: q is their mean Q
                "greedy": "argmax of q, the first index on ties",
            },
            **manifest_for(t, files[TASK_FILE]),
            "verification": {
                "file": VERIFICATION,
                "states": len(states),
                "recorded_states": len(states) - drawn,
                "drawn_states": drawn,
                "single_state_runs": n_single,
                "max_abs_q_diff": diff,
                "q_tolerance": Q_TOLERANCE,
                "actions_equal": equal,
                "onnxruntime_version": ort.__version__,
                "torch_version": torch.__version__,
            },
            "files": files,
        }
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
        for p in tmp.iterdir():
            os.chmod(p, 0o644)
        os.chmod(tmp, 0o755)
        if out.exists():
            old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".old"))
            os.replace(out, old / "bundle")
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return ExportReport(
        out=out,
        task_name=t.name,
        n_actions=t.n_actions,
        states_checked=len(states),
        states_recorded=len(states) - drawn,
        states_drawn=drawn,
        max_abs_q_diff=diff,
        actions_equal=equal,
        single_state_checked=n_single,
        onnxruntime_version=ort.__version__,
        files=files,
    )
