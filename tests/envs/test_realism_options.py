"""Sensor and contact realism options in the 1 kHz loop: noise, bias, low-pass, soft contact."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from stiffrl.config import load_task
from stiffrl.control.admittance import AdmittanceModel
from stiffrl.envs.episode import Episode, EpisodeOptions
from stiffrl.experiments.study import with_overrides

TASKS = Path(__file__).resolve().parents[2] / "tasks"
FREE_TICKS = 200  # 0.2 s of free flight: the tip starts 1.5 mm above the block at 5 mm/s


def _free_flight(overrides: dict) -> tuple[Episode, np.ndarray, dict[str, np.ndarray]]:
    task = with_overrides(load_task(TASKS / "peg-paper-kr50.yaml"), overrides)
    ep = Episode(task, record=True)
    ep.begin(EpisodeOptions(offset_m=(-3e-3, 3e-3), noise_seed=7))
    f0 = ep.wrench.copy()  # the reading the first admittance update samples
    ep.run(task.stiffness.action_names.index("K4"), ticks=FREE_TICKS)
    assert not ep.done and ep.trace is not None
    tr = ep.trace.arrays()
    assert not np.any(tr["contact_wrench"])  # no true contact yet (the noisy F/T may cross 0.5 N)
    ep.close()
    return ep, f0, tr


def test_noise_and_bias_reach_the_admittance_model_at_its_sampling_period() -> None:
    sigma, bias = 0.5, (1.0, 0.0, 0.0)
    ep, f0, tr = _free_flight(
        {"sensor.force_noise_N": sigma, "sensor.force_bias_N": bias, "admittance.period_ms": 5.0}
    )
    fx, fy = tr["wrench"][:, 0], tr["wrench"][:, 1]
    # free flight: the reading is the bias plus white noise of the set σ (the grasp's own wrench ≪ 0.1 N)
    assert fx.mean() == pytest.approx(1.0, abs=0.1)
    assert fy.mean() == pytest.approx(0.0, abs=0.1)
    assert fy.std() == pytest.approx(sigma, rel=0.15)
    assert abs(np.corrcoef(fy[:-1], fy[1:])[0, 1]) < 0.2  # white
    # the loop's admittance state is the model driven by that reading, sampled every 5 ticks (ZOH)
    model = AdmittanceModel(ep.task.admittance.mass_matrix, 5e-3)
    model.set_stiffness_ratio(ep.actions[3][1], ep.task.admittance.damping_ratio)
    expected = []
    for k in range(FREE_TICKS):
        if k % 5 == 0:
            model.update(f0 if k == 0 else tr["wrench"][k - 1])
        expected.append(model.x.copy())
    np.testing.assert_allclose(tr["x_adm"], np.array(expected), rtol=1e-9, atol=1e-12)
    assert tr["x_adm"][-1, 0] > 1e-4  # the 1 N bias pushes the reference +x (0.1 mm in 0.2 s)


def test_sensor_lowpass_cuts_the_noise_by_its_first_order_factor() -> None:
    sigma, cutoff = 0.5, 50.0
    _, _, tr = _free_flight({"sensor.force_noise_N": sigma, "sensor.lowpass_hz": cutoff})
    alpha = 1.0 - math.exp(-2.0 * math.pi * cutoff * 1e-3)
    factor = math.sqrt(alpha / (2.0 - alpha))  # std of a first-order filter of white noise: 0.395
    fy = tr["wrench"][20:, 1]  # past the filter's start-up (time constant 3.2 ms)
    assert fy.std() == pytest.approx(sigma * factor, rel=0.2)
    assert np.corrcoef(fy[:-1], fy[1:])[0, 1] == pytest.approx(1.0 - alpha, abs=0.1)


def test_contact_compliance_option_reaches_the_hole() -> None:
    task = with_overrides(
        load_task(TASKS / "peg-paper-kr50.yaml"),
        {"physics.contact_stiffness_N_per_m": 2e5, "physics.contact_damping_Ns_per_m": 300.0},
    )
    ep = Episode(task)
    ep.begin(EpisodeOptions(offset_m=(-3e-3, 3e-3)))
    info = p.getDynamicsInfo(ep.cell.fixture, -1, physicsClientId=ep.cell.client)
    assert (info[9], info[8]) == pytest.approx((2e5, 300.0))
    rigid = Episode(load_task(TASKS / "peg-paper-kr50.yaml"))
    rigid.begin(EpisodeOptions(offset_m=(-3e-3, 3e-3)))
    assert p.getDynamicsInfo(rigid.cell.fixture, -1, physicsClientId=rigid.cell.client)[9] == -1.0  # unset
    ep.close()
    rigid.close()


@pytest.mark.parametrize("signal", ["raw", "mean"])
def test_contact_time_with_a_noisy_sensor(signal: str) -> None:
    """0.3 N of F/T noise: judged sample by sample, 'contact' fires in free flight (|F| of three 0.3 N
    components crosses 0.5 N within milliseconds); judged on the 10 ms mean
    (termination.contact_signal: mean) it fires within a few ms of the first true contact."""
    task = with_overrides(
        load_task(TASKS / "peg-paper-kr50.yaml"),
        {"sensor.force_noise_N": 0.3, "termination.contact_signal": signal},
    )
    ep = Episode(task, record=True)
    ep.begin(EpisodeOptions(offset_m=(-3e-3, 3e-3), noise_seed=7))
    k4 = task.stiffness.action_names.index("K4")
    while not ep.done and ep.t < 0.6:  # K4: touch down at ≈0.3 s and rest on the block
        ep.run(k4)
    assert ep.trace is not None
    tr = ep.trace.arrays()
    touching = np.flatnonzero(np.any(tr["contact_wrench"], axis=1))
    true_contact = float(tr["t"][touching[0]])
    ep.close()
    assert 0.25 < true_contact < 0.4
    if signal == "raw":
        assert ep.summary.t_contact < 0.05  # a noise sample, long before the block
    else:
        assert true_contact <= ep.summary.t_contact <= true_contact + 0.015
