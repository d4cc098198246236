"""Modal analysis of lumped mechanical models ``M q̈ + C q̇ + K q = f`` (private).

Used by the sway/yaw and four-DOF models to find and *name* their modes:

1. Undamped modes from ``K φ = ω² M φ`` (Cholesky reduction, numpy only).
   Modes with ``ω² ≈ 0`` are rigid-body modes. Every other mode is named
   after the spring that stores most of its strain energy: each spring ``i``
   has a stiffness ``k_i`` and a strain row ``e_i`` (strain ``e_i · q``), so
   ``K = Σ k_i e_iᵀ e_i`` and the strain energy of spring ``i`` in mode ``φ``
   is ``½ k_i (e_i · φ)²``. The one-to-one assignment of springs to modes
   maximizes the sum of the energy fractions (all permutations are tried;
   models here have at most three springs).
2. Damped poles from the first-order form ``[[0, I], [-M⁻¹K, -M⁻¹C]]`` in
   absolute coordinates (a rigid-body mode contributes a pole at 0). Each
   pole's displacement eigenvector ``ψ`` is compared with the undamped modes
   by the mass-weighted modal assurance criterion
   ``MAC = |φᵀ M ψ|² / ((φᵀ M φ)(ψᴴ M ψ))``; complex pairs go to modes by the
   best total MAC, then the real poles fill the remaining two slots of each
   mode the same way.
3. A mode with a complex pair gets ``f_hz = |p|/2π`` and ``zeta = -Re p/|p|``;
   a mode with two real poles (overdamped) gets ``f_hz = sqrt(p1 p2)/2π`` and
   ``zeta = -(p1 + p2)/(2 sqrt(p1 p2))`` (as in :class:`TwoInertiaDrive`);
   a rigid-body mode gets ``tau_s = -1/p`` of its non-zero real pole (``inf``
   without damping to ground).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations

import numpy as np

from ..errors import DrivefreqError
from ..lti import Mode

__all__: list[str] = []


@dataclass(frozen=True, kw_only=True, eq=False)
class _ModalMode:
    """One named mode: the Mode summary plus its undamped data."""

    mode: Mode
    omega_undamped: float  # rad/s
    shape: np.ndarray  # undamped shape in q coordinates (M-normalized)
    energy: dict[str, float]  # strain-energy fraction per spring (empty for rigid-body)


def first_order_matrix(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """``[[0, I], [-M⁻¹K, -M⁻¹C]]`` for states ``(q, q̇)``."""
    n = mass.shape[0]
    mi_k = np.linalg.solve(mass, stiffness)
    mi_c = np.linalg.solve(mass, damping)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-mi_k, -mi_c]])


def undamped_modes(mass: np.ndarray, stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(ω² ascending, Φ)`` with ``Φᵀ M Φ = I`` (M symmetric positive definite)."""
    low = np.linalg.cholesky(mass)
    li = np.linalg.inv(low)
    kt = li @ stiffness @ li.T
    w2, y = np.linalg.eigh((kt + kt.T) / 2)
    return w2, li.T @ y


def _best_assignment(score: np.ndarray) -> tuple[int, ...]:
    """Columns chosen for rows 0..r-1 (distinct) maximizing the summed score."""
    rows, cols = score.shape
    best, best_perm = -np.inf, None
    for perm in permutations(range(cols), rows):
        total = float(sum(score[i, j] for i, j in enumerate(perm)))
        if total > best + 1e-15:
            best, best_perm = total, perm
    return best_perm  # type: ignore[return-value]  # None only for rows > cols; the score is square


def classify_modes(
    mass: np.ndarray,
    damping: np.ndarray,
    springs: dict[str, tuple[float, np.ndarray]],
    *,
    rigid_name: str = "rigid-body",
) -> list[_ModalMode]:
    """Named modes of ``M q̈ + C q̇ + K q = f`` with ``K = Σ k_i e_iᵀ e_i``.

    Parameters
    ----------
    mass, damping : ndarray, shape (n, n)
        Symmetric mass (positive definite) and damping matrices.
    springs : dict of name to (stiffness, strain row)
        One entry per spring; the name becomes the name of the mode that
        stores most of its strain energy in it.

    Returns
    -------
    list of _ModalMode, sorted by undamped natural frequency.
    """
    n = mass.shape[0]
    names = list(springs)
    rows = np.array([np.asarray(springs[s][1], float) for s in names]).reshape(len(names), n)
    k_i = np.array([float(springs[s][0]) for s in names])
    stiffness = rows.T @ np.diag(k_i) @ rows
    w2, phi = undamped_modes(mass, stiffness)
    scale = max(float(np.max(np.abs(w2))), 1e-300)
    rigid = [i for i in range(n) if w2[i] <= 1e-9 * scale]
    elastic = [i for i in range(n) if i not in rigid]
    if len(elastic) != len(names) or len(rigid) > 1:
        raise DrivefreqError(
            f"internal: {len(elastic)} elastic modes for {len(names)} springs and {len(rigid)} rigid-body modes"
        )
    energy = []
    for i in elastic:
        e = k_i * (rows @ phi[:, i]) ** 2
        energy.append(e / e.sum())
    energy_m = np.array(energy)  # (elastic mode, spring)
    perm = _best_assignment(energy_m)
    mode_names = {i: rigid_name for i in rigid}
    mode_names.update({i: names[perm[r]] for r, i in enumerate(elastic)})

    # damped poles, matched to the undamped modes by MAC
    lam, vec = np.linalg.eig(first_order_matrix(mass, damping, stiffness))
    psi = vec[:n, :]
    lam_scale = max(float(np.max(np.abs(lam))), 1.0)
    pairs = [j for j in range(2 * n) if lam[j].imag > 1e-9 * lam_scale]
    reals = [j for j in range(2 * n) if abs(lam[j].imag) <= 1e-9 * lam_scale]

    def mac(j: int) -> np.ndarray:
        p = psi[:, j]
        num = np.abs(phi.T @ mass @ p) ** 2
        return num / max(float(np.real(np.conj(p) @ mass @ p)), 1e-300)

    poles_of: dict[int, list[complex]] = {i: [] for i in range(n)}
    if pairs:
        score = np.array([mac(j) for j in pairs])  # (pair, mode)
        for r, i in enumerate(_best_assignment(score)):
            poles_of[i].append(complex(lam[pairs[r]]))
    slots = [i for i in range(n) if not poles_of[i] for _ in range(2)]
    if len(slots) != len(reals):  # pragma: no cover - 2n poles always fill n modes
        raise DrivefreqError("internal: poles and modes do not pair up")
    if reals:
        score = np.array([mac(j) for j in reals])[:, slots]
        for r, s in enumerate(_best_assignment(score)):
            poles_of[slots[s]].append(complex(lam[reals[r]].real, 0.0))

    out = []
    for i in range(n):
        name = mode_names[i]
        ps = poles_of[i]
        if name == rigid_name:
            p = max((q.real for q in ps), key=abs)
            p = 0.0 if abs(p) <= 1e-12 * lam_scale else p
            mode = Mode(name=name, pole=complex(p, 0.0), tau_s=float("inf") if p == 0 else -1.0 / p)
        elif len(ps) == 1:
            pole = ps[0]
            mode = Mode(name=name, pole=pole, f_hz=abs(pole) / (2 * np.pi), zeta=-pole.real / abs(pole))
        else:
            p1, p2 = (q.real for q in ps)
            wn = float(np.sqrt(abs(p1 * p2)))
            mode = Mode(
                name=name, pole=complex((p1 + p2) / 2, 0.0), f_hz=wn / (2 * np.pi), zeta=float(-(p1 + p2) / (2 * wn))
            )
        en = {} if name == rigid_name else dict(zip(names, map(float, energy_m[elastic.index(i)])))
        out.append(
            _ModalMode(mode=mode, omega_undamped=float(np.sqrt(max(w2[i], 0.0))), shape=phi[:, i].copy(), energy=en)
        )
    out.sort(key=lambda m: m.omega_undamped)
    return out
