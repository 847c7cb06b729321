"""Design and analysis of the 6×6 admittance stiffness matrices the agent chooses between.

Conventions: the wrench/displacement order is (x, y, z, rx, ry, rz); translations in metres,
rotations in radians, forces in newtons, moments in newton-metres. Stiffness therefore has units
N/m (translational block), N·m/rad (rotational block) and N/rad or N·m/m (coupling blocks).

Design (Oikawa et al. 2020, Sec. III-C): the admittance model settles at x_a = K⁻¹F, so choosing
for each wrench axis j the deformation Δx_j wanted under an expected force f_j fixes the j-th
compliance column k_inv_j = Δx_j / f_j, and K = [k_inv_x … k_inv_rz]⁻¹. A rotation R maps the
design to another direction: K' = T K Tᵀ with T = blockdiag(R, R).

Analysis: besides the static properties (compliance, symmetry, definiteness) the verdict that
matters is the stability of the *discrete* admittance model at the update period, because a model
that is stable in continuous time may not be stable as implemented (semi-implicit Euler at 20 ms).
A time-varying K (gear task K5) is a periodic discrete system; its stability test is the spectral
radius of the monodromy matrix, not of any frozen K(t).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stiffrl.control.linalg import (
    DISCRETISATIONS,
    Discretisation,
    admittance_transition,
    spectral_radius,
    sqrtm_spd,
)

if TYPE_CHECKING:
    from stiffrl.config import StiffnessSet

AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
AXIS_INDEX: dict[str, int] = {name: i for i, name in enumerate(AXES)}

#: Reciprocal-condition threshold below which a stiffness (or compliance) counts as singular.
_SINGULAR_RCOND = 1e-12
#: Relative tolerance for "K is symmetric".
_SYMMETRY_RTOL = 1e-9
#: Samples over one period of variation for the time-varying definiteness check.
_TV_EIG_SAMPLES = 256


class SingularStiffnessError(ValueError):
    """A stiffness matrix has no inverse, so the static deflection K⁻¹F is undefined."""


# --------------------------------------------------------------------------------------------
# rotations and construction


def rot_x(angle_rad: float) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) about the x axis by ``angle_rad`` [rad] (right-handed)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) about the y axis by ``angle_rad`` [rad] (right-handed)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) about the z axis by ``angle_rad`` [rad] (right-handed)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _check_rotation(r3: ArrayLike) -> NDArray[np.float64]:
    r = np.asarray(r3, dtype=np.float64)
    if r.shape != (3, 3):
        raise ValueError(f"rotation must be a (3, 3) matrix, got shape {r.shape}")
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-9) or not math.isclose(
        float(np.linalg.det(r)), 1.0, abs_tol=1e-9
    ):
        raise ValueError("rotation must be orthonormal with determinant +1 (a proper rotation)")
    return r


def _as_6x6(k6: ArrayLike, label: str = "K") -> NDArray[np.float64]:
    k = np.asarray(k6, dtype=np.float64)
    if k.shape != (6, 6):
        raise ValueError(f"{label} must be a (6, 6) matrix, got shape {k.shape}")
    if not np.all(np.isfinite(k)):
        raise ValueError(f"{label} must be finite (got inf or nan)")
    return k


def rotate_stiffness(k6: ArrayLike, r3: ArrayLike) -> NDArray[np.float64]:
    """Express a stiffness designed in a rotated frame in the base frame.

    K' = T K Tᵀ with T = blockdiag(R, R): a deformation Δx' = R Δx under a force f' = R f, so
    K' = R K Rᵀ blockwise (both translations and rotations turn with R).

    Args:
        k6: Stiffness (6, 6).
        r3: Proper rotation matrix (3, 3).

    Returns:
        The rotated stiffness (6, 6), a new array.
    """
    k = _as_6x6(k6)
    r = _check_rotation(r3)
    t = np.zeros((6, 6))
    t[:3, :3] = r
    t[3:, 3:] = r
    return t @ k @ t.T


def stiffness_from_blocks(
    trans3x3: ArrayLike,
    rot3x3: ArrayLike,
    coupling: ArrayLike | None = None,
    coupling_lower: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Assemble K = [[K_t, C], [C_l, K_r]].

    Args:
        trans3x3: Translational block K_t [N/m].
        rot3x3: Rotational block K_r [N·m/rad].
        coupling: Upper-right block C = ∂f/∂θ [N/rad]; None means zero.
        coupling_lower: Lower-left block C_l = ∂τ/∂p [N·m/m]; None means Cᵀ (a symmetric K).

    Returns:
        Stiffness (6, 6).
    """
    k = np.zeros((6, 6))
    blocks = {"trans3x3": trans3x3, "rot3x3": rot3x3, "coupling": coupling, "coupling_lower": coupling_lower}
    arrays = {}
    for label, block in blocks.items():
        if block is None:
            continue
        arr = np.asarray(block, dtype=np.float64)
        if arr.shape != (3, 3):
            raise ValueError(f"{label} must be (3, 3), got shape {arr.shape}")
        arrays[label] = arr
    k[:3, :3] = arrays["trans3x3"]
    k[3:, 3:] = arrays["rot3x3"]
    if "coupling" in arrays:
        k[:3, 3:] = arrays["coupling"]
        k[3:, :3] = arrays["coupling"].T
    if "coupling_lower" in arrays:
        k[3:, :3] = arrays["coupling_lower"]
    return k


def design_stiffness(
    deformations: ArrayLike, forces: ArrayLike, rotation: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Stiffness from desired deformations under expected wrenches (Oikawa et al. 2020, Sec. III-C).

    Args:
        deformations: (6, 6); column j is the deformation Δx_j [m for rows 0–2, rad for rows 3–5]
            wanted when the wrench f_j acts on axis j alone.
        forces: (6,) expected wrench magnitudes f_j [N for axes 0–2, N·m for axes 3–5].
        rotation: Optional proper rotation (3, 3); the designed K is returned as T K Tᵀ.

    Returns:
        K = [Δx_0/f_0 … Δx_5/f_5]⁻¹ (optionally rotated), shape (6, 6).

    Raises:
        ValueError: If a force is zero (the compliance column Δx_j/f_j is undefined) or the
            deformation columns are linearly dependent (the compliance has no inverse).
    """
    dx = _as_6x6(deformations, "deformations")
    f = np.asarray(forces, dtype=np.float64)
    if f.shape != (6,):
        raise ValueError(f"forces must have shape (6,), got {f.shape}")
    zero = [AXES[j] for j in range(6) if f[j] == 0.0 or not math.isfinite(f[j])]
    if zero:
        raise ValueError(
            f"expected force on axis {', '.join(zero)} is zero or not finite: the compliance "
            "column Δx_j / f_j is undefined; give a non-zero expected force for every axis"
        )
    compliance = dx / f[np.newaxis, :]
    rcond = 1.0 / np.linalg.cond(compliance)
    if not rcond > _SINGULAR_RCOND:
        raise ValueError(
            f"the compliance [Δx_j / f_j] is singular (reciprocal condition {rcond:.3g}): the desired "
            "deformations are linearly dependent, so no stiffness produces them; make every "
            "axis's deformation independent of the others (e.g. give each axis a non-zero own entry)"
        )
    k = np.linalg.inv(compliance)
    if rotation is not None:
        k = rotate_stiffness(k, rotation)
    return k


# --------------------------------------------------------------------------------------------
# time-varying stiffness


class StiffnessTerm(NamedTuple):
    """One time-varying entry: K[row, col] += amplitude·sin(omega_rad_s·t + phase_rad)."""

    row: int
    col: int
    amplitude: float
    omega_rad_s: float
    phase_rad: float = 0.0


@dataclass(frozen=True, eq=False)
class TimeVaryingStiffness:
    """K(t) = K0 + Σ a·sin(ω t + φ)·E_rc (E_rc: the unit matrix with a 1 at (row, col)).

    Attributes:
        base: K0 (6, 6) [SI stiffness units]; stored as a read-only copy.
        terms: Tuple of :class:`StiffnessTerm` (plain 5-tuples are accepted and converted).
    """

    base: NDArray[np.float64]
    terms: tuple[StiffnessTerm, ...] = field(default=())

    def __post_init__(self) -> None:
        base = _as_6x6(self.base, "base").copy()
        base.flags.writeable = False
        object.__setattr__(self, "base", base)
        terms = tuple(StiffnessTerm(*t) for t in self.terms)
        for term in terms:
            if not (0 <= term.row < 6 and 0 <= term.col < 6):
                raise ValueError(f"term indices must be in 0..5, got ({term.row}, {term.col})")
            if not all(math.isfinite(v) for v in (term.amplitude, term.omega_rad_s, term.phase_rad)):
                raise ValueError(f"term {term} has a non-finite value")
        object.__setattr__(self, "terms", terms)

    @property
    def _varying_terms(self) -> tuple[StiffnessTerm, ...]:
        return tuple(t for t in self.terms if t.amplitude != 0.0 and t.omega_rad_s != 0.0)

    @property
    def is_time_varying(self) -> bool:
        """True if any term has a non-zero amplitude and frequency."""
        return bool(self._varying_terms)

    @property
    def period_s(self) -> float | None:
        """Common period of the variation [s].

        The least common multiple of the term periods 2π/|ω| when their ratios are rational with
        denominators ≤ 1000 (to 1e-9 relative); otherwise the longest term period (the
        variation is then only quasi-periodic). None for a constant K.
        """
        periods = sorted({2.0 * math.pi / abs(t.omega_rad_s) for t in self._varying_terms})
        if not periods:
            return None
        ref = periods[-1]
        fracs = []
        for p in periods:
            frac = Fraction(p / ref).limit_denominator(1000)
            if abs(float(frac) - p / ref) > 1e-9 * (p / ref):
                return ref
            fracs.append(frac)
        num = 1
        den = 0
        for frac in fracs:
            num = num * frac.numerator // math.gcd(num, frac.numerator)
            den = math.gcd(den, frac.denominator)
        return ref * num / den

    def at(self, t: float, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """K(t).

        Args:
            t: Time [s].
            out: Optional preallocated (6, 6) float64 array; when given nothing is allocated
                (the hot path calls this at 1 kHz).

        Returns:
            ``out`` (or a new array) holding K(t).
        """
        if out is None:
            out = np.empty((6, 6))
        np.copyto(out, self.base)
        for row, col, amp, omega, phase in self.terms:
            # math.sin on floats: no temporaries, cheaper than a vectorised sin for a few terms.
            out[row, col] += amp * math.sin(omega * t + phase)
        return out


StiffnessLike = NDArray[np.float64] | TimeVaryingStiffness


def nominal_stiffness(k: ArrayLike | TimeVaryingStiffness) -> NDArray[np.float64]:
    """The constant matrix a damping is designed from: K itself, or K0 (the time average) of K(t)."""
    if isinstance(k, TimeVaryingStiffness):
        return np.array(k.base)
    return _as_6x6(k)


# --------------------------------------------------------------------------------------------
# damping


def damping_from_ratio(m: ArrayLike, k: ArrayLike, zeta: float) -> NDArray[np.float64]:
    """Damping that gives every mode of M ẍ + D ẋ + K x = 0 the damping ratio ζ.

    D = 2ζ·M^{1/2} (M^{-1/2} K_s M^{-1/2})^{1/2} M^{1/2}, the matrix generalisation of 2ζ√(m k):
    in the coordinates y = M^{1/2} x the system is ÿ + 2ζ S^{1/2} ẏ + S y = 0 with
    S = M^{-1/2} K_s M^{-1/2}, so each eigenmode of S (natural frequency ω_i) gets
    s² + 2ζω_i s + ω_i² = 0. For diagonal M and K this is D = diag(2ζ√(m_i k_i)).

    Args:
        m: Inertia M (n, n), symmetric positive definite [kg, kg·m²].
        k: Stiffness (n, n); a non-symmetric K contributes its symmetric part K_s = (K + Kᵀ)/2.
        zeta: Damping ratio ζ ≥ 0 (dimensionless).

    Returns:
        D (n, n), symmetric positive semi-definite [N·s/m, N·m·s/rad].

    Raises:
        ValueError: If ζ < 0, M is not positive definite, or K_s is indefinite.
    """
    if not (math.isfinite(zeta) and zeta >= 0.0):
        raise ValueError(f"damping ratio must be finite and ≥ 0, got {zeta!r}")
    m = np.asarray(m, dtype=np.float64)
    k = np.asarray(k, dtype=np.float64)
    if m.shape != k.shape or m.ndim != 2 or m.shape[0] != m.shape[1]:
        raise ValueError(f"M and K must be square and of the same shape, got {m.shape} and {k.shape}")
    if float(np.min(np.linalg.eigvalsh(0.5 * (m + m.T)))) <= 0.0:
        raise ValueError("inertia M must be symmetric positive definite")
    m_half = sqrtm_spd(m, name="M")
    m_inv_half = np.linalg.inv(m_half)
    s = m_inv_half @ (0.5 * (k + k.T)) @ m_inv_half
    d = 2.0 * zeta * (m_half @ sqrtm_spd(s, name="the mass-normalised symmetric stiffness") @ m_half)
    return 0.5 * (d + d.T)


# --------------------------------------------------------------------------------------------
# analysis


@dataclass(frozen=True, eq=False)
class StiffnessReport:
    """Static and discrete-stability properties of one stiffness action.

    Attributes:
        name: Label of the action.
        K: Stiffness (6, 6) (for a time-varying K: K at t = 0).
        compliance: K⁻¹ (6, 6) [m/N, rad/(N·m), …].
        fz_deflection: K⁻¹·(0, 0, 1 N, 0, 0, 0): entries 0–2 [m], 3–5 [rad].
        symmetric: K (for all t) equals Kᵀ to relative 1e-9.
        min_eig_sym: Smallest eigenvalue of (K + Kᵀ)/2 (time-varying: minimum over samples of one
            period) [N/m or N·m/rad, mixed].
        eig_sym: Eigenvalues of (K + Kᵀ)/2 at t = 0, ascending.
        condition: 2-norm condition number of K (t = 0).
        damping: The D used for the stability verdicts (6, 6).
        discretisation: ``"exact"`` or ``"euler"``.
        time_varying: Whether K varies in time.
        variation_period_s: The common period of K(t) [s], or None.
        stable_at: {update period [s]: spectral radius < 1}.
        spectral_radius: {update period [s]: ρ}; for a time-varying K, ρ of the monodromy over one
            variation period (not per update).
        monodromy_updates: {update period [s]: number of updates in the monodromy} (time-varying).
        warnings: Human-readable warnings (non-symmetric, indefinite, unstable at a period).
    """

    name: str
    K: NDArray[np.float64]
    compliance: NDArray[np.float64]
    fz_deflection: NDArray[np.float64]
    symmetric: bool
    min_eig_sym: float
    eig_sym: NDArray[np.float64]
    condition: float
    damping: NDArray[np.float64]
    discretisation: str
    time_varying: bool
    variation_period_s: float | None
    stable_at: dict[float, bool]
    spectral_radius: dict[float, float]
    monodromy_updates: dict[float, int]
    warnings: tuple[str, ...]


def _is_symmetric(k: NDArray[np.float64]) -> bool:
    scale = max(float(np.max(np.abs(k))), np.finfo(float).tiny)
    return float(np.max(np.abs(k - k.T))) <= _SYMMETRY_RTOL * scale


def _resolve_damping(
    m: NDArray[np.float64], k: StiffnessLike, d: ArrayLike | None, zeta: float | None
) -> NDArray[np.float64]:
    if (d is None) == (zeta is None):
        raise ValueError("give exactly one of D (damping matrix) and damping_ratio")
    if d is not None:
        return _as_6x6(d, "D")
    return damping_from_ratio(m, nominal_stiffness(k), float(zeta))  # type: ignore[arg-type]


def transition_matrix(
    m: ArrayLike,
    d: ArrayLike,
    k: StiffnessLike,
    period_s: float,
    discretisation: Discretisation = "exact",
) -> tuple[NDArray[np.float64], int]:
    """Homogeneous transition of the discrete admittance model, per update or per variation period.

    For a constant K: A with z_{k+1} = A z_k (z = [x; ẋ]). For a time-varying K: the monodromy
    Φ = A(t_{N-1}) ⋯ A(t_1) A(t_0), t_i = i·T, over N updates of one variation period, with K
    frozen at K(t_i) during update i (what :class:`~stiffrl.control.admittance.AdmittanceModel`
    does). When the period is not a whole number of updates N is the nearest whole number
    (at least 1), so Φ is the transition over N·T, which differs slightly from the period.

    Args:
        m: Inertia (6, 6).
        d: Damping (6, 6).
        k: Constant (6, 6) stiffness or :class:`TimeVaryingStiffness`.
        period_s: Update period T [s].
        discretisation: ``"exact"`` or ``"euler"``.

    Returns:
        (Φ, N): the transition (12, 12) and the number of updates it spans.
    """
    if discretisation not in DISCRETISATIONS:
        raise ValueError(f"discretisation must be one of {DISCRETISATIONS}, got {discretisation!r}")
    if not (math.isfinite(period_s) and period_s > 0.0):
        raise ValueError(f"update period must be positive, got {period_s!r}")
    m_inv = np.linalg.inv(np.asarray(m, dtype=np.float64))
    d = np.asarray(d, dtype=np.float64)
    if isinstance(k, TimeVaryingStiffness) and k.is_time_varying:
        var_period = k.period_s
        assert var_period is not None  # is_time_varying guarantees a period
        n_updates = max(1, round(var_period / period_s))
        phi = np.eye(12)
        k_t = np.empty((6, 6))
        for i in range(n_updates):
            a, _ = admittance_transition(m_inv, d, k.at(i * period_s, out=k_t), period_s, discretisation)
            phi = a @ phi
        return phi, n_updates
    a, _ = admittance_transition(m_inv, d, nominal_stiffness(k), period_s, discretisation)
    return a, 1


def analyse_stiffness(
    name: str,
    k: StiffnessLike,
    m: ArrayLike,
    d: ArrayLike | None = None,
    damping_ratio: float | None = None,
    periods_s: Sequence[float] = (0.001, 0.002, 0.005, 0.02),
    discretisation: Discretisation = "exact",
) -> StiffnessReport:
    """Analyse one stiffness action.

    Args:
        name: Label for the report.
        k: Constant (6, 6) stiffness or :class:`TimeVaryingStiffness`.
        m: Admittance inertia M (6, 6) [kg, kg·m²].
        d: Damping D (6, 6), or None to derive it from ``damping_ratio`` with
            :func:`damping_from_ratio` (from K0 for a time-varying K).
        damping_ratio: ζ, used when ``d`` is None.
        periods_s: Admittance update periods T [s] to test.
        discretisation: ``"exact"`` (ZOH) or ``"euler"`` (semi-implicit Euler).

    Returns:
        A :class:`StiffnessReport`. Stability at T: spectral radius of the discrete transition
        (monodromy over one variation period for a time-varying K, see :func:`transition_matrix`)
        below 1.

    Raises:
        SingularStiffnessError: If K (at t = 0) is singular.
        ValueError: On bad shapes, both or neither of D and ζ, or an unknown discretisation.
    """
    m = _as_6x6(m, "M")
    time_varying = isinstance(k, TimeVaryingStiffness) and k.is_time_varying
    k0 = k.at(0.0) if isinstance(k, TimeVaryingStiffness) else _as_6x6(k).copy()
    condition = float(np.linalg.cond(k0))
    if not (math.isfinite(condition) and 1.0 / condition > _SINGULAR_RCOND):
        raise SingularStiffnessError(
            f"stiffness {name!r} is singular (condition number {condition:.3g}): it has no static "
            "deflection K⁻¹F and the admittance model drifts freely along its null space"
        )
    damping = _resolve_damping(m, k, d, damping_ratio)
    compliance = np.linalg.inv(k0)
    fz_deflection = compliance @ np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    eig_sym = np.linalg.eigvalsh(0.5 * (k0 + k0.T))

    symmetric = _is_symmetric(k0)
    min_eig_sym = float(eig_sym[0])
    var_period = k.period_s if isinstance(k, TimeVaryingStiffness) else None
    if time_varying:
        assert isinstance(k, TimeVaryingStiffness) and var_period is not None
        k_t = np.empty((6, 6))
        for i in range(_TV_EIG_SAMPLES):
            k.at(var_period * i / _TV_EIG_SAMPLES, out=k_t)
            symmetric = symmetric and _is_symmetric(k_t)
            min_eig_sym = min(min_eig_sym, float(np.linalg.eigvalsh(0.5 * (k_t + k_t.T))[0]))

    stable_at: dict[float, bool] = {}
    radius: dict[float, float] = {}
    updates: dict[float, int] = {}
    warnings: list[str] = []
    if not symmetric:
        warnings.append(f"{name}: K is not symmetric (a non-conservative, circulatory stiffness)")
    if min_eig_sym <= 0.0:
        warnings.append(
            f"{name}: symmetric part of K is not positive definite (min eigenvalue {min_eig_sym:.4g})"
        )
    for period in periods_s:
        phi, n_updates = transition_matrix(m, damping, k, float(period), discretisation)
        rho = spectral_radius(phi)
        radius[float(period)] = rho
        stable_at[float(period)] = rho < 1.0
        if time_varying:
            updates[float(period)] = n_updates
        if rho >= 1.0:
            warnings.append(
                f"{name}: unstable at {period * 1e3:g} ms with {discretisation!r} (spectral radius {rho:.4g})"
            )
    return StiffnessReport(
        name=name,
        K=k0,
        compliance=compliance,
        fz_deflection=fz_deflection,
        symmetric=symmetric,
        min_eig_sym=min_eig_sym,
        eig_sym=eig_sym,
        condition=condition,
        damping=damping,
        discretisation=discretisation,
        time_varying=time_varying,
        variation_period_s=var_period,
        stable_at=stable_at,
        spectral_radius=radius,
        monodromy_updates=updates,
        warnings=tuple(warnings),
    )


def analyse_action_set(
    named_matrices: Mapping[str, StiffnessLike],
    m: ArrayLike,
    d: ArrayLike | None = None,
    damping_ratio: float | None = None,
    periods_s: Sequence[float] = (0.001, 0.002, 0.005, 0.02),
    discretisation: Discretisation = "exact",
) -> list[StiffnessReport]:
    """:func:`analyse_stiffness` for every action, in the mapping's order.

    With ``d`` given, the same D is used for every action; with ``damping_ratio``, each action gets
    its own D from :func:`damping_from_ratio` (as the controller recomputes D when K changes).
    """
    return [
        analyse_stiffness(name, k, m, d, damping_ratio, periods_s, discretisation)
        for name, k in named_matrices.items()
    ]


def period_key_ms(period_s: float) -> str:
    """JSON key for a period: milliseconds, as an integer string when whole ("1", "20", "0.5")."""
    ms = period_s * 1e3
    if abs(ms - round(ms)) <= 1e-9 * max(1.0, abs(ms)):
        return str(round(ms))
    return f"{ms:g}"


def _lists(a: Iterable[Iterable[float]]) -> list[list[float]]:
    return [[float(v) for v in row] for row in a]


def report_to_json_dict(report: StiffnessReport) -> dict[str, object]:
    """A JSON-serialisable view of a report (SI units unless the key names a unit).

    Keys: name, K (6×6), compliance (6×6, SI), symmetric, min_eig_sym, stable_at and
    spectral_radius (keyed by period in ms, see :func:`period_key_ms`), fz_deflection_mm
    (x, y, z in mm), fz_rotation_rad (rx, ry, rz), condition, time_varying, variation_period_s,
    discretisation, warnings.
    """
    return {
        "name": report.name,
        "K": _lists(report.K),
        "compliance": _lists(report.compliance),
        "symmetric": bool(report.symmetric),
        "min_eig_sym": float(report.min_eig_sym),
        "stable_at": {period_key_ms(p): bool(v) for p, v in report.stable_at.items()},
        "spectral_radius": {period_key_ms(p): float(v) for p, v in report.spectral_radius.items()},
        "fz_deflection_mm": [float(v) * 1e3 for v in report.fz_deflection[:3]],
        "fz_rotation_rad": [float(v) for v in report.fz_deflection[3:]],
        "condition": float(report.condition),
        "time_varying": bool(report.time_varying),
        "variation_period_s": report.variation_period_s,
        "discretisation": report.discretisation,
        "warnings": list(report.warnings),
    }


# --------------------------------------------------------------------------------------------
# a task's stiffness set


def axis_rotation(axis: str, angle_rad: float) -> NDArray[np.float64]:
    """The 3×3 rotation by ``angle_rad`` (rad) about the world axis ``axis`` ("x", "y" or "z")."""
    return {"x": rot_x, "y": rot_y, "z": rot_z}[axis](angle_rad)


def resolve_stiffness_set(spec: StiffnessSet) -> dict[str, TimeVaryingStiffness]:
    """Every matrix of a task's ``stiffness`` section as a (possibly time-varying) 6×6 stiffness, SI.

    ``full`` is taken as written; ``translational`` (+ ``rotational``, default the set's
    ``rotational_default``) as block-diagonal; ``derive`` as T K Tᵀ of its source
    (:func:`rotate_stiffness`); ``time_varying`` adds sinusoidal entries. The schema
    (:class:`stiffrl.config.StiffnessSet`) has already checked names, cycles and singularity.

    Returns:
        ``{name: K}`` in the file's order.

    Raises:
        ValueError: a singular matrix, a derivation from an unknown matrix, or a cycle.
    """
    out: dict[str, TimeVaryingStiffness] = {}

    def get(name: str, chain: tuple[str, ...]) -> TimeVaryingStiffness:
        if name in out:
            return out[name]
        if name in chain:
            raise ValueError(f"matrices: derivation cycle {' → '.join((*chain, name))}")
        if name not in spec.matrices:
            raise ValueError(f"matrices.{chain[-1]}.derive.from: no matrix named {name!r}")
        m = spec.matrices[name]
        if m.derive is not None:
            base = get(m.derive.from_, (*chain, name))
            rotation = m.derive.rotate
            k0 = rotate_stiffness(base.base, axis_rotation(rotation.axis, rotation.angle_rad))
        else:
            k0 = spec.written_matrix(name)
        if not np.all(np.isfinite(k0)) or np.linalg.cond(k0) > 1e12:
            raise ValueError(f"matrices.{name}: the matrix is singular")
        terms = tuple(
            (AXIS_INDEX[t.row], AXIS_INDEX[t.col], t.amplitude, t.omega_rad_s, t.phase_rad)
            for t in m.time_varying
        )
        out[name] = TimeVaryingStiffness(base=k0, terms=terms)
        return out[name]

    for n in spec.matrices:
        get(n, ())
    return {n: out[n] for n in spec.matrices}  # file order, not derivation order


def action_set(spec: StiffnessSet) -> list[tuple[str, TimeVaryingStiffness]]:
    """(name, stiffness) per action index of a task's ``stiffness`` section."""
    resolved = resolve_stiffness_set(spec)
    return [(n, resolved[n]) for n in spec.action_names]
