"""Stiffness design and analysis against closed-form answers (Oikawa et al. 2020, Sec. III-C)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _paper import K1_PRINTED_T, K2_T, K3_T, K4_T, KR, PERIODS, ZETA, M

from stiffrl.control.stiffness import (
    SingularStiffnessError,
    TimeVaryingStiffness,
    analyse_action_set,
    analyse_stiffness,
    damping_from_ratio,
    design_stiffness,
    period_key_ms,
    report_to_json_dict,
    rot_x,
    rot_y,
    rot_z,
    rotate_stiffness,
    stiffness_from_blocks,
    transition_matrix,
)

FZ = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def paper_set() -> dict[str, np.ndarray]:
    k2 = stiffness_from_blocks(K2_T, KR)
    return {
        "K1": rotate_stiffness(k2, rot_z(math.radians(-45.0))),
        "K1_printed": stiffness_from_blocks(K1_PRINTED_T, KR),
        "K2": k2,
        "K3": stiffness_from_blocks(K3_T, KR),
        "K4": stiffness_from_blocks(K4_T, KR),
    }


def k5(omega_rad_s: float = 2.0 * math.pi) -> TimeVaryingStiffness:
    base = stiffness_from_blocks(np.diag([300.0, 300.0, 400.0]), np.diag([5.0, 5.0, 5.0]))
    return TimeVaryingStiffness(base, ((5, 2, 200.0, omega_rad_s, 0.0),))


# ------------------------------------------------------------------ rotations and construction


def test_rotations_are_right_handed() -> None:
    # R_z(90°) maps x to y, R_x(90°) maps y to z, R_y(90°) maps z to x.
    assert np.allclose(rot_z(math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    assert np.allclose(rot_x(math.pi / 2) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    assert np.allclose(rot_y(math.pi / 2) @ [0, 0, 1], [1, 0, 0], atol=1e-15)


def test_rotate_stiffness_is_block_conjugation() -> None:
    k = stiffness_from_blocks(K2_T, KR, coupling=np.arange(9.0).reshape(3, 3))
    r = rot_x(0.3) @ rot_y(-0.7) @ rot_z(1.1)
    kr = rotate_stiffness(k, r)
    assert np.allclose(kr[:3, :3], r @ K2_T @ r.T, rtol=0, atol=1e-12)
    assert np.allclose(kr[:3, 3:], r @ k[:3, 3:] @ r.T, rtol=0, atol=1e-12)
    # Rotating back recovers K; eigenvalues of a symmetric K are invariant.
    assert np.allclose(rotate_stiffness(kr, r.T), k, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="rotation"):
        rotate_stiffness(k, np.diag([1.0, 1.0, -1.0]))


def test_stiffness_from_blocks_layout() -> None:
    c = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    k = stiffness_from_blocks(K4_T, KR, coupling=c)
    assert np.array_equal(k[:3, :3], K4_T) and np.array_equal(k[3:, 3:], KR)
    assert np.array_equal(k[:3, 3:], c) and np.array_equal(k[3:, :3], c.T)
    lower = np.zeros((3, 3))
    lower[2, 2] = 7.0
    k_ns = stiffness_from_blocks(K4_T, KR, coupling_lower=lower)
    assert k_ns[5, 2] == 7.0 and k_ns[2, 5] == 0.0


# ------------------------------------------------------------------ design


@pytest.mark.parametrize("name", ["K1", "K1_printed", "K2", "K3", "K4"])
def test_design_from_compliance_columns_round_trips(name: str) -> None:
    k = paper_set()[name]
    forces = np.array([1.0, 2.0, 5.0, 0.1, 0.2, 0.3])
    deformations = np.linalg.inv(k) * forces[np.newaxis, :]
    assert np.allclose(design_stiffness(deformations, forces), k, rtol=1e-9, atol=1e-9)


def test_design_with_rotation_gives_rotated_k1() -> None:
    k2 = paper_set()["K2"]
    forces = np.ones(6)
    k1 = design_stiffness(np.linalg.inv(k2), forces, rotation=rot_z(math.radians(-45.0)))
    assert np.allclose(k1, paper_set()["K1"], rtol=0, atol=1e-9)
    # DESIGN §1 gives the rotated block to rounding: ±194.45 off-diagonal in the z row/column.
    expected = [[662.5, 137.5, -194.454], [137.5, 662.5, 194.454], [-194.454, 194.454, 525.0]]
    assert np.allclose(k1[:3, :3], expected, rtol=0, atol=1e-3)


def test_fz_deflections_of_paper_matrices() -> None:
    ks = paper_set()
    mm = {name: (np.linalg.inv(k) @ FZ)[:3] * 1e3 for name, k in ks.items()}
    assert np.allclose(mm["K1"], [0.972, -0.972, 2.625], rtol=0, atol=1e-3)
    assert np.allclose(mm["K1_printed"], [0.968, -0.684, 1.936], rtol=0, atol=1e-3)
    assert np.allclose(mm["K2"], [1.375, 0.0, 2.625], rtol=0, atol=1e-9)
    assert np.allclose(mm["K3"], [0.0, -1.375, 2.625], rtol=0, atol=1e-9)
    assert np.allclose(mm["K4"], [0.0, 0.0, 1.25], rtol=0, atol=1e-9)


def test_design_rejects_zero_force_and_dependent_deformations() -> None:
    with pytest.raises(ValueError, match=r"axis rz is zero"):
        design_stiffness(np.eye(6), np.array([1.0, 1, 1, 1, 1, 0]))
    dx = np.eye(6)
    dx[:, 1] = dx[:, 0]  # y deforms exactly like x: no stiffness does that
    with pytest.raises(ValueError, match="singular"):
        design_stiffness(dx, np.ones(6))


# ------------------------------------------------------------------ time-varying stiffness


def test_time_varying_at_writes_into_out() -> None:
    kt = k5()
    out = np.zeros((6, 6))
    for t in (0.0, 0.1, 0.25, 0.9):
        res = kt.at(t, out=out)
        assert res is out
        expected = np.array(kt.base)
        expected[5, 2] += 200.0 * math.sin(2.0 * math.pi * t)
        assert np.allclose(out, expected, rtol=0, atol=1e-12)
    assert kt.at(0.25)[5, 2] == pytest.approx(200.0, abs=1e-12)
    with pytest.raises(ValueError):
        kt.base[0, 0] = 1.0  # the base is read-only: a frozen parameter object


def test_period_is_lcm_or_longest() -> None:
    base = np.eye(6)
    assert k5().period_s == pytest.approx(1.0, rel=1e-12)
    # Periods 1 s and 2/3 s: common period 2 s.
    two = TimeVaryingStiffness(base, ((0, 1, 1.0, 2 * math.pi, 0.0), (1, 0, 1.0, 3 * math.pi, 0.0)))
    assert two.period_s == pytest.approx(2.0, rel=1e-12)
    # 1 s and 1/√2 s are incommensurate: the longest period.
    irr = TimeVaryingStiffness(base, ((0, 1, 1.0, 2 * math.pi, 0.0), (1, 0, 1.0, 2 * math.pi * 2**0.5, 0.0)))
    assert irr.period_s == pytest.approx(1.0, rel=1e-12)
    const = TimeVaryingStiffness(base, ((0, 1, 1.0, 0.0, 0.5),))
    assert const.period_s is None and not const.is_time_varying


# ------------------------------------------------------------------ damping


def test_damping_from_ratio_diagonal_is_2zeta_sqrt_mk() -> None:
    k = stiffness_from_blocks(K4_T, KR)
    d = damping_from_ratio(M, k, ZETA)
    assert np.allclose(d, np.diag(2 * ZETA * np.sqrt(np.diag(M) * np.diag(k))), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("full_m", [False, True])
def test_damping_from_ratio_gives_zeta_per_mode(full_m: bool) -> None:
    rng = np.random.default_rng(3)
    m = M.copy()
    if full_m:
        a = rng.normal(size=(6, 6)) * 0.05
        m = m + a @ a.T
    k = paper_set()["K1"]
    zeta = 0.4
    d = damping_from_ratio(m, k, zeta)
    a_c = np.block([[np.zeros((6, 6)), np.eye(6)], [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    poles = np.linalg.eigvals(a_c)
    # Each underdamped pole s = ω(−ζ ± j√(1−ζ²)): |s| is a natural frequency, −Re s/|s| = ζ.
    assert np.allclose(-poles.real / np.abs(poles), zeta, rtol=0, atol=1e-9)
    omega = np.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real)
    assert np.allclose(np.sort(np.abs(poles)), np.sort(np.repeat(omega, 2)), rtol=1e-9)


def test_damping_from_ratio_rejects_indefinite_stiffness() -> None:
    with pytest.raises(ValueError, match="indefinite"):
        damping_from_ratio(M, np.diag([1.0, 1, 1, 1, 1, -1]), 1.0)


# ------------------------------------------------------------------ analysis


def modal_spectral_radius(k: np.ndarray, period_s: float, discretisation: str) -> float:
    """Closed form: with D from ζ the model splits into scalar modes (ω_i² = eig M⁻¹K_s)."""
    h = period_s
    rho = 0.0
    for w2 in np.linalg.eigvals(np.linalg.solve(M, k)).real:
        w = math.sqrt(w2)
        c = 2 * ZETA * w
        if discretisation == "exact":
            # Continuous poles −ζω ± ω√(ζ²−1); the slow one decays slowest.
            lam = [math.exp(h * w * (-ZETA + s * math.sqrt(ZETA**2 - 1))) for s in (1, -1)]
        else:
            # Semi-implicit Euler: λ² − (2 − hc − h²ω²)λ + (1 − hc) = 0.
            lam = np.abs(np.roots([1.0, -(2 - h * c - h * h * w2), 1 - h * c])).tolist()
        rho = max(rho, *lam)
    return rho


@pytest.mark.parametrize("discretisation", ["exact", "euler"])
def test_paper_set_stability_matches_modal_closed_form(discretisation: str) -> None:
    reports = analyse_action_set(paper_set(), M, damping_ratio=ZETA, discretisation=discretisation)
    for rep, (name, k) in zip(reports, paper_set().items(), strict=True):
        assert rep.name == name
        for period in PERIODS:
            expected = modal_spectral_radius(k, period, discretisation)
            assert rep.spectral_radius[period] == pytest.approx(expected, rel=1e-9)
            # ZOH-exact discretisation of a stable model is always stable; semi-implicit Euler
            # loses stability at 20 ms (rotational mode: hc = 7.1 > 2; K1's stiff 800 N/m mode: 2.8 > 2).
            assert rep.stable_at[period] == (discretisation == "exact" or period < 0.02)
        assert rep.symmetric and rep.min_eig_sym > 0
        expected_warnings = [] if discretisation == "exact" else [f"{name}: unstable at 20 ms"]
        assert [w.split(" with")[0] for w in rep.warnings] == expected_warnings
    # The table values the report quotes: K1 exact at 1 ms and euler at 20 ms.
    if discretisation == "exact":
        assert reports[0].spectral_radius[0.001] == pytest.approx(0.996705, abs=1e-6)
    else:
        assert reports[0].spectral_radius[0.02] == pytest.approx(7.8450, abs=1e-4)


def test_static_properties_of_report() -> None:
    rep = analyse_stiffness("K3", paper_set()["K3"], M, damping_ratio=ZETA)
    assert np.allclose(rep.compliance @ rep.K, np.eye(6), atol=1e-12)
    assert np.allclose(rep.fz_deflection[:3], [0.0, -1.375e-3, 2.625e-3], rtol=0, atol=1e-12)
    assert np.allclose(rep.eig_sym, [50, 50, 50, 250, 800, 800], rtol=1e-12)
    assert rep.min_eig_sym == pytest.approx(50.0, rel=1e-12)
    assert rep.condition == pytest.approx(800.0 / 50.0, rel=1e-12)


def test_singular_and_bad_inputs_raise() -> None:
    k = stiffness_from_blocks(K4_T, np.diag([50.0, 50.0, 0.0]))
    with pytest.raises(SingularStiffnessError, match="singular"):
        analyse_stiffness("bad", k, M, damping_ratio=ZETA)
    with pytest.raises(ValueError, match="exactly one"):
        analyse_stiffness("K4", paper_set()["K4"], M)


def test_k5_time_varying_analysis() -> None:
    kt = k5()
    for disc in ("exact", "euler"):
        rep = analyse_stiffness("K5", kt, M, damping_ratio=ZETA, discretisation=disc)
        assert rep.time_varying and not rep.symmetric
        assert rep.variation_period_s == pytest.approx(1.0)
        assert rep.monodromy_updates == {0.001: 1000, 0.002: 500, 0.005: 200, 0.02: 50}
        # Symmetric part peaks at t = 0.25 s: [[400, 100], [100, 5]] → (405 − √(395² + 200²))/2.
        assert rep.min_eig_sym == pytest.approx((405 - math.hypot(395, 200)) / 2, rel=1e-9)
        assert any("not symmetric" in w for w in rep.warnings)
        assert any("not positive definite" in w for w in rep.warnings)
        # The coupling K[rz, z] only feeds z into rz (nothing feeds back): the monodromy is block
        # triangular, so its radius is that of the constant diagonal subsystems over N updates.
        base_rep = analyse_stiffness("K5_0", np.array(kt.base), M, damping_ratio=ZETA, discretisation=disc)
        for period, n in rep.monodromy_updates.items():
            assert rep.spectral_radius[period] == pytest.approx(
                base_rep.spectral_radius[period] ** n, rel=1e-6
            )
        assert rep.stable_at == {0.001: True, 0.002: True, 0.005: True, 0.02: disc == "exact"}


def mathieu_stiffness() -> tuple[TimeVaryingStiffness, np.ndarray]:
    """x-axis k(t) = 250 + 100 sin(10π t) N/m: pumped at 2ω0, every frozen K(t) is stable."""
    base = stiffness_from_blocks(np.diag([250.0, 300.0, 300.0]), KR)
    kt = TimeVaryingStiffness(base, ((0, 0, 100.0, 10.0 * math.pi, 0.0),))
    return kt, damping_from_ratio(M, base, 0.02)


def test_monodromy_detects_parametric_resonance() -> None:
    kt, d = mathieu_stiffness()
    rep = analyse_stiffness("mathieu", kt, M, d=d, periods_s=(0.001, 0.005), discretisation="exact")
    assert rep.symmetric and rep.min_eig_sym == pytest.approx(50.0, rel=1e-12)
    # Frozen at any t the model is stable ...
    for t in np.linspace(0.0, 0.2, 41):
        phi, n = transition_matrix(M, d, kt.at(float(t)), 0.001, "exact")
        assert n == 1 and np.max(np.abs(np.linalg.eigvals(phi))) < 1.0
    # ... but pumped at twice its natural frequency it grows: Mathieu growth rate ≈ εω0/4 − ζω0
    # = 0.4·15.8/4 − 0.02·15.8 = 1.26 1/s, i.e. ρ ≈ exp(1.26·0.2) = 1.29 per 0.2 s period.
    assert rep.monodromy_updates == {0.001: 200, 0.005: 40}
    assert not rep.stable_at[0.001] and not rep.stable_at[0.005]
    assert rep.spectral_radius[0.001] == pytest.approx(math.exp(1.26 * 0.2), rel=0.05)


def test_report_to_json_dict_is_serialisable() -> None:
    rep = analyse_stiffness("K1", paper_set()["K1"], M, damping_ratio=ZETA, discretisation="euler")
    js = report_to_json_dict(rep)
    json.dumps(js)  # must not raise
    assert js["stable_at"] == {"1": True, "2": True, "5": True, "20": False}
    assert np.allclose(js["fz_deflection_mm"], [0.97227, -0.97227, 2.625], atol=1e-5)
    assert np.allclose(np.array(js["compliance"]) @ np.array(js["K"]), np.eye(6), atol=1e-12)
    assert set(js) >= {"name", "K", "compliance", "symmetric", "min_eig_sym", "condition", "warnings"}
    assert period_key_ms(0.0005) == "0.5" and period_key_ms(0.02) == "20"
