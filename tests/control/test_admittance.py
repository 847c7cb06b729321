"""Discrete admittance model: matrix exponential, step response, static deflection, stability."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _paper import K1_PRINTED_T, K2_T, K3_T, K4_T, KR, PERIODS, ZETA, M

from stiffrl.control.admittance import AdmittanceModel
from stiffrl.control.linalg import admittance_transition, expm, zoh_discretise
from stiffrl.control.stiffness import (
    TimeVaryingStiffness,
    analyse_stiffness,
    damping_from_ratio,
    rot_z,
    rotate_stiffness,
    stiffness_from_blocks,
)


def paper_set() -> dict[str, np.ndarray]:
    k2 = stiffness_from_blocks(K2_T, KR)
    return {
        "K1": rotate_stiffness(k2, rot_z(math.radians(-45.0))),
        "K1_printed": stiffness_from_blocks(K1_PRINTED_T, KR),
        "K2": k2,
        "K3": stiffness_from_blocks(K3_T, KR),
        "K4": stiffness_from_blocks(K4_T, KR),
    }


def k5() -> TimeVaryingStiffness:
    """Gear-task K5: diag(300, 300, 400 N/m; 5, 5, 5 Nm/rad) + K[rz, z] = 200 sin(2πt)."""
    base = stiffness_from_blocks(np.diag([300.0, 300.0, 400.0]), np.diag([5.0, 5.0, 5.0]))
    return TimeVaryingStiffness(base, ((5, 2, 200.0, 2.0 * math.pi, 0.0),))


def mathieu_stiffness() -> tuple[TimeVaryingStiffness, np.ndarray]:
    """x-axis k(t) = 250 + 100 sin(10π t) N/m, ζ = 0.02: pumped at 2ω0, every frozen K(t) stable."""
    base = stiffness_from_blocks(np.diag([250.0, 300.0, 300.0]), KR)
    kt = TimeVaryingStiffness(base, ((0, 0, 100.0, 10.0 * math.pi, 0.0),))
    return kt, damping_from_ratio(M, base, 0.02)


# ------------------------------------------------------------------ matrix exponential


def taylor_expm(a: np.ndarray, terms: int = 60) -> np.ndarray:
    out = np.eye(a.shape[0])
    term = np.eye(a.shape[0])
    for n in range(1, terms):
        term = term @ a / n
        out = out + term
    return out


@pytest.mark.parametrize("scale", [1e-3, 0.1, 0.5, 1.5, 4.0])
def test_expm_matches_taylor_series(scale: float) -> None:
    # Norms spanning the Padé degrees 3 … 13; the series converges well for ‖A‖ ≤ ~10.
    a = np.random.default_rng(0).normal(size=(8, 8))
    a *= scale / np.linalg.norm(a, 1)
    assert np.allclose(expm(a), taylor_expm(a), rtol=1e-13, atol=1e-14)


def test_expm_matches_eigendecomposition_with_scaling() -> None:
    # ‖A‖₁ ≈ 200: needs scaling and squaring; compare with V e^Λ V⁻¹ of a diagonalisable A.
    rng = np.random.default_rng(1)
    v = rng.normal(size=(6, 6))
    lam = np.array([-50.0, -20.0, -3.0, 0.5, 1.0, 2.0])
    a = v @ np.diag(lam) @ np.linalg.inv(v)
    expected = v @ np.diag(np.exp(lam)) @ np.linalg.inv(v)
    assert np.allclose(expm(a), expected, rtol=1e-10, atol=1e-10 * np.max(np.abs(expected)))


def test_expm_closed_forms() -> None:
    theta = 2.7
    gen = np.array([[0.0, -theta], [theta, 0.0]])
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    assert np.allclose(expm(gen), rot, atol=1e-14)
    nil = np.array([[0.0, 1.0, 2.0], [0.0, 0.0, 3.0], [0.0, 0.0, 0.0]])
    assert np.allclose(expm(nil), np.eye(3) + nil + nil @ nil / 2, atol=1e-14)
    assert np.array_equal(expm(np.zeros((4, 4))), np.eye(4))


def test_zoh_matches_inverse_formula_when_invertible() -> None:
    k, d, m = 300.0, 50.0, 1.0
    a_c = np.array([[0.0, 1.0], [-k / m, -d / m]])
    b_c = np.array([[0.0], [1.0 / m]])
    a_d, b_d = zoh_discretise(a_c, b_c, 0.005)
    assert np.allclose(a_d, expm(a_c * 0.005), atol=1e-15)
    assert np.allclose(b_d, np.linalg.solve(a_c, (a_d - np.eye(2)) @ b_c), rtol=1e-10, atol=1e-15)


# ------------------------------------------------------------------ step response


def second_order_step(t: np.ndarray, m: float, k: float, zeta: float, f: float) -> np.ndarray:
    """Analytic x(t) of m ẍ + 2ζ√(mk) ẋ + k x = f·1(t) from rest."""
    wn = math.sqrt(k / m)
    xs = f / k
    if zeta < 1.0:
        wd = wn * math.sqrt(1.0 - zeta**2)
        return xs * (1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))
    r = math.sqrt(zeta**2 - 1.0)
    p1, p2 = -wn * (zeta - r), -wn * (zeta + r)
    return xs * (1.0 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2))


K_DIAG = np.array([300.0, 525.0, 800.0, 50.0, 50.0, 50.0])
F_STEP = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])


def step_errors(discretisation: str, zeta: float, period_s: float, base_s: float = 1e-3) -> np.ndarray:
    """Max |x_k − x(kT)| per axis over 3 s, relative to the static deflection F/k."""
    model = AdmittanceModel(M, period_s, discretisation, base_period_s=base_s)
    model.set_stiffness_ratio(np.diag(K_DIAG), zeta)
    n = round(3.0 / period_s)
    xs = np.array([model.update(F_STEP).copy() for _ in range(n)])
    t = np.arange(1, n + 1) * period_s  # update k returns the state at the end of its period
    return np.array(
        [
            np.max(np.abs(xs[:, j] - second_order_step(t, M[j, j], K_DIAG[j], zeta, F_STEP[j])))
            / (F_STEP[j] / K_DIAG[j])
            for j in range(6)
        ]
    )


@pytest.mark.parametrize("zeta", [0.5, 2.5])
def test_exact_step_response_is_exact(zeta: float) -> None:
    assert np.max(step_errors("exact", zeta, 0.001)) < 1e-12
    # ZOH-exact holds at any period for a step input.
    assert np.max(step_errors("exact", zeta, 0.02)) < 1e-12


@pytest.mark.parametrize("zeta", [0.5, 2.5])
def test_euler_step_response_first_order_accurate(zeta: float) -> None:
    err_1ms = step_errors("euler", zeta, 0.001)
    # Within 1 % at 1 ms where ω_n T ≤ 0.023 (k = 300, 525 N/m): measured 0.71 %/0.94 % (ζ = 0.5),
    # 0.30 %/0.39 % (ζ = 2.5).
    assert np.all(err_1ms[:2] < 0.01)
    # The error is first order in ω_n T (≈ 0.41 ω_n T at ζ = 0.5): the stiff rotational axes
    # (ω_n = 70.7 rad/s) are off by 2.9 % (ζ = 0.5) / 1.2 % (ζ = 2.5) at 1 ms ...
    assert np.all(err_1ms[3:] > 0.01)
    # ... and halving T halves it.
    err_half = step_errors("euler", zeta, 0.0005, base_s=0.0005)
    assert np.allclose(err_1ms / err_half, 2.0, rtol=0.05)


# ------------------------------------------------------------------ static deflection


@pytest.mark.parametrize("discretisation", ["exact", "euler"])
@pytest.mark.parametrize("name", ["K1", "K1_printed", "K2", "K3", "K4"])
def test_static_deflection_is_compliance_times_wrench(discretisation: str, name: str) -> None:
    k = paper_set()[name]
    f = np.array([1.0, -2.0, 3.0, 0.1, -0.05, 0.02])
    model = AdmittanceModel(M, 0.001, discretisation)
    model.set_stiffness_ratio(k, ZETA)
    # Slowest pole: ω(ζ − √(ζ²−1)) = 3.3 1/s for the 250 N/m mode; 12 s leaves e^−40.
    for _ in range(12000):
        model.update(f)
    assert np.allclose(model.x, np.linalg.solve(k, f), rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(model.v)) < 1e-12


# ------------------------------------------------------------------ stability vs simulation


def simulate_growth(model: AdmittanceModel, duration_s: float, time_varying: bool) -> tuple[bool, float]:
    """From a perturbed state with F = 0: (bounded?, per-update growth over the second half)."""
    rng = np.random.default_rng(7)
    model.reset(rng.normal(size=6) * 1e-3, rng.normal(size=6) * 1e-3)
    n = round(duration_s / model.period_s)
    f = np.zeros(6)
    norm0 = float(np.linalg.norm(np.concatenate([model.x, model.v])))
    norm_half = norm0
    for i in range(n):
        model.update(f, t=i * model.period_s if time_varying else None)
        norm = float(np.linalg.norm(np.concatenate([model.x, model.v])))
        if i + 1 == n // 2:
            norm_half = norm
        if norm > 1e6 * norm0:
            return False, math.inf
    return norm < norm0, (norm / norm_half) ** (1.0 / (n - n // 2))


@pytest.mark.parametrize("discretisation", ["exact", "euler"])
def test_stability_verdicts_agree_with_simulation(discretisation: str) -> None:
    verdicts = []
    for name, k in paper_set().items():
        rep = analyse_stiffness(name, k, M, damping_ratio=ZETA, discretisation=discretisation)
        for period in PERIODS:
            model = AdmittanceModel(M, period, discretisation)
            model.set_stiffness_ratio(k, ZETA)
            bounded, rate = simulate_growth(model, 10.0, time_varying=False)
            assert bounded == rep.stable_at[period], (name, period)
            if bounded:
                # The decay over the second half is the dominant (slowest) mode's: ρ per update.
                assert rate == pytest.approx(rep.spectral_radius[period], rel=1e-4)
            verdicts.append(bounded)
    # The set contains unstable cases exactly when Euler runs at 20 ms.
    assert verdicts.count(False) == (5 if discretisation == "euler" else 0)


def test_rotational_block_is_what_breaks_euler_at_20ms() -> None:
    # Semi-implicit Euler on one mode is stable iff 0 < Tc < 2 and T²ω² < 4 − 2Tc (Jury), c = 2ζω.
    # Translational 100 N/m (ω = 10 rad/s): Tc = 1.0 at 20 ms, stable. Rotational 0.5 Nm/rad on
    # 0.01 kg·m² (ω = 7.07): Tc = 0.71, stable; 50 Nm/rad (ω = 70.7): Tc = 7.07 > 2, unstable.
    for k_rot, stable in ((0.5, True), (50.0, False)):
        k = stiffness_from_blocks(np.diag([100.0] * 3), np.diag([k_rot] * 3))
        w = math.sqrt(k_rot / 0.01)
        tc = 0.02 * 2 * ZETA * w
        assert (0 < tc < 2 and (0.02 * w) ** 2 < 4 - 2 * tc) == stable
        rep = analyse_stiffness("k", k, M, damping_ratio=ZETA, periods_s=(0.02,), discretisation="euler")
        model = AdmittanceModel(M, 0.02, "euler")
        model.set_stiffness_ratio(k, ZETA)
        assert simulate_growth(model, 10.0, time_varying=False)[0] == rep.stable_at[0.02] == stable
        # The ZOH-exact model of the same K is stable either way.
        assert analyse_stiffness("k", k, M, damping_ratio=ZETA, periods_s=(0.02,)).stable_at[0.02]


@pytest.mark.parametrize("discretisation", ["exact", "euler"])
def test_time_varying_verdicts_agree_with_simulation(discretisation: str) -> None:
    kt = k5()
    rep = analyse_stiffness("K5", kt, M, damping_ratio=ZETA, discretisation=discretisation)
    for period in PERIODS:
        model = AdmittanceModel(M, period, discretisation)
        model.set_stiffness_ratio(kt, ZETA)
        bounded, _ = simulate_growth(model, 6.0, time_varying=True)
        assert bounded == rep.stable_at[period], period
    # Parametric resonance: every frozen K(t) is stable but the pumped model grows, as the
    # monodromy says; growth per 0.2 s variation period ≈ its spectral radius.
    kt_m, d_m = mathieu_stiffness()
    rep_m = analyse_stiffness("mathieu", kt_m, M, d=d_m, periods_s=(0.005,), discretisation=discretisation)
    model = AdmittanceModel(M, 0.005, discretisation)
    model.set_stiffness(kt_m, d_m)
    bounded, rate = simulate_growth(model, 8.0, time_varying=True)
    assert not bounded and not rep_m.stable_at[0.005]
    assert rate**40 == pytest.approx(rep_m.spectral_radius[0.005], rel=0.02)


# ------------------------------------------------------------------ switching, caching, holding


def test_state_is_continuous_across_a_switch_and_cache_is_reused() -> None:
    ks = paper_set()
    model = AdmittanceModel(M, 0.002, "exact")
    model.set_stiffness_ratio(ks["K2"], ZETA, key=1)
    f = np.array([0.5, -0.3, 4.0, 0.0, 0.01, 0.0])
    for _ in range(100):
        model.update(f)
    x_before, v_before = model.x.copy(), model.v.copy()
    model.set_stiffness_ratio(ks["K4"], ZETA, key=3)
    assert np.array_equal(model.x, x_before) and np.array_equal(model.v, v_before)
    # The first update after the switch is exactly A_K4 z + B_K4 F from the unchanged state.
    a, b = admittance_transition(
        np.linalg.inv(M), damping_from_ratio(M, ks["K4"], ZETA), ks["K4"], 0.002, "exact"
    )
    expected = a @ np.concatenate([x_before, v_before]) + b @ f
    model.update(f)
    assert np.allclose(np.concatenate([model.x, model.v]), expected, rtol=1e-12, atol=1e-15)
    # Switching back and forth reuses the cached matrices (same objects, no recomputation).
    a_k4 = model.transition[0]
    model.set_stiffness_ratio(ks["K2"], ZETA, key=1)
    assert model.cache_size == 2 and model.transition[0] is not a_k4
    model.set_stiffness_ratio(ks["K4"], ZETA, key=3)
    assert model.transition[0] is a_k4
    with pytest.raises(ValueError, match="different"):
        model.set_stiffness_ratio(ks["K3"], ZETA, key=1)


def test_tick_holds_output_between_updates() -> None:
    model = AdmittanceModel(M, 0.005, "exact")
    assert model.ticks_per_update == 5
    model.set_stiffness_ratio(paper_set()["K4"], ZETA)
    f = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    outputs = [model.tick(f if i % 5 == 0 else f * 100).copy() for i in range(10)]
    # Updates on ticks 0 and 5 only, each sampling F at that tick (the ×100 wrenches are never seen).
    ref = AdmittanceModel(M, 0.005, "exact")
    ref.set_stiffness_ratio(paper_set()["K4"], ZETA)
    first, second = ref.update(f).copy(), ref.update(f).copy()
    assert all(np.array_equal(o, first) for o in outputs[:5])
    assert all(np.array_equal(o, second) for o in outputs[5:])


def test_errors() -> None:
    with pytest.raises(ValueError, match="whole multiple"):
        AdmittanceModel(M, 0.0025, "exact")
    with pytest.raises(ValueError, match="discretisation"):
        AdmittanceModel(M, 0.001, "rk4")  # type: ignore[arg-type]
    model = AdmittanceModel(M, 0.001, "exact")
    with pytest.raises(RuntimeError, match="set_stiffness"):
        model.update(np.zeros(6))
    model.set_stiffness_ratio(k5(), ZETA)
    with pytest.raises(ValueError, match="time"):
        model.update(np.zeros(6))
    assert isinstance(k5(), TimeVaryingStiffness)


def test_time_varying_phase_cache_matches_recomputation() -> None:
    kt = k5()
    d = damping_from_ratio(M, kt.base, ZETA)
    model = AdmittanceModel(M, 0.02, "exact")
    model.set_stiffness(kt, d, key=5)
    rng = np.random.default_rng(2)
    z = np.zeros(12)
    m_inv = np.linalg.inv(M)
    # 2.5 variation periods (K5: 1 s = 50 updates): the last 1.5 periods reuse cached phases.
    for i in range(125):
        f = rng.normal(size=6)
        a, b = admittance_transition(m_inv, d, kt.at(i * 0.02), 0.02, "exact")
        z = a @ z + b @ f
        model.update(f, t=i * 0.02)
    assert np.allclose(np.concatenate([model.x, model.v]), z, rtol=1e-10, atol=1e-14)
    with pytest.raises(ValueError, match="different"):
        model.set_stiffness(kt, 2 * d, key=5)
