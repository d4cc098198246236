"""Section 6: structural modes — the forearm sway/yaw sub-system and the four-DOF model.

Data in: a sway/yaw model (:class:`~drivefreq.models.SwayYawNondimensional`
or :class:`~drivefreq.models.SwayYaw`, paper eq. 6–7) and a four-DOF model
(:class:`~drivefreq.models.FourDofDrive`, Fig. 4). Out: the station
responses of Fig. 6, the mode shapes of Fig. 7, the wrist accelerance of
Fig. 3, the motor-side view (how little of sway and yaw the motor current
excites), and the modes tables.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .content import Section, Table
from .figures import Curve, bode_figure
from .figures_structural import accelerance_figure, mode_shape_figure, station_response_figure
from .format import fmt
from .palette import FIT_DASHES, PRESET, PRESET_ALT

__all__ = ["structural_section", "REAR_ELBOW_STATION"]

#: Position ``ȳ = y/a`` of the rear elbow station behind the elastic centre O
#: (paper Fig. 6 shows the wrist and the rear elbow; the paper gives no
#: number — -0.3, a short link behind the base axis, is a chosen value).
REAR_ELBOW_STATION = -0.3

#: Frequencies of the structural plots, Hz: 1–100 Hz, 800 log-spaced lines
#: (the sway and yaw modes sit at 13–40 Hz).
STRUCTURAL_F_HZ = np.logspace(0.0, 2.0, 800)
#: The four-DOF wrist accelerance (Fig. 3 covers the modes below 50 Hz).
ACCELERANCE_F_HZ = np.logspace(np.log10(2.0), np.log10(80.0), 800)


def _mode_table(model: Any, *, shape_columns: tuple[str, ...], label: str) -> Table:
    rows = []
    for m in model.modes():
        shape = m.shape if m.shape is not None else ()
        cells = tuple(fmt(x, 3) for x in shape) if shape else ("—",) * len(shape_columns)
        cells = cells + ("—",) * (len(shape_columns) - len(cells))
        rows.append((m.name, fmt(m.f_hz), fmt(m.zeta, 3), fmt(m.tau_s)) + cells)
    n = len(shape_columns)
    return Table(
        columns=("mode", "f (Hz)", "ζ", "τ (s)") + shape_columns,
        rows=tuple(rows),
        numeric=(False,) + (True,) * (3 + n),
        caption=label,
    )


def structural_section(sway_yaw: Any, four_dof: Any, *, rear_elbow: float = REAR_ELBOW_STATION) -> Section:
    """Section 6 from a sway/yaw model and a four-DOF model.

    Parameters
    ----------
    sway_yaw : SwayYaw or SwayYawNondimensional
        The forearm sub-system driven by base rotation (eq. 6–7).
    four_dof : FourDofDrive
        Motor, base, sway and yaw (Fig. 4).
    rear_elbow : float
        ``ȳ = y/a`` of the rear-elbow station (default :data:`REAR_ELBOW_STATION`).
    """
    length = float(getattr(sway_yaw, "length_wrist", 1.0))
    f = STRUCTURAL_F_HZ
    stations = [
        ("wrist (y/a = 1)", sway_yaw.station_response(f, 1.0 * length)),
        (f"rear elbow (y/a = {rear_elbow:g})", sway_yaw.station_response(f, rear_elbow * length)),
    ]
    sy_modes = sway_yaw.modes()
    f0 = float(getattr(sway_yaw, "omega0", 0.0)) / (2 * np.pi) or None
    fig_stations = station_response_figure(
        "structural-stations",
        stations,
        modes=sy_modes,
        reference_frequency_hz=f0,
        caption=(
            "Lateral displacement of the wrist and the rear elbow per base rotation (eq. 7), each "
            "normalized to a DC gain of 1 as in the paper's Fig. 6; dotted lines mark the sway and yaw "
            "modes."
        ),
    )
    params = sway_yaw.parameters() if hasattr(sway_yaw, "parameters") else {}
    cbar = params.get("offset_cm_ratio")
    if cbar is None and "offset_cm" in params:
        cbar = params["offset_cm"] / length
    marks = [("O", 0.0), ("wrist", 1.0), ("rear elbow", rear_elbow)]
    if cbar is not None:
        marks.insert(1, ("G", float(cbar)))
    fig_shapes = mode_shape_figure(
        "structural-mode-shapes",
        sy_modes,
        stations=marks,
        span=(min(rear_elbow, 0.0), 1.0),
        caption=(
            "Undamped sway and yaw mode shapes of the two-DOF forearm model (paper Fig. 7): lateral "
            "displacement along the rigid forearm. Sway moves the whole forearm sideways; yaw turns it "
            "about a node between the elastic centre O and the wrist."
        ),
    )
    acc = four_dof.frequency_response(ACCELERANCE_F_HZ, output="wrist-acceleration", input="wrist-force")
    fd_modes = four_dof.modes()
    fig_acc = accelerance_figure(
        "structural-accelerance",
        acc,
        modes=fd_modes,
        caption=(
            "Four-DOF model: lateral acceleration of the wrist per lateral force at the wrist, the "
            "impact-hammer test of the paper's Fig. 3; the torsional, sway and yaw modes all show below "
            "50 Hz."
        ),
    )
    drive = four_dof.rigid_limit() if hasattr(four_dof, "rigid_limit") else four_dof.drive
    grid = ACCELERANCE_F_HZ
    fig_motor = bode_figure(
        "structural-motor",
        models=[
            Curve(
                label="four-DOF (forearm compliant)",
                frf=four_dof.frequency_response(grid, output="motor-velocity"),
                color=PRESET,
            ),
            Curve(
                label="two-inertia (forearm rigid)",
                frf=drive.frequency_response(grid, output="motor-velocity"),
                color=PRESET_ALT,
                dashes=FIT_DASHES,
            ),
        ],
        caption=(
            "Motor velocity per current of the four-DOF model and of the two-inertia model it reduces to "
            "with a rigid forearm: motor current hardly excites sway and yaw, which is why a motor-side "
            "measurement barely shows them."
        ),
    )
    sy_table = _mode_table(
        sway_yaw,
        shape_columns=("x/(aθ)", "θ"),
        label="Two-DOF forearm (base held): undamped shapes (x/a, θ) scaled to θ = 1.",
    )
    fd_table = _mode_table(
        four_dof,
        shape_columns=("θm/N", "θb", "x/a", "θ"),
        label="Four-DOF model: undamped shapes in (θm/N, θb, x/a, θ), largest entry +1.",
    )
    lead = (
        "Structural modes that a drive model does not contain: the forearm sways and yaws on its compliant "
        "support (paper eq. 6–7, Fig. 4). Motor current barely excites them, forces at the wrist do."
    )
    return Section(
        id="structural",
        title="Structural modes: sway and yaw",
        lead=lead,
        context={
            "figures": [fig_stations, fig_shapes, fig_acc, fig_motor],
            "sway_yaw_modes": sy_table,
            "four_dof_modes": fd_table,
            "facts": [
                ("forearm model", getattr(sway_yaw, "structure", "sway-yaw")),
                ("four-DOF model", getattr(four_dof, "structure", "four-dof")),
            ],
        },
    )
