"""Small dense linear-algebra helpers for the control core (numpy only; scipy is not a dependency).

* :func:`expm` — matrix exponential by Padé approximation with scaling and squaring
  (Higham 2005; degree and scaling chosen as in Al-Mohy & Higham 2009).
* :func:`sqrtm_spd` — principal square root of a symmetric positive semi-definite matrix.
* :func:`spectral_radius`.
* :func:`admittance_transition` — the discrete transition of the admittance model
  M ẍ + D ẋ + K x = F at a period T, shared by the analysis (``stiffness.py``) and the
  real-time model (``admittance.py``) so that both use literally the same matrices.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Discretisation = Literal["exact", "euler"]
DISCRETISATIONS: tuple[str, ...] = ("exact", "euler")

# Padé numerator coefficients b_0..b_m (Higham 2005, Table 2.3) and the 1-norm bound θ_m below
# which degree m reaches double-precision backward error without scaling.
_PADE: dict[int, tuple[float, ...]] = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (
        17643225600.0,
        8821612800.0,
        2075673600.0,
        302702400.0,
        30270240.0,
        2162160.0,
        110880.0,
        3960.0,
        90.0,
        1.0,
    ),
    13: (
        64764752532480000.0,
        32382376266240000.0,
        7771770303897600.0,
        1187353796428800.0,
        129060195264000.0,
        10559470521600.0,
        670442572800.0,
        33522128640.0,
        1323241920.0,
        40840800.0,
        960960.0,
        16380.0,
        182.0,
        1.0,
    ),
}
_THETA: dict[int, float] = {
    3: 1.495585217958292e-2,
    5: 2.539398330063230e-1,
    7: 9.504178996162932e-1,
    9: 2.097847961257068e0,
    13: 5.371920351148152e0,
}


# 1/|c_{2m+1}|: reciprocal leading coefficient of the Padé backward-error series (Al-Mohy & Higham
# 2009, eq. 5.2), used by the rounding-error correction ℓ(A, m).
_ABS_C_RECIP: dict[int, float] = {
    3: 100800.0,
    5: 10059033600.0,
    7: 4487938430976000.0,
    9: 5914384781877411840000.0,
    13: 113250775606021113483283660800000000.0,
}
_UNIT_ROUNDOFF = 2.0**-53


def _norm1(a: NDArray[np.float64]) -> float:
    # Max column sum; cheaper than np.linalg.norm(a, 1) for the tiny matrices used here.
    return float(np.abs(a).sum(axis=0).max())


class _AbsPowerNorms:
    """‖|A|^p‖₁ for increasing p, sharing the vector–matrix products between Padé degrees."""

    def __init__(self, a: NDArray[np.float64]) -> None:
        self._abs_a = np.abs(a)
        # ‖B‖₁ of a non-negative B is the max entry of 1ᵀB, so |A|^p needs only vector products.
        self._row = np.ones(a.shape[0])
        self._p = 0

    def __call__(self, p: int) -> float:
        while self._p < p:
            self._row = self._row @ self._abs_a
            self._p += 1
        return float(self._row.max())


def _ell(norm_abs_power: float, norm_a: float, m: int) -> int:
    """ℓ(A, m): extra squarings so rounding in the degree-m Padé stays below unit roundoff."""
    if norm_a == 0.0 or norm_abs_power == 0.0:
        return 0
    alpha = norm_abs_power / (_ABS_C_RECIP[m] * norm_a)
    return max(0, math.ceil(math.log2(alpha / _UNIT_ROUNDOFF) / (2 * m)))


def expm(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Matrix exponential exp(A).

    Padé approximant of degree 3, 5, 7, 9 or 13 with scaling by 2^-s and s squarings, chosen from
    the norms of powers d_k = ‖A^k‖₁^{1/k} rather than ‖A‖₁ (Al-Mohy & Higham 2009, "A new scaling
    and squaring algorithm for the matrix exponential", Algorithm 5.1). For non-normal matrices —
    such as an admittance model with a large one-way coupling K[rz, z] — d_k is much smaller than
    ‖A‖₁, so the bound picks a lower degree and fewer squarings, which is both faster and more
    accurate than the classic ‖A‖₁ rule (Higham 2005).

    Args:
        a: Square real matrix (n, n).

    Returns:
        exp(A), shape (n, n), a new array.

    Raises:
        ValueError: If ``a`` is not square or not finite.
    """
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"expm needs a square matrix, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError("expm needs a finite matrix (got inf or nan)")
    n = a.shape[0]
    eye = np.eye(n)
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a4 @ a2
    d4 = _norm1(a4) ** 0.25
    d6 = _norm1(a6) ** (1.0 / 6.0)
    eta1 = max(d4, d6)
    powers = {2: a2, 4: a4, 6: a6}
    norm_a = _norm1(a)
    abs_power = _AbsPowerNorms(a)
    for m in (3, 5):
        if eta1 <= _THETA[m] and _ell(abs_power(2 * m + 1), norm_a, m) == 0:
            return _pade_low(a, eye, m, powers)
    a8 = a4 @ a4
    powers[8] = a8
    d8 = _norm1(a8) ** 0.125
    eta3 = max(d6, d8)
    for m in (7, 9):
        if eta3 <= _THETA[m] and _ell(abs_power(2 * m + 1), norm_a, m) == 0:
            return _pade_low(a, eye, m, powers)
    d10 = _norm1(a4 @ a6) ** 0.1
    eta5 = min(eta3, max(d8, d10))
    s = max(0, math.ceil(math.log2(eta5 / _THETA[13]))) if eta5 > 0.0 else 0
    # ℓ of 2^-s A: ‖|2^-s A|^27‖₁ / ‖2^-s A‖₁ = 2^{-26 s} ‖|A|^27‖₁ / ‖A‖₁.
    s += _ell(abs_power(27) * 2.0 ** (-27 * s), norm_a * 2.0**-s, 13)
    scale = 2.0**-s
    r = _pade13(a * scale, eye, a2 * scale**2, a4 * scale**4, a6 * scale**6)
    for _ in range(s):
        r = r @ r
    return r


def _pade_low(
    a: NDArray[np.float64], eye: NDArray[np.float64], m: int, powers: dict[int, NDArray[np.float64]]
) -> NDArray[np.float64]:
    b = _PADE[m]
    # U = A Σ b_{2k+1} A^{2k}, V = Σ b_{2k} A^{2k}, k = 0 … (m−1)/2; r_m = (V − U)⁻¹ (V + U).
    u_inner = b[1] * eye
    v = b[0] * eye
    for k in range(1, (m + 1) // 2):
        u_inner += b[2 * k + 1] * powers[2 * k]
        v += b[2 * k] * powers[2 * k]
    u = a @ u_inner
    return np.linalg.solve(v - u, v + u)


def _pade13(
    a: NDArray[np.float64],
    eye: NDArray[np.float64],
    a2: NDArray[np.float64],
    a4: NDArray[np.float64],
    a6: NDArray[np.float64],
) -> NDArray[np.float64]:
    b = _PADE[13]
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye)
    v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye
    return np.linalg.solve(v - u, v + u)


def sqrtm_spd(s: NDArray[np.float64], *, name: str = "matrix") -> NDArray[np.float64]:
    """Principal square root of a symmetric positive semi-definite matrix.

    Args:
        s: Symmetric (n, n) matrix; it is symmetrised as (S + Sᵀ)/2 to remove rounding asymmetry.
        name: Name used in the error message.

    Returns:
        The symmetric PSD matrix R with R R = S.

    Raises:
        ValueError: If S has an eigenvalue below −1e-12·‖S‖ (indefinite).
    """
    s = 0.5 * (np.asarray(s, dtype=np.float64) + np.asarray(s, dtype=np.float64).T)
    w, v = np.linalg.eigh(s)
    scale = max(1.0, float(np.max(np.abs(w))))
    if w[0] < -1e-12 * scale:
        raise ValueError(
            f"{name} is indefinite (smallest eigenvalue {w[0]:.6g}); its square root is not real"
        )
    return (v * np.sqrt(np.clip(w, 0.0, None))) @ v.T


def spectral_radius(a: NDArray[np.float64]) -> float:
    """Largest eigenvalue modulus of a square matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def zoh_discretise(
    a_c: NDArray[np.float64], b_c: NDArray[np.float64], period_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Zero-order-hold exact discretisation of ẋ = A_c x + B_c u.

    Uses the augmented exponential exp([[A_c, B_c], [0, 0]]·T) = [[A_d, B_d], [0, I]], which stays
    valid when A_c is singular (where A_c⁻¹(A_d − I)B_c would not).

    Args:
        a_c: State matrix (n, n).
        b_c: Input matrix (n, m).
        period_s: Hold period T [s].

    Returns:
        (A_d, B_d) of shapes (n, n) and (n, m).
    """
    n = a_c.shape[0]
    m = b_c.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a_c * period_s
    aug[:n, n:] = b_c * period_s
    phi = expm(aug)
    return phi[:n, :n].copy(), phi[:n, n:].copy()


def admittance_transition(
    m_inv: NDArray[np.float64],
    d: NDArray[np.float64],
    k: NDArray[np.float64],
    period_s: float,
    discretisation: Discretisation,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Discrete transition z_{k+1} = A z_k + B F_k of M ẍ + D ẋ + K x = F, state z = [x; ẋ].

    Discretisations:
        * ``"exact"`` — ZOH-exact: F held over the period, A = exp(A_c T).
        * ``"euler"`` — semi-implicit (symplectic) Euler at step T, what a naive real-time loop does:
          v ← v + T·M⁻¹(F − D v − K x); x ← x + T·v (the new v).

    Args:
        m_inv: M⁻¹ (n, n).
        d: Damping D (n, n) [N·s/m, N·m·s/rad].
        k: Stiffness K (n, n) [N/m, N·m/rad].
        period_s: Update period T [s].
        discretisation: ``"exact"`` or ``"euler"``.

    Returns:
        (A, B) with shapes (2n, 2n) and (2n, n).
    """
    n = k.shape[0]
    eye = np.eye(n)
    mk = m_inv @ k
    md = m_inv @ d
    if discretisation == "exact":
        a_c = np.zeros((2 * n, 2 * n))
        a_c[:n, n:] = eye
        a_c[n:, :n] = -mk
        a_c[n:, n:] = -md
        b_c = np.zeros((2 * n, n))
        b_c[n:, :] = m_inv
        return zoh_discretise(a_c, b_c, period_s)
    if discretisation == "euler":
        t = period_s
        a = np.empty((2 * n, 2 * n))
        damp = eye - t * md
        a[n:, :n] = -t * mk
        a[n:, n:] = damp
        a[:n, :n] = eye - t * t * mk
        a[:n, n:] = t * damp
        b = np.empty((2 * n, n))
        b[:n, :] = t * t * m_inv
        b[n:, :] = t * m_inv
        return a, b
    raise ValueError(f"discretisation must be one of {DISCRETISATIONS}, got {discretisation!r}")
