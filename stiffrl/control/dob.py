"""Joint-space PD acceleration reference with a disturbance observer (DESIGN §1).

    q̈_ref = Kp (q_cmd − q) + Kd (q̇_cmd − q̇)
    τ     = J_n ⊙ q̈_ref + τ̂_dis
    τ̂_dis = LPF_g(τ + g J_n q̇) − g J_n q̇

With the nominal model J_n q̈ = τ − τ_dis (τ_dis collects gravity, friction, contact torques and
the inertia error (J − J_n) q̈), τ̂_dis = g/(s+g)·(τ − J_n q̈) is the observer written without an
acceleration measurement. Feeding τ̂_dis forward makes each joint behave as J_n q̈ = J_n q̈_ref
below the observer bandwidth g, so the closed loop is s² + Kd s + Kp per joint.

Discretisation at the controller period dt:

* The low-pass is discretised exactly for a held input: w ← w + a (u − w), a = 1 − exp(−g dt).
* The pseudo-differentiation filter s·g_d/(s + g_d) (g_d = 2π·cutoff) is discretised with its pole
  matched, e^{−g_d dt}, and unit gain on ramps: y_k = (a_d/dt)(u_k − w_k), w_{k+1} = w_k + dt·y_k,
  a_d = 1 − exp(−g_d dt), i.e. y = (a_d/dt)(z − 1)/(z − e^{−g_d dt}) u. A constant-velocity command
  therefore gives exactly its velocity (a plain ZOH version would overestimate it by ≈ g_d dt/2).

The observer sees the torque actually sent (after the optional limit), so saturation does not
wind it up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffrl.kernels import KERNELS


def _vec6(value: ArrayLike, label: str) -> NDArray[np.float64]:
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (6,):
        raise ValueError(f"{label} must have shape (6,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{label} must be finite")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class PDDOBParams:
    """Parameters of :class:`JointPDDOB`.

    Attributes:
        kp: Position gain per joint (6,) [1/s²] (acceleration reference per rad of error).
        kd: Velocity gain per joint (6,) [1/s].
        jn: Nominal joint inertia J_n (6,) [kg·m²].
        dob_cutoff_rad_s: Observer low-pass cutoff g [rad/s].
        command_velocity: How q̇_cmd is formed: ``"difference"`` — the backward difference
            (q_cmd − q_cmd_prev)/dt, exact for a command generated every tick; ``"filtered"`` — the
            pseudo-derivative at ``deriv_cutoff_hz`` (its lag at the admittance loop's frequencies
            destabilised the in-hole contact here).
        deriv_cutoff_hz: Pseudo-differentiation cutoff [Hz] (for q̇_cmd when filtered and, with
            ``velocity_source="pseudo"``, for q̇).
        dt: Controller period [s].
        torque_limit: Symmetric torque limit per joint (6,) [N·m], or None.
        velocity_source: ``"sim"`` — the caller passes the measured q̇ to :meth:`JointPDDOB.step`;
            ``"pseudo"`` — q̇ is the pseudo-derivative of the measured q.
        dob_enabled: False turns the observer off (τ = J_n q̈_ref), e.g. to show what it rejects.
    """

    kp: NDArray[np.float64]
    kd: NDArray[np.float64]
    jn: NDArray[np.float64]
    dob_cutoff_rad_s: float = 200.0
    deriv_cutoff_hz: float = 12.0
    command_velocity: Literal["difference", "filtered"] = "difference"
    dt: float = 1e-3
    torque_limit: NDArray[np.float64] | None = None
    velocity_source: Literal["sim", "pseudo"] = "sim"
    dob_enabled: bool = True

    def __post_init__(self) -> None:
        for label in ("kp", "kd", "jn"):
            object.__setattr__(self, label, _vec6(getattr(self, label), label))
        if np.any(self.jn <= 0.0):
            raise ValueError("nominal inertia jn must be positive on every joint")
        if self.torque_limit is not None:
            limit = _vec6(self.torque_limit, "torque_limit")
            if np.any(limit <= 0.0):
                raise ValueError("torque_limit must be positive on every joint")
            object.__setattr__(self, "torque_limit", limit)
        for label in ("dob_cutoff_rad_s", "deriv_cutoff_hz", "dt"):
            value = getattr(self, label)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{label} must be positive and finite, got {value!r}")
        if self.velocity_source not in ("sim", "pseudo"):
            raise ValueError(f"velocity_source must be 'sim' or 'pseudo', got {self.velocity_source!r}")


def _floats6(u: ArrayLike) -> list[float]:
    return u.tolist() if isinstance(u, np.ndarray) else [float(v) for v in u]  # type: ignore[union-attr]


class _PseudoDerivative:
    """Matched-pole, unit-ramp-gain discretisation of s·g/(s+g) for a 6-vector (plain floats)."""

    def __init__(self, cutoff_hz: float, dt: float) -> None:
        a = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)
        self._gain = a / dt
        self._dt = dt
        self._w = [0.0] * 6
        self.y = [0.0] * 6

    def reset(self, u0: ArrayLike) -> None:
        self._w = _floats6(u0)
        self.y = [0.0] * 6

    def step(self, u: list[float]) -> list[float]:
        g, dt, w = self._gain, self._dt, self._w
        y = [(u[i] - w[i]) * g for i in range(6)]
        # w integrates the estimate so it tracks u; w ← w + dt·y
        for i in range(6):
            w[i] += dt * y[i]
        self.y = y
        return y


class _Difference:
    """Backward difference (u_k − u_{k−1})/dt for a 6-vector (plain floats)."""

    def __init__(self, dt: float) -> None:
        self._inv_dt = 1.0 / dt
        self._prev = [0.0] * 6
        self.y = [0.0] * 6

    def reset(self, u0: ArrayLike) -> None:
        self._prev = _floats6(u0)
        self.y = [0.0] * 6

    def step(self, u: list[float]) -> list[float]:
        inv, prev = self._inv_dt, self._prev
        y = [(u[i] - prev[i]) * inv for i in range(6)]
        self._prev = list(u)
        self.y = y
        return y


class JointPDDOB:
    """PD acceleration reference + disturbance observer for six joints (see module docstring).

    Args:
        params: :class:`PDDOBParams`.

    Call :meth:`reset` before the first :meth:`step`.
    """

    def __init__(self, params: PDDOBParams) -> None:
        self.params = params
        p = params
        self._a_dob = 1.0 - math.exp(-p.dob_cutoff_rad_s * p.dt)
        self._g_jn = p.dob_cutoff_rad_s * p.jn
        self._cmd_deriv = (
            _PseudoDerivative(p.deriv_cutoff_hz, p.dt)
            if p.command_velocity == "filtered"
            else _Difference(p.dt)
        )
        self._q_deriv = _PseudoDerivative(p.deriv_cutoff_hz, p.dt)
        # The 1 kHz step runs on plain floats (≈2.5× cheaper than 6-element numpy ufuncs, and the
        # same IEEE operations in the same order); the arrays below are its published outputs.
        self._kp, self._kd, self._jn = p.kp.tolist(), p.kd.tolist(), p.jn.tolist()
        self._g_jn_l = self._g_jn.tolist()
        self._limit = None if p.torque_limit is None else p.torque_limit.tolist()
        self._w = np.zeros(6)  # observer low-pass state, LPF(τ + g J_n q̇)
        self._tau = np.zeros(6)
        self._tau_dis = np.zeros(6)
        self._qdd_ref = np.zeros(6)
        self._ready = False

    def reset(self, q0: ArrayLike, tau0: ArrayLike) -> None:
        """Start at rest at q0 holding tau0 (e.g. the gravity torque) without a transient.

        Sets both derivative filters to q0 (zero velocity) and the observer so that τ̂_dis = tau0;
        with q_cmd = q0 and q̇ = 0 the first torque is then exactly tau0.

        Args:
            q0: Joint positions (6,) [rad].
            tau0: Joint torques holding the robot at rest (6,) [N·m].
        """
        q0_arr = np.asarray(q0, dtype=np.float64)
        tau0_arr = np.asarray(tau0, dtype=np.float64)
        self._cmd_deriv.reset(q0_arr)
        self._q_deriv.reset(q0_arr)
        # τ̂ = w − g J_n q̇ with q̇ = 0 → w = tau0.
        self._w[:] = tau0_arr if self.params.dob_enabled else 0.0
        self._tau[:] = tau0_arr
        self._tau_dis[:] = self._w
        self._ready = True

    def step(self, q_cmd: ArrayLike, q: ArrayLike, qd_sim: ArrayLike | None = None) -> NDArray[np.float64]:
        """One controller period.

        Args:
            q_cmd: Commanded joint positions (6,) [rad].
            q: Measured joint positions (6,) [rad].
            qd_sim: Measured joint velocities (6,) [rad/s]; required when
                ``velocity_source="sim"``, ignored for ``"pseudo"``.

        Returns:
            The joint torque τ (6,) [N·m]. This is an array the controller owns and overwrites on
            the next step: copy it if you keep it.
        """
        if not self._ready:
            raise RuntimeError("call reset(q0, tau0) before step()")
        p = self.params
        qc = _floats6(q_cmd)
        qd_cmd = self._cmd_deriv.step(qc)
        if p.velocity_source == "pseudo":
            qm = _floats6(q)
            qd = self._q_deriv.step(qm)
        elif qd_sim is None:
            raise ValueError("velocity_source='sim' needs qd_sim")
        elif KERNELS is not None:
            qm, qd = q, qd_sim  # the compiled step reads arrays as buffers: no conversion
        else:
            qm, qd = _floats6(q), _floats6(qd_sim)
        if KERNELS is not None:
            KERNELS.pd_dob(
                qc, qm, qd_cmd, qd, self._kp, self._kd, self._jn, self._g_jn_l, self._limit,
                self._w, self._a_dob, p.dob_enabled, self._tau, self._tau_dis, self._qdd_ref,
            )  # fmt: skip
            return self._tau
        kp, kd, jn, gjn, limit = self._kp, self._kd, self._jn, self._g_jn_l, self._limit
        w = self._w.tolist()
        dob, a = p.dob_enabled, self._a_dob
        tau = [0.0] * 6
        dis = [0.0] * 6
        qdd = [0.0] * 6
        for i in range(6):
            # q̈_ref = Kp (q_cmd − q) + Kd (q̇_cmd − q̇)
            qdd[i] = r = (qc[i] - qm[i]) * kp[i] + (qd_cmd[i] - qd[i]) * kd[i]
            t = jn[i] * r
            if dob:
                gjq = gjn[i] * qd[i]
                dis[i] = w[i] - gjq
                t += dis[i]
            if limit is not None:
                t = min(max(t, -limit[i]), limit[i])
            if dob:
                # Observer input u = τ (as sent) + g J_n q̇; exact ZOH low-pass update for the next step.
                w[i] += ((t + gjq) - w[i]) * a
            tau[i] = t
        self._w[:] = w
        self._tau[:] = tau
        self._tau_dis[:] = dis
        self._qdd_ref[:] = qdd
        return self._tau

    @property
    def disturbance_estimate(self) -> NDArray[np.float64]:
        """τ̂_dis of the last step (6,) [N·m] (owned, overwritten each step)."""
        return self._tau_dis

    @property
    def qdd_ref(self) -> NDArray[np.float64]:
        """q̈_ref of the last step (6,) [rad/s²] (owned, overwritten each step)."""
        return self._qdd_ref

    @property
    def qd_cmd(self) -> NDArray[np.float64]:
        """Pseudo-derivative of q_cmd from the last step (6,) [rad/s] (owned)."""
        return np.array(self._cmd_deriv.y)
