"""The exported policy bundle: read, verify and run it without torch, pybullet or the task schema.

A bundle is a folder (docs/bundle.md)::

    manifest.json       what a controller needs: state normalisation, action set, admittance, periods
    policy.onnx         the Q-network, input ``state`` (batch, 8) float32 → output ``q`` (batch, M)
    task.yaml           the resolved task it was trained on (manifest.task.sha256 is its hash)
    verification.npz    the states of the export check and torch's Q on them

:func:`load_bundle` refuses a bundle with a missing or altered file (sha256 mismatch), another
format or schema version; :class:`OnnxPolicy` runs the network with onnxruntime.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

BUNDLE_FORMAT = "stiffrl-policy-bundle"
SCHEMA_VERSION = 1
MANIFEST = "manifest.json"
NETWORK = "policy.onnx"
TASK_FILE = "task.yaml"
VERIFICATION = "verification.npz"
#: largest |Q_onnx − Q_torch| accepted at export and at serve start
Q_TOLERANCE = 1e-5


class BundleError(ValueError):
    """A bundle that cannot be used; ``str()`` is the one line shown to the user."""


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def require_onnxruntime() -> Any:
    """The onnxruntime module, or a one-line :class:`BundleError` naming the extra to install."""
    try:
        import onnxruntime
    except ImportError:
        raise BundleError(
            'onnxruntime is not installed: pip install "stiffrl[deploy]" (or pip install onnxruntime)'
        ) from None
    return onnxruntime


@dataclass(frozen=True)
class Action:
    """One action of the bundle: its name, K0 (6×6, SI), its K(t) sine terms and its damping D."""

    index: int
    name: str
    k: np.ndarray
    terms: tuple[tuple[int, int, float, float, float], ...]
    damping: np.ndarray

    def k_at(self, t: float) -> np.ndarray:
        """K(t) = K0 + Σ a·sin(ω t + φ) E_rc (t in s on the manifest's ``time_varying_clock``)."""
        k = self.k.copy()
        for row, col, amp, omega, phase in self.terms:
            k[row, col] += amp * math.sin(omega * t + phase)
        return k


@dataclass(frozen=True)
class Bundle:
    """A verified bundle: its folder, manifest (the parsed JSON) and actions."""

    path: Path
    manifest: dict[str, Any]
    actions: tuple[Action, ...]

    @property
    def network_path(self) -> Path:
        """The ONNX file."""
        return self.path / self.manifest["network"]["file"]

    @property
    def periods(self) -> dict[str, float]:
        """controller_s, admittance_s and agent_s (seconds)."""
        return {k: float(v) for k, v in self.manifest["periods"].items()}

    @property
    def task_sha256(self) -> str:
        """Hex sha256 of the resolved task the policy was trained on."""
        return str(self.manifest["task"]["sha256"])

    def normalised_state(
        self, tip_rel_hole_m: np.ndarray, dz_initial_m: float, wrench: np.ndarray
    ) -> np.ndarray:
        """The 8 numbers a controller sends, from what it measures (the manifest's ``state`` formulas).

        Args:
            tip_rel_hole_m: tip position (FK) minus the nominal hole top, (3,) m.
            dz_initial_m: that z at the episode start, m.
            wrench: the F/T reading at the tip, world frame, tared: F (N) and τ (Nm), (≥ 5,).

        Returns:
            float32 (8,): p_x, p_y, p_z, f_x, f_y, f_z, τ_x, τ_y.
        """
        st = self.manifest["state"]
        xy, goal = float(st["xy_scale_m"]), float(st["goal_depth_m"])
        fs, ts = st["force_scale_N"], st["torque_scale_Nm"]
        rel, w = np.asarray(tip_rel_hole_m, dtype=float), np.asarray(wrench, dtype=float)
        return np.array(
            [
                rel[0] / xy,
                rel[1] / xy,
                (rel[2] - dz_initial_m) / (dz_initial_m + goal),
                w[0] / fs[0],
                w[1] / fs[1],
                w[2] / fs[2],
                w[3] / ts[0],
                w[4] / ts[1],
            ],
            dtype=np.float32,
        )


def _get(d: Any, *keys: str) -> Any:
    cur = d
    for i, k in enumerate(keys):
        if not isinstance(cur, dict) or k not in cur:
            raise BundleError(f"manifest has no {'.'.join(keys[: i + 1])}")
        cur = cur[k]
    return cur


def _matrix(value: Any, where: str) -> np.ndarray:
    try:
        m = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise BundleError(f"manifest {where} is not a 6×6 matrix of numbers") from None
    if m.shape != (6, 6) or not np.all(np.isfinite(m)):
        raise BundleError(f"manifest {where} is not a finite 6×6 matrix")
    return m


def load_bundle(path: str | Path) -> Bundle:
    """Read a bundle folder and check it: format, schema version, every file's sha256, the fields.

    Raises:
        BundleError: a missing folder or file, an altered file, another format or schema version,
            or a manifest field that is missing or malformed (one line naming it).
    """
    root = Path(path)
    mpath = root / MANIFEST
    if not root.is_dir():
        raise BundleError(f"{root}: no such bundle folder")
    if not mpath.is_file():
        raise BundleError(f"{root}: not a policy bundle (no {MANIFEST})")
    try:
        manifest = json.loads(mpath.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BundleError(f"{mpath}: not readable JSON ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != BUNDLE_FORMAT:
        raise BundleError(f"{mpath}: not a stiffrl policy bundle (no format {BUNDLE_FORMAT!r})")
    version = manifest.get("schema_version")
    if version != SCHEMA_VERSION:
        raise BundleError(
            f"{mpath}: bundle schema version {version!r}, this stiffrl reads version {SCHEMA_VERSION}"
        )
    files = _get(manifest, "files")
    if not isinstance(files, dict) or not files:
        raise BundleError(f"{mpath}: files must map each bundle file to its sha256")
    for required in (_get(manifest, "network", "file"), TASK_FILE):
        if required not in files:
            raise BundleError(f"{mpath}: files does not list {required}")
    for name, digest in files.items():
        fpath = root / name
        if Path(name).name != name or name == MANIFEST:
            raise BundleError(f"{mpath}: files lists {name!r}, not a plain file name of the bundle")
        if not fpath.is_file():
            raise BundleError(f"{root}: {name} is missing")
        if sha256_file(fpath) != digest:
            raise BundleError(f"{fpath}: sha256 mismatch (the file was altered after export)")
    if sha256_file(root / TASK_FILE) != _get(manifest, "task", "sha256"):
        raise BundleError(f"{mpath}: task.sha256 is not the hash of {TASK_FILE}")
    actions = []
    raw = _get(manifest, "actions")
    if not isinstance(raw, list) or not 1 <= len(raw) <= 255:
        raise BundleError(f"{mpath}: actions must be a list of 1 … 255 actions")
    for i, a in enumerate(raw):
        where = f"actions[{i}]"
        try:
            name = str(a["name"])
            terms = tuple(
                (
                    int(t["row"]),
                    int(t["col"]),
                    float(t["amplitude"]),
                    float(t["omega_rad_s"]),
                    float(t["phase_rad"]),
                )
                for t in a.get("time_varying", [])
            )
        except (KeyError, TypeError, ValueError):
            raise BundleError(f"{mpath}: {where} needs name, K and well-formed time_varying terms") from None
        if int(a.get("index", -1)) != i or any(not (0 <= r < 6 and 0 <= c < 6) for r, c, *_ in terms):
            raise BundleError(f"{mpath}: {where} has another index or a term outside 6×6")
        actions.append(
            Action(i, name, _matrix(a.get("K"), f"{where}.K"), terms, _matrix(a.get("D"), f"{where}.D"))
        )
    n_actions = _get(manifest, "network", "n_actions")
    if n_actions != len(actions) or _get(manifest, "network", "obs_dim") != 8:
        raise BundleError(f"{mpath}: network sizes do not match the 8 states and {len(actions)} actions")
    periods = _get(manifest, "periods")
    for key in ("controller_s", "admittance_s", "agent_s"):
        v = _get(periods, key)
        if not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise BundleError(f"{mpath}: periods.{key} must be a positive number of seconds")
    if _get(manifest, "time_varying_clock") not in ("selection", "episode"):
        raise BundleError(f"{mpath}: time_varying_clock must be selection or episode")
    return Bundle(root, manifest, tuple(actions))


class OnnxPolicy:
    """The bundle's network on onnxruntime (one thread): greedy action and Q for a state.

    :param bundle: a verified bundle.
    """

    def __init__(self, bundle: Bundle) -> None:
        ort = require_onnxruntime()
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        opts.inter_op_num_threads = 1
        opts.log_severity_level = 3
        try:
            self.session = ort.InferenceSession(
                str(bundle.network_path), sess_options=opts, providers=["CPUExecutionProvider"]
            )
        except Exception as exc:  # onnxruntime raises its own exception types
            raise BundleError(f"{bundle.network_path}: onnxruntime cannot load it ({exc})") from None
        net = bundle.manifest["network"]
        self.input = str(net.get("input", "state"))
        self.output = str(net.get("output", "q"))
        self.n_actions = len(bundle.actions)

    def q_values(self, states: np.ndarray) -> np.ndarray:
        """Q for a batch ``(n, 8)`` of states (cast to float32, as the network was trained)."""
        x = np.ascontiguousarray(np.asarray(states, dtype=np.float32).reshape(-1, 8))
        return np.asarray(self.session.run([self.output], {self.input: x})[0])

    def act(self, state: tuple[float, ...] | np.ndarray) -> int:
        """argmax Q (first index on ties, as torch.argmax) for one state of 8 numbers (thread-safe)."""
        x = np.asarray(state, dtype=np.float32).reshape(1, 8)
        q = self.session.run([self.output], {self.input: x})[0]
        return int(np.argmax(q[0]))


def check_against_recorded(bundle: Bundle, policy: OnnxPolicy) -> dict[str, Any]:
    """Re-run the export check on this machine: the bundle's verification states through onnxruntime.

    Returns:
        ``states``, ``max_abs_q_diff`` and ``actions_equal``.

    Raises:
        BundleError: no verification file, or Q beyond :data:`Q_TOLERANCE` / a different greedy action.
    """
    vpath = bundle.path / VERIFICATION
    if not vpath.is_file():
        raise BundleError(f"{bundle.path}: {VERIFICATION} is missing")
    try:
        with np.load(vpath, allow_pickle=False) as data:
            states, q_ref = np.asarray(data["states"]), np.asarray(data["q_torch"])
    except (OSError, KeyError, ValueError) as exc:
        raise BundleError(f"{vpath}: not a readable verification file ({exc})") from None
    if states.ndim != 2 or states.shape[1] != 8 or q_ref.shape != (states.shape[0], policy.n_actions):
        raise BundleError(f"{vpath}: states and Q of the wrong shape")
    q = policy.q_values(states)
    diff = float(np.max(np.abs(q - q_ref))) if len(states) else 0.0
    equal = bool(np.array_equal(np.argmax(q, axis=1), np.argmax(q_ref, axis=1)))
    if not (diff <= Q_TOLERANCE and equal):
        raise BundleError(
            f"{bundle.path}: onnxruntime here disagrees with torch at export (max |ΔQ| {diff:.3g}, "
            f"greedy actions {'equal' if equal else 'differ'})"
        )
    return {"states": len(states), "max_abs_q_diff": diff, "actions_equal": equal}
