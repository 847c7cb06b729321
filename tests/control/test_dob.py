"""Joint PD + disturbance observer on a simulated rigid 6-joint system with wrong inertias."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stiffrl.control.dob import JointPDDOB, PDDOBParams

DT = 1e-3
KP, KD = 500.0, 50.0
JN = np.array([1.58, 2.08, 1.09, 0.081, 0.112, 0.035])  # paper Table I [kg·m²]
J_TRUE = JN * (1.0 + 0.3 * np.array([1, -1, 1, -1, 1, -1]))  # ±30 %, mixed signs
TAU_EXT = np.array([5.0, -3.0, 2.0, 0.5, -0.3, 0.1])  # constant disturbance [N·m]
STEP = 0.1  # [rad]

# Prediction. With an ideal DOB each joint is q̈ = q̈_ref: s² + Kd s + Kp = 0 → s = −25 ± √125,
# dominant pole p = −13.82 1/s. 2 % settling of a first-order mode: ln(50)/13.82 = 0.283 s. The
# measured value may exceed it by a modest factor (1.3) for the DOB's finite 200 rad/s bandwidth,
# the 12 Hz command pseudo-derivative (its kick overshoots ≈ 20 %) and the ±30 % inertia error.
P_DOM = 25.0 - math.sqrt(25.0**2 - KP)
T_SETTLE_PRED = math.log(50.0) / P_DOM


def params(**overrides: object) -> PDDOBParams:
    base = dict(
        kp=np.full(6, KP),
        kd=np.full(6, KD),
        jn=JN,
        dob_cutoff_rad_s=200.0,
        deriv_cutoff_hz=12.0,
        dt=DT,
        command_velocity="filtered",  # these step tests were designed with the 12 Hz pseudo-derivative
    )
    base.update(overrides)
    return PDDOBParams(**base)  # type: ignore[arg-type]


def simulate(
    ctrl: JointPDDOB,
    q_cmd: np.ndarray,
    duration_s: float,
    j_true: np.ndarray = J_TRUE,
    tau_ext: np.ndarray = TAU_EXT,
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid decoupled joints J q̈ = τ + τ_ext, integrated exactly for τ held over dt."""
    q = np.zeros(6)
    qd = np.zeros(6)
    n = round(duration_s / DT)
    qs = np.empty((n, 6))
    taus = np.empty((n, 6))
    for i in range(n):
        tau = ctrl.step(q_cmd, q, qd)
        taus[i] = tau
        acc = (tau + tau_ext) / j_true
        q = q + qd * DT + 0.5 * acc * DT * DT
        qd = qd + acc * DT
        qs[i] = q
    return qs, taus


def settling_time(qs: np.ndarray, target: float, band: float) -> np.ndarray:
    """Per joint: time after which |q − target| stays within band [s]."""
    outside = np.abs(qs - target) > band
    return np.array([(np.nonzero(outside[:, j])[0].max() + 1) * DT for j in range(qs.shape[1])])


@pytest.mark.parametrize("velocity_source", ["sim", "pseudo"])
def test_step_settles_within_bandwidth_prediction_with_zero_error(velocity_source: str) -> None:
    ctrl = JointPDDOB(params(velocity_source=velocity_source))
    ctrl.reset(np.zeros(6), np.zeros(6))  # the observer is not told the disturbance
    qs, _ = simulate(ctrl, np.full(6, STEP), 2.0)
    t_s = settling_time(qs, STEP, 0.02 * STEP)
    # Measured 0.292–0.298 s ("sim") and 0.321–0.346 s ("pseudo") against 0.283 s predicted.
    assert np.all(t_s <= 1.3 * T_SETTLE_PRED), t_s
    assert np.all(t_s >= 0.8 * T_SETTLE_PRED), t_s  # not faster than the loop bandwidth allows
    assert np.allclose(qs[-1], STEP, rtol=0, atol=1e-8)  # zero steady-state error under τ_ext
    # At rest the observer estimate is τ − J_n q̈ = −τ_ext.
    # ("pseudo" is still converging at 2 s: 4e-5 N·m off on joint 2.)
    assert np.allclose(ctrl.disturbance_estimate, -TAU_EXT, rtol=0, atol=1e-4)


def test_dob_makes_the_joints_follow_the_nominal_model() -> None:
    def run(dob: bool, j_true: np.ndarray, tau_ext: np.ndarray) -> np.ndarray:
        ctrl = JointPDDOB(params(dob_enabled=dob))
        ctrl.reset(np.zeros(6), np.zeros(6))
        return simulate(ctrl, np.full(6, STEP), 2.0, j_true=j_true, tau_ext=tau_ext)[0]

    q_nominal = run(False, JN, np.zeros(6))  # the design model: J = J_n, no disturbance
    dev_dob = np.max(np.abs(run(True, J_TRUE, TAU_EXT) - q_nominal), axis=0) / STEP
    dev_pd = np.max(np.abs(run(False, J_TRUE, TAU_EXT) - q_nominal), axis=0) / STEP
    # With the observer the ±30 % inertia error and τ_ext move the response by ≤ 4.7 % of the step
    # (peak at 25–50 ms, inside the observer's 1/g = 5 ms lag of the command kick); PD alone by
    # 9–14 %. The nominal loop itself settles in 0.289 s against the 0.283 s prediction.
    assert np.all(dev_dob < 0.05)
    assert np.all(dev_pd > 1.8 * dev_dob)
    assert settling_time(q_nominal, STEP, 0.02 * STEP) == pytest.approx(T_SETTLE_PRED, rel=0.05)


def test_without_dob_constant_disturbance_leaves_error() -> None:
    ctrl = JointPDDOB(params(dob_enabled=False))
    ctrl.reset(np.zeros(6), np.zeros(6))
    qs, _ = simulate(ctrl, np.full(6, STEP), 4.0)
    # Steady state of J q̈ = J_n(Kp e + Kd ė) + τ_ext: q − q_cmd = τ_ext/(J_n Kp), e.g. 6.3 mrad on
    # joint 1 and 12.3 mrad on joint 4 — the error the observer removes.
    expected = TAU_EXT / (JN * KP)
    assert np.allclose(qs[-1] - STEP, expected, rtol=1e-6)
    assert np.all(np.abs(qs[-1] - STEP) > 2e-3)


def test_reset_holds_gravity_without_transient() -> None:
    q0 = np.array([0.1, -0.2, 0.3, 0.0, 0.5, -0.1])
    ctrl = JointPDDOB(params())
    tau0 = -TAU_EXT  # the torque that holds the robot at rest against the disturbance
    ctrl.reset(q0, tau0)
    q = q0.copy()
    qd = np.zeros(6)
    for _ in range(500):
        tau = ctrl.step(q0, q, qd)
        acc = (tau + TAU_EXT) / J_TRUE
        q = q + qd * DT + 0.5 * acc * DT * DT
        qd = qd + acc * DT
    assert np.allclose(tau, tau0, rtol=0, atol=1e-12)
    assert np.max(np.abs(q - q0)) < 1e-14


def test_pseudo_derivative_closed_form() -> None:
    ctrl = JointPDDOB(params())
    ctrl.reset(np.zeros(6), np.zeros(6))
    g = 2 * math.pi * 12.0
    a = 1 - math.exp(-g * DT)
    q = np.zeros(6)
    # Unit step in q_cmd: y_k = (a/dt)(1 − a)^k — the matched pole e^{−g dt} with unit ramp gain.
    ys = [ctrl.step(np.ones(6), q, q) is not None and ctrl.qd_cmd[0] for _ in range(5)]
    assert np.allclose(ys, [(a / DT) * (1 - a) ** k for k in range(5)], rtol=1e-12)
    # Ramp r·t: after the transient (e^{−75 t}) the estimate is exactly r.
    ctrl.reset(np.zeros(6), np.zeros(6))
    r = 0.7
    for k in range(1000):
        ctrl.step(np.full(6, r * k * DT), q, q)
    assert np.allclose(ctrl.qd_cmd, r, rtol=1e-12)


def test_torque_limit_and_returned_array() -> None:
    limit = np.full(6, 1.0)
    ctrl = JointPDDOB(params(torque_limit=limit))
    ctrl.reset(np.zeros(6), np.zeros(6))
    tau = ctrl.step(np.full(6, 1.0), np.zeros(6), np.zeros(6))
    assert np.allclose(np.abs(tau), 1.0, rtol=0, atol=0)  # 500·J_n·1 rad saturates on every joint
    tau2 = ctrl.step(np.full(6, 1.0), np.zeros(6), np.zeros(6))
    assert tau2 is tau  # the controller's own buffer, overwritten each step
    with pytest.raises(ValueError, match="qd_sim"):
        ctrl.step(np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError, match="jn"):
        params(jn=np.zeros(6))


def test_command_velocity_difference_is_the_backward_difference() -> None:
    ctrl = JointPDDOB(params(command_velocity="difference"))
    ctrl.reset(np.zeros(6), np.zeros(6))
    q = np.zeros(6)
    ramp = [np.full(6, 1e-3 * k) for k in range(1, 5)]  # 1 rad/s ramp
    ys = [ctrl.step(u, q, q) is not None and float(ctrl.qd_cmd[0]) for u in ramp]
    assert ys == pytest.approx([1.0, 1.0, 1.0, 1.0], rel=1e-9)
