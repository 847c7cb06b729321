"""The wrist force/torque sensor between flange and gripper (pure numpy, no simulator calls).

The raw signal is the grasp's spring-damper wrench on the part (what the sensor transmits). The
reading is the estimate of the wrench the *environment* exerts on the part, at the part's tip, in the
world frame (DESIGN §4; a supporting surface gives +f_z):

    W_env ≈ −(W_grasp − W_tare), moment moved from the grasp point P to the tip: τ_tip = τ_P + (P − tip) × f

The tare (mean raw wrench over the last ``tare_s`` of settling) removes the part's weight. Optional
Gaussian noise, a constant bias and a first-order low-pass model a real sensor; all come from the task.
"""

from __future__ import annotations

import math

import numpy as np

from stiffrl.kernels import KERNELS


class WristSensor:
    """Tared, optionally noisy and filtered F/T reading at the tip, SI, world frame.

    :param dt: sample period (s).
    :param force_noise: standard deviation of the force noise per axis (N).
    :param torque_noise: standard deviation of the torque noise per axis (Nm).
    :param bias: constant offset added to the reading (6,) (N, Nm).
    :param lowpass_hz: first-order low-pass cutoff (Hz), or None for none.
    :param rng: random generator for the noise (the episode's, for reproducibility).
    """

    def __init__(
        self,
        dt: float,
        force_noise: float = 0.0,
        torque_noise: float = 0.0,
        bias: np.ndarray | None = None,
        lowpass_hz: float | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.dt = dt
        self.sigma = np.array([force_noise] * 3 + [torque_noise] * 3)
        self.noisy = bool(np.any(self.sigma > 0))
        self.bias = np.zeros(6) if bias is None else np.asarray(bias, dtype=float)
        self.alpha = None if lowpass_hz is None else 1.0 - math.exp(-2.0 * math.pi * lowpass_hz * dt)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.tare_value = np.zeros(6)
        self._tare_sum = np.zeros(6)
        self._tare_n = 0
        self.reading = np.zeros(6)
        self._filtered: np.ndarray | None = None

    def accumulate_tare(self, raw_grasp_wrench: np.ndarray) -> None:
        """Add one raw sample to the tare average (during settling)."""
        self._tare_sum += raw_grasp_wrench
        self._tare_n += 1

    def finish_tare(self) -> None:
        """Fix the tare to the mean of the accumulated samples."""
        if self._tare_n:
            self.tare_value = self._tare_sum / self._tare_n

    def read(self, raw_grasp_wrench: np.ndarray, grasp_point: np.ndarray, tip: np.ndarray) -> np.ndarray:
        """The reading for one sample (6,), at ``tip``; returns an array the sensor owns.

        Args:
            raw_grasp_wrench: the grasp's wrench on the part (force N, torque Nm about ``grasp_point``).
            grasp_point: the point the raw wrench is about (m, world).
            tip: where the reading is expressed (m, world).
        """
        w = self.reading
        if KERNELS is not None:
            KERNELS.sensor(self.tare_value, raw_grasp_wrench, self.bias, grasp_point, tip, w)
        else:
            self._read_py(raw_grasp_wrench, grasp_point, tip)
        if self.noisy:
            w += self.sigma * self.rng.standard_normal(6)
        if self.alpha is not None:
            if self._filtered is None:
                self._filtered = w.copy()
            else:
                self._filtered += self.alpha * (w - self._filtered)
            w[:] = self._filtered
        return w

    def _read_py(self, raw_grasp_wrench: np.ndarray, grasp_point: np.ndarray, tip: np.ndarray) -> None:
        """The noise-free reading into :attr:`reading` (the C kernel ``sensor``'s specification)."""
        w = self.reading
        # plain floats (the 1 kHz loop): the same IEEE operations as the array expressions
        # f = tare[:3] − raw[:3], τ = tare[3:] − raw[3:] + d × f, then + bias
        a0, a1, a2, a3, a4, a5 = self.tare_value.tolist()
        r0, r1, r2, r3, r4, r5 = raw_grasp_wrench.tolist()
        b0, b1, b2, b3, b4, b5 = self.bias.tolist()
        gx, gy, gz = grasp_point.tolist()
        px, py, pz = tip.tolist()
        f0, f1, f2 = a0 - r0, a1 - r1, a2 - r2
        dx, dy, dz = gx - px, gy - py, gz - pz
        w[:] = (
            f0 + b0,
            f1 + b1,
            f2 + b2,
            (a3 - r3) + dy * f2 - dz * f1 + b3,
            (a4 - r4) + dz * f0 - dx * f2 + b4,
            (a5 - r5) + dx * f1 - dy * f0 + b5,
        )
