"""The four-degree-of-freedom drive + forearm model (paper Fig. 4, Fig. 3).

Good, Sweet & Strobel (1985), "Resonant Joint Control Models" and
"Structural Modes": the motor inertia drives the base through the compliant
harmonic drive (stiffness ``k``, damping ``c``, gear ratio ``N``); the base
carries the forearm on its compliant support (lateral ``k_x, c_x``, torsional
``k_z, c_z``), the sway/yaw sub-system of :mod:`drivefreq.models.sway_yaw`.

Coordinates ``q = (θm, θ_b, x, θ)``: motor angle (rad, **motor side**), base
angle (rad, **load side**, the physical base rotation), sway of the elastic
centre O (m) and absolute yaw of the forearm (rad). With the drive
parameters of :class:`TwoInertiaDrive` (referred to the motor shaft, as in
eq. 2) and the forearm parameters of :class:`SwayYaw`::

    T = ½ Jm θ̇m² + ½ J_b θ̇_b² + ½ M (ẋ + c θ̇)² + ½ M r² θ̇²
    V = ½ k (θm − N θ_b)² + ½ k_x x² + ½ k_z (θ − θ_b)²
    R = ½ Bm θ̇m² + ½ N² Bl θ̇_b² + ½ c (θ̇m − N θ̇_b)² + ½ c_x ẋ² + ½ c_z (θ̇ − θ̇_b)²
    δW = Kt Ic δθm + Tl δ(N θ_b) + F_w δ(x + a θ)

so that (Lagrange's equations, ``M q̈ + C q̇ + K q = f``)::

    M = [[Jm, 0,   0,   0         ],      K = [[ k,   −kN,        0,   0  ],
         [0,  J_b, 0,   0         ],           [−kN,  kN² + k_z,  0,  −k_z],
         [0,  0,   M,   M c       ],           [ 0,   0,          k_x, 0  ],
         [0,  0,   M c, M (c²+r²) ]]           [ 0,  −k_z,        0,   k_z]]

    C = [[Bm + c, −cN,                0,   0  ],     f = [Kt Ic, N Tl, F_w, a F_w]
         [−cN,    N²(Bl + c) + c_z,   0,  −c_z],
         [ 0,     0,                  c_x, 0  ],
         [ 0,    −c_z,                0,   c_z]]

How the gear ratio enters: ``k``, ``c``, ``Bl`` and ``Tl`` keep their
motor-side meaning from eq. 2 (the harmonic-drive twist is ``θm − N θ_b`` on
the motor side; a torque ``T_b`` on the base axis is the input
``load-torque = T_b/N``, exactly as in :class:`TwoInertiaDrive`). The base
inertia is not a separate field: the drive's ``Jl`` is the whole load
referred to the motor shaft, so ``J_b = N² Jl − M (c² + r²)``
(must be > 0). When the forearm support stiffens (``k_x, k_z → ∞``) the
model therefore reduces to ``drive`` itself, the two-inertia model with
``Jl = (J_b + M(c² + r²))/N²``. Use :meth:`FourDofDrive.from_base_inertia`
to give ``J_b`` instead.

Inputs: ``current`` (A; torque ``Kt·Ic`` on the motor), ``load-torque``
(N·m, motor side), ``wrist-force`` (N, lateral force at the wrist; its
generalized forces are ``F_w`` on ``x`` and ``a F_w`` on ``θ``). Native
outputs: ``motor-velocity`` (rad/s, motor side), ``load-velocity`` (``N ω_b``,
rad/s, the base velocity referred to the motor shaft, eq. 2's ``Wl``),
``base-velocity`` (``ω_b``, rad/s, load side), ``shaft-twist``
(``θm − N θ_b``, rad, motor side), ``sway-displacement`` (``x``, m),
``yaw-velocity`` (``θ̇``, rad/s) and ``wrist-velocity`` (``ẋ + a θ̇``, m/s).
Angles, displacements and accelerations (``yaw-angle``,
``wrist-displacement``, ``wrist-acceleration``, ``motor-angle``, …) follow
by powers of ``s``. The states are the four velocities and the three spring
strains ``(θm − Nθ_b, x, θ − θ_b)``: the rigid-body rotation is not a
state, so absolute angles have a pole at ``s = 0``.

Modes (:meth:`FourDofDrive.modes`): ``rigid-body`` (a real pole),
``torsional``, ``sway`` and ``yaw``, each elastic mode named after the spring
that stores most of its strain energy (harmonic drive, lateral, torsional
support); see :mod:`drivefreq.models._mechanical`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from ..lti import Mode
from ._base import LinearModel
from ._mechanical import classify_modes
from .sway_yaw import _UNITS as _FOREARM_UNITS
from .sway_yaw import FOREARM_SWAY_YAW, SwayYaw, SwayYawNondimensional
from .two_inertia import UNITS as _DRIVE_UNITS
from .two_inertia import TwoInertiaDrive

__all__ = [
    "FourDofDrive",
    "base_four_dof",
    "four_dof_for_axis",
    "FOUR_DOF_AXES",
    "BASE_FOREARM_MASS",
    "BASE_FOREARM_LENGTH",
]

_UNITS: dict[str, str] = {**_DRIVE_UNITS, **_FOREARM_UNITS, "base_inertia": "kg·m²"}

#: Forearm mass M of the base-axis preset, kg (chosen, not from the paper; see :func:`base_four_dof`).
BASE_FOREARM_MASS = 6.0
#: O→wrist distance a of the base-axis preset, m (chosen, not from the paper).
BASE_FOREARM_LENGTH = 1.0


@dataclass(frozen=True, kw_only=True, eq=False)
class FourDofDrive(LinearModel):
    """Motor, base, forearm sway and yaw (paper Fig. 4); see the module docstring.

    Parameters
    ----------
    drive : TwoInertiaDrive
        The drive, referred to the motor shaft: ``Jm, Bm, Bl, k, c, Kt, N``;
        its ``Jl`` (``inertia_load``) is the **whole** load, base plus forearm,
        ``(J_b + M(c² + r²))/N²``.
    forearm : SwayYaw
        The forearm on its compliant support, SI units (``M, r, c, a, k_x,
        c_x, k_z, c_z``). A :class:`SwayYawNondimensional` must first be given
        a scale with ``.dimensional(mass=..., length_wrist=...)``.

    Raises
    ------
    ParameterError
        If a part has the wrong type, or the forearm's inertia about the base
        axis ``M(c² + r²)`` is not smaller than ``N² Jl`` (no room for a base
        inertia ``J_b > 0``).

    Examples
    --------
    >>> model = base_four_dof()
    >>> [(m.name, round(m.f_hz, 1)) for m in model.modes()[1:]]
    [('torsional', 9.2), ('sway', 14.6), ('yaw', 39.4)]
    """

    drive: TwoInertiaDrive
    forearm: SwayYaw

    inputs: ClassVar[tuple[str, ...]] = ("current", "load-torque", "wrist-force")
    outputs: ClassVar[tuple[str, ...]] = (
        "motor-velocity",
        "load-velocity",
        "base-velocity",
        "shaft-twist",
        "sway-displacement",
        "yaw-velocity",
        "wrist-velocity",
    )
    states: ClassVar[tuple[str, ...]] = (
        "omega_motor",
        "omega_base",
        "sway_rate",
        "yaw_rate",
        "twist",
        "sway",
        "yaw_minus_base",
    )
    coordinates: ClassVar[tuple[str, ...]] = ("motor-angle", "base-angle", "sway-displacement", "yaw-angle")
    structure: ClassVar[str] = "four-dof"
    units: ClassVar[dict[str, str]] = _UNITS

    def __post_init__(self) -> None:
        if not isinstance(self.drive, TwoInertiaDrive):
            raise ParameterError(f"drive must be a TwoInertiaDrive, got {type(self.drive).__name__}")
        if isinstance(self.forearm, SwayYawNondimensional):
            raise ParameterError(
                "forearm is nondimensional; give it a scale first with .dimensional(mass=..., length_wrist=...)"
            )
        if not isinstance(self.forearm, SwayYaw):
            raise ParameterError(f"forearm must be a SwayYaw, got {type(self.forearm).__name__}")
        total = self.drive.inertia_load * self.drive.gear_ratio**2
        if not self.base_inertia > 0:
            raise ParameterError(
                f"forearm inertia about the base axis M(c²+r²)={self.forearm.inertia_about_axis:.6g} kg·m² "
                f"must be smaller than the drive's load inertia N²·Jl={total:.6g} kg·m² "
                "(Jl is base plus forearm, referred to the motor shaft)"
            )

    @classmethod
    def from_base_inertia(cls, *, drive: TwoInertiaDrive, forearm: SwayYaw, base_inertia: float) -> FourDofDrive:
        """Build from the base inertia ``J_b`` (kg·m², load side) instead of the drive's ``Jl``.

        The drive's ``inertia_load`` is replaced by ``(J_b + M(c² + r²))/N²``.
        """
        jb = v.positive("base_inertia", base_inertia, unit="kg·m²")
        if not isinstance(drive, TwoInertiaDrive):
            raise ParameterError(f"drive must be a TwoInertiaDrive, got {type(drive).__name__}")
        if not isinstance(forearm, SwayYaw):
            raise ParameterError(f"forearm must be a SwayYaw, got {type(forearm).__name__}")
        jl = (jb + forearm.inertia_about_axis) / drive.gear_ratio**2
        return cls(drive=dataclasses.replace(drive, inertia_load=jl), forearm=forearm)

    # ------------------------------------------------------------- numbers
    @property
    def base_inertia(self) -> float:
        """``J_b = N² Jl − M(c² + r²)``, inertia of the base alone, kg·m², load side."""
        return self.drive.inertia_load * self.drive.gear_ratio**2 - self.forearm.inertia_about_axis

    def parameters(self) -> dict[str, float]:
        """Drive parameters, forearm parameters and the derived ``base_inertia`` (SI)."""
        return {**self.drive.parameters(), **self.forearm.parameters(), "base_inertia": self.base_inertia}

    def rigid_limit(self) -> TwoInertiaDrive:
        """The two-inertia model this one reduces to as ``k_x, k_z → ∞`` (the ``drive``)."""
        return self.drive

    def _springs(self) -> dict[str, tuple[float, np.ndarray]]:
        n = self.drive.gear_ratio
        fa = self.forearm
        return {
            "torsional": (self.drive.stiffness, np.array([1.0, -n, 0.0, 0.0])),
            "sway": (fa.stiffness_lateral, np.array([0.0, 0.0, 1.0, 0.0])),
            "yaw": (fa.stiffness_torsional, np.array([0.0, -1.0, 0.0, 1.0])),
        }

    def mechanical_matrices(self) -> dict[str, np.ndarray]:
        """``M``, ``C``, ``K`` (4×4) of ``q = (θm, θ_b, x, θ)`` and the input matrix ``F`` (4×3).

        ``M q̈ + C q̇ + K q = F u`` with ``u = (Ic, Tl, F_w)``. SI, read-only.
        Also ``"strain"`` (3×4): rows ``e_i`` of the spring strains
        ``(θm − Nθ_b, x, θ − θ_b)`` with ``K = eᵀ diag(k, k_x, k_z) e``.
        """
        d, fa = self.drive, self.forearm
        n, m, c, r, a = d.gear_ratio, fa.mass, fa.offset_cm, fa.radius_of_gyration, fa.length_wrist
        mass = np.zeros((4, 4))
        mass[0, 0] = d.inertia_motor
        mass[1, 1] = self.base_inertia
        mass[2:, 2:] = [[m, m * c], [m * c, m * (c * c + r * r)]]
        springs = self._springs()
        strain = np.array([row for _, row in springs.values()])
        stiffness = strain.T @ np.diag([k for k, _ in springs.values()]) @ strain
        damping = strain.T @ np.diag([d.shaft_damping, fa.damping_lateral, fa.damping_torsional]) @ strain
        damping[0, 0] += d.damping_motor
        damping[1, 1] += d.damping_load * n * n
        forcing = np.array([[d.torque_constant, 0.0, 0.0], [0.0, n, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, a]])
        out = {"mass": mass, "damping": damping, "stiffness": stiffness, "input": forcing, "strain": strain}
        for arr in out.values():
            arr.setflags(write=False)
        return out

    def _abcd(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        mm = self.mechanical_matrices()
        mass, damping, forcing, strain = mm["mass"], mm["damping"], mm["input"], mm["strain"]
        k_s = np.diag([k for k, _ in self._springs().values()])
        a = np.block(
            [[-np.linalg.solve(mass, damping), -np.linalg.solve(mass, strain.T @ k_s)], [strain, np.zeros((3, 3))]]
        )
        b = np.r_[np.linalg.solve(mass, forcing), np.zeros((3, 3))]
        n, arm = self.drive.gear_ratio, self.forearm.length_wrist
        c = np.zeros((7, 7))
        c[0, 0] = 1.0  # motor-velocity
        c[1, 1] = n  # load-velocity (motor side)
        c[2, 1] = 1.0  # base-velocity
        c[3, 4] = 1.0  # shaft-twist
        c[4, 5] = 1.0  # sway-displacement
        c[5, 3] = 1.0  # yaw-velocity
        c[6, 2], c[6, 3] = 1.0, arm  # wrist-velocity
        return a, b, c, np.zeros((7, 3))

    # ---------------------------------------------------------------- modes
    def modes(self) -> tuple[Mode, ...]:
        """``rigid-body``, ``torsional``, ``sway``, ``yaw``, by undamped frequency.

        Elastic modes are named by the spring holding most of their strain
        energy (harmonic drive → torsional, lateral → sway, torsional support
        → yaw). ``f_hz``/``zeta`` are from the damped poles, ``tau_s`` of the
        rigid-body mode from its real pole. ``shape`` is the undamped mode
        shape in the base-side coordinates ``(θm/N, θ_b, x/a, θ)``, scaled so
        that its largest-magnitude entry is +1.
        """
        mm = self.mechanical_matrices()
        scale = np.array([1.0 / self.drive.gear_ratio, 1.0, 1.0 / self.forearm.length_wrist, 1.0])
        out = []
        for m in classify_modes(np.asarray(mm["mass"]), np.asarray(mm["damping"]), self._springs()):
            shape = m.shape * scale
            shape = shape / shape[int(np.argmax(np.abs(shape)))]
            shape[np.abs(shape) < 1e-12] = 0.0  # round-off of exact zeros (rigid-body sway)
            out.append(dataclasses.replace(m.mode, shape=tuple(float(x) for x in shape)))
        return tuple(out)

    def strain_energy_fractions(self) -> dict[str, dict[str, float]]:
        """Mode name → strain-energy fraction per spring (undamped shapes), the basis of the names."""
        mm = self.mechanical_matrices()
        return {
            m.mode.name: m.energy
            for m in classify_modes(np.asarray(mm["mass"]), np.asarray(mm["damping"]), self._springs())
            if m.energy
        }


#: Axes that have a four-DOF (and sway/yaw) preset.
FOUR_DOF_AXES: tuple[str, ...] = ("base",)


def base_four_dof() -> FourDofDrive:
    """Four-DOF preset of the base rotation axis (paper Fig. 3–4).

    The drive is the ``base`` preset of :data:`~drivefreq.models.AXES` (paper
    eq. 3; ``Jl = 1e-3 kg·m²`` motor side, ``N = 100``: 10 kg·m² at the base).
    The forearm is :data:`~drivefreq.models.sway_yaw.FOREARM_SWAY_YAW` (the
    sheet's ``c̄, r̄, B, K, A`` with ``ω0 = 88 rad/s``), given the scale
    ``M = 6 kg``, ``a = 1 m``. These two numbers are **chosen**, not taken
    from the paper. For a fixed nondimensional forearm and drive, the coupling
    depends only on the inertia ratio ``μ = M a²/(N² Jl)``. Raising ``μ``
    raises the sway and yaw frequencies above their fixed-base values
    12.6/37.8 Hz (the paper: 13 → 14 Hz and 37 → 40 Hz) and lowers the
    torsional one; ``μ = 0.6`` is the smallest round value at which the
    wrist accelerance (wrist force → wrist acceleration) shows the heavily
    damped torsional mode as a peak of its own, as Fig. 3 does (at
    ``μ = 0.5`` it is only a shoulder). Modes: torsional 9.18 Hz (ζ 0.27),
    sway 14.6 Hz (ζ 0.081), yaw 39.4 Hz (ζ 0.15); accelerance peaks at 9.7,
    14.9 and 42.9 Hz (paper Fig. 3: 9, 14, 40 Hz). The scale gives
    ``M(c² + r²) = 2.58 kg·m²`` of the 10 kg·m² about the base axis
    (``J_b = 7.42 kg·m²`` for turret, upper arm and gearing),
    ``k_z = 46 kN·m/rad`` and ``k_x = 49 kN/m``: a forearm of a few kg with the
    wrist 1 m from the base axis on a compliant upper-arm linkage, plausible
    for the 1980s six-axis arm of the paper. Any ``(M, a)`` with
    ``M a² = 6 kg·m²`` gives the same frequencies and damping ratios.
    """
    from .presets import AXES

    forearm = FOREARM_SWAY_YAW.dimensional(mass=BASE_FOREARM_MASS, length_wrist=BASE_FOREARM_LENGTH)
    return FourDofDrive(drive=AXES["base"].model, forearm=forearm)  # type: ignore[arg-type]  # the base preset is a TwoInertiaDrive


def four_dof_for_axis(name: str) -> FourDofDrive:
    """The four-DOF preset of axis *name* (only ``base`` has one).

    Raises
    ------
    ParameterError
        For any other axis: the paper gives structural-mode data only for the
        base rotation drive (Fig. 3, 6, 7), although it says that Fig. 4 also
        applies to the upper-arm and forearm drives.
    """
    if name not in FOUR_DOF_AXES:
        raise ParameterError(
            f"axis {name!r} has no four-DOF/sway-yaw preset; only {', '.join(FOUR_DOF_AXES)} "
            "has one (the paper gives structural-mode data only for the base rotation drive)"
        )
    return base_four_dof()
