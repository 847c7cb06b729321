"""Discrete admittance model M ẍ_a + D ẋ_a + K x_a = F run at an update period T.

The period T is a whole multiple of the 1 ms controller period. Sampling is zero-order hold on
both sides: at each update the measured wrench F is sampled and held over T, and the output x_a
is held between updates. :meth:`AdmittanceModel.update` advances the state by one period T with
the sampled F held and returns x_a at the end of that period, which the controller then uses
until the next update (so the model adds up to one period of delay, as on the real robot).

Discretisations (``discretisation=``):

* ``"exact"`` — ZOH-exact: z_{k+1} = A_d z_k + B_d F_k, z = [x; ẋ], with A_d = exp(A_c T) and
  B_d from the augmented exponential (valid even for singular A_c). The (A_d, B_d) of a constant
  (K, D) is cached under the caller's ``key`` (the action index), so switching between actions
  costs nothing after the first use. A time-varying K is frozen at K(t_k) for update k and
  (A_d, B_d) is computed for that K (one 18×18 matrix exponential, ≈ 200 µs here). When the
  variation period is a whole number N ≤ 10 000 of update periods and t lies on the update grid
  (t = j·T), the pair for phase j mod N is cached, so after the first variation period an update
  costs the same as for a constant K (the reused matrices equal the recomputed ones to rounding).
* ``"euler"`` — semi-implicit (symplectic) Euler at step T: v ← v + T·M⁻¹(F − D v − K x);
  x ← x + T·v. This is what a naive real-time implementation does; it goes unstable at coarse T
  (with ζ = 2.5 and the paper's M, K at 20 ms).

The state (x, ẋ) stays continuous across stiffness switches: a switch changes the dynamics, not
where the end effector is — that is the method.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffrl.control.linalg import DISCRETISATIONS, Discretisation, admittance_transition
from stiffrl.control.stiffness import (
    StiffnessLike,
    TimeVaryingStiffness,
    damping_from_ratio,
    nominal_stiffness,
)
from stiffrl.control.timing import ticks_per

#: Largest number of cached phases of a periodic K(t) (10 000 × 1.7 kB ≈ 17 MB).
_MAX_PHASES = 10_000


class AdmittanceModel:
    """Six-axis discrete admittance model (see the module docstring for the discretisations).

    Args:
        m: Inertia M (6, 6), symmetric positive definite [kg, kg·m²].
        period_s: Update period T [s]; must be a whole multiple of ``base_period_s``.
        discretisation: ``"exact"`` (ZOH) or ``"euler"`` (semi-implicit Euler).
        base_period_s: Controller period [s] that T is counted in (default 1 ms).

    Call :meth:`set_stiffness` (or :meth:`set_stiffness_ratio`) before the first update.
    """

    def __init__(
        self,
        m: ArrayLike,
        period_s: float,
        discretisation: Discretisation = "exact",
        base_period_s: float = 1e-3,
    ) -> None:
        if discretisation not in DISCRETISATIONS:
            raise ValueError(f"discretisation must be one of {DISCRETISATIONS}, got {discretisation!r}")
        m_arr = np.asarray(m, dtype=np.float64)
        if m_arr.shape != (6, 6):
            raise ValueError(f"M must be (6, 6), got shape {m_arr.shape}")
        self.ticks_per_update: int = ticks_per(period_s, base_period_s)
        self.period_s: float = float(period_s)
        self.discretisation: Discretisation = discretisation
        self._m = m_arr.copy()
        self._m_inv = np.linalg.inv(m_arr)
        self._z = np.zeros(12)
        self._az = np.zeros(12)
        self._bf = np.zeros(12)
        self._x_view = self._z[:6]
        self._x_view.flags.writeable = False
        self._v_view = self._z[6:]
        self._v_view.flags.writeable = False
        self._k_t = np.empty((6, 6))
        self._cache: dict[Any, tuple[NDArray[np.float64], NDArray[np.float64], NDArray, NDArray]] = {}
        self._damping_cache: dict[Any, tuple[NDArray[np.float64], float, NDArray[np.float64]]] = {}
        self._a: NDArray[np.float64] | None = None
        self._b: NDArray[np.float64] | None = None
        self._k_tv: TimeVaryingStiffness | None = None
        self._tv_cache: dict[Any, tuple[TimeVaryingStiffness, NDArray[np.float64], dict]] = {}
        self._tv_phases: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None
        self._tv_phase_count = 1
        self._d: NDArray[np.float64] | None = None
        self._tick = 0

    # ---------------------------------------------------------------- stiffness selection
    def set_stiffness(self, k: StiffnessLike, d: ArrayLike, key: Any = None) -> None:
        """Select the stiffness and damping used from the next update on; the state is kept.

        Args:
            k: Constant stiffness (6, 6) or a :class:`TimeVaryingStiffness`.
            d: Damping (6, 6) [N·s/m, N·m·s/rad].
            key: Hashable cache key (e.g. the action index) for the discrete matrices of a constant
                K, or the per-phase matrices of a periodic K(t). The same key must always come
                with the same (K, D); a mismatch raises ValueError rather than silently using
                stale matrices. None disables caching across selections.
        """
        d_arr = np.asarray(d, dtype=np.float64)
        if d_arr.shape != (6, 6):
            raise ValueError(f"D must be (6, 6), got shape {d_arr.shape}")
        self._d = d_arr.copy()
        if isinstance(k, TimeVaryingStiffness) and k.is_time_varying:
            self._k_tv = k
            self._a = self._b = None
            self._tv_phases = self._phase_cache(k, d_arr, key)
            return
        k_arr = nominal_stiffness(k)
        self._k_tv = None
        if key is not None and key in self._cache:
            a, b, k_cached, d_cached = self._cache[key]
            if not (np.array_equal(k_cached, k_arr) and np.array_equal(d_cached, d_arr)):
                raise ValueError(f"cache key {key!r} was used before with a different (K, D)")
        else:
            a, b = admittance_transition(self._m_inv, d_arr, k_arr, self.period_s, self.discretisation)
            if key is not None:
                self._cache[key] = (a, b, k_arr.copy(), d_arr.copy())
        self._a, self._b = a, b

    def _phase_cache(
        self, k: TimeVaryingStiffness, d: NDArray[np.float64], key: Any
    ) -> dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] | None:
        """Per-phase (A, B) store for a periodic K(t), or None when the period is not on the grid."""
        period = k.period_s
        assert period is not None
        try:
            n_phases = ticks_per(period, self.period_s)
        except ValueError:
            return None
        if n_phases > _MAX_PHASES:
            return None
        self._tv_phase_count = n_phases
        if key is None:
            return {}
        cached = self._tv_cache.get(key)
        if cached is not None:
            k_cached, d_cached, phases = cached
            same_k = k_cached is k or (np.array_equal(k_cached.base, k.base) and k_cached.terms == k.terms)
            if not (same_k and np.array_equal(d_cached, d)):
                raise ValueError(f"cache key {key!r} was used before with a different (K(t), D)")
            return phases
        phases = {}
        self._tv_cache[key] = (k, d.copy(), phases)
        return phases

    def set_stiffness_ratio(self, k: StiffnessLike, zeta: float, key: Any = None) -> None:
        """Select K with D = :func:`damping_from_ratio` (M, K, ζ), cached per key.

        For a time-varying K the damping is designed from K0 (the time average) and held.

        Args:
            k: Constant stiffness (6, 6) or a :class:`TimeVaryingStiffness`.
            zeta: Damping ratio ζ.
            key: Cache key, as for :meth:`set_stiffness`.
        """
        k_nom = nominal_stiffness(k)
        cached = self._damping_cache.get(key) if key is not None else None
        if cached is not None and np.array_equal(cached[0], k_nom) and cached[1] == zeta:
            d = cached[2]
        else:
            d = damping_from_ratio(self._m, k_nom, zeta)
            if key is not None:
                if cached is not None:
                    raise ValueError(f"cache key {key!r} was used before with a different (K, ζ)")
                self._damping_cache[key] = (k_nom.copy(), float(zeta), d)
        self.set_stiffness(k, d, key)

    # ---------------------------------------------------------------- running
    def update(self, f: ArrayLike, t: float | None = None) -> NDArray[np.float64]:
        """Advance one update period with the wrench F held.

        Args:
            f: Sampled wrench (6,) [N, N·m], float64.
            t: Time of this update [s]; required for a time-varying K (K is frozen at K(t)).

        Returns:
            x_a at the end of the period (6,) [m, rad]: a read-only view of the model's state,
            overwritten by the next update (copy it to keep it).
        """
        if self._k_tv is not None:
            if t is None:
                raise ValueError("a time-varying stiffness needs the update time t")
            assert self._d is not None
            phases = self._tv_phases
            phase = -1
            if phases is not None:
                steps = t / self.period_s
                j = round(steps)
                if abs(steps - j) <= 1e-6:
                    phase = j % self._tv_phase_count
            pair = phases.get(phase) if phases is not None and phase >= 0 else None
            if pair is None:
                k_t = self._k_tv.at(t, out=self._k_t)
                pair = admittance_transition(self._m_inv, self._d, k_t, self.period_s, self.discretisation)
                if phases is not None and phase >= 0:
                    phases[phase] = pair
            a, b = pair
        else:
            if self._a is None or self._b is None:
                raise RuntimeError("call set_stiffness() before update()")
            a, b = self._a, self._b
        np.dot(a, self._z, out=self._az)
        np.dot(b, f, out=self._bf)
        np.add(self._az, self._bf, out=self._z)
        return self._x_view

    def tick(self, f: ArrayLike, t: float | None = None) -> NDArray[np.float64]:
        """Call at every controller tick: updates on every ``ticks_per_update``-th call, else holds.

        The first call after construction or :meth:`reset` updates. Returns as :meth:`update`.
        """
        if self._tick == 0:
            self.update(f, t)
        self._tick = (self._tick + 1) % self.ticks_per_update
        return self._x_view

    def reset(self, x0: ArrayLike | None = None, v0: ArrayLike | None = None) -> None:
        """Set the state (default zero) and restart the tick counter; the stiffness and cache stay."""
        self._z[:6] = 0.0 if x0 is None else np.asarray(x0, dtype=np.float64)
        self._z[6:] = 0.0 if v0 is None else np.asarray(v0, dtype=np.float64)
        self._tick = 0

    @property
    def x(self) -> NDArray[np.float64]:
        """Admittance displacement x_a (6,) [m, rad]; read-only view."""
        return self._x_view

    @property
    def v(self) -> NDArray[np.float64]:
        """Admittance velocity ẋ_a (6,) [m/s, rad/s]; read-only view."""
        return self._v_view

    @property
    def transition(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A, B) of the current constant stiffness (for tests and analysis)."""
        if self._a is None or self._b is None:
            raise RuntimeError("no constant stiffness selected")
        return self._a, self._b

    @property
    def cache_size(self) -> int:
        """Number of cached (A, B) pairs."""
        return len(self._cache)
