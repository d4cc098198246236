"""The drive's velocity loop closed on the test rig: a closed-loop frequency-response test.

A drive is usually measured with its velocity loop running. The excitation
``r`` is added to the current command after the velocity controller
(``excite="current"``) or to the velocity reference (``"reference"``), and
the drive records ``r``, the current command and the velocity it feeds
back. ``Rig(plant=..., loop=ClosedLoop(controller=...))`` is that test; the
estimators are in :mod:`drivefreq.measure.closed_loop_frf`.

Signals (negative feedback, the convention of :mod:`drivefreq.design`,
``L = C·P``)::

    e     = r_ref - (ω + n)        velocity error; n: the fed-back tachometer's white noise
    i_cmd = K e + r_cur            current command (digital), recorded as the rig's command channel
    i     = A i_cmd                motor current (what the current sensor measures)
    ω     = P i                    motor velocity, P: the truth plant with its hidden effects

with ``K`` the controller's PI and notches and ``A`` its current-loop lag and
delay (:class:`~drivefreq.models.Controller`), so that ``C = K·A``; ``r_cur``
or ``r_ref`` is the excitation, the other is 0. Hence, with
``S = 1/(1 + C P)`` and ``T = C P S`` (of the digital loop, below)::

    excite="current":    i_cmd = S r - K S n,    ω + n = P A S r + S n
    excite="reference":  i_cmd = K S (r - n),    ω + n = T r + S n

The sensor noise enters the loop as on a real drive: the recorded velocity
is the signal the controller saw, so the current command is correlated with
the noise and the H1 estimate from current to velocity is biased towards
``-1/K`` where the noise dominates; the estimate with ``r`` as the reference
(:func:`~drivefreq.measure.three_channel_frf`) is not.

Simulation
----------
The loop is digital, as a drive's is: at each sample ``k`` the controller
reads the velocity ``ω[k] + n[k]`` and computes the current command
``i_cmd[k]``; the command reaches the plant delayed by the controller's and
any hidden delay (exactly: whole samples and a fraction,
:func:`~drivefreq.lti.split_delay`) and joined by straight lines, the
first-order hold of the open-loop rig. The PI and the notches are
discretized by Tustin's rule (``s = 2 fs (z-1)/(z+1)``;
:func:`scipy.signal.cont2discrete`, ``method="bilinear"``): a notch's centre
moves by the factor ``tan(πf/fs)/(πf/fs)``, 1 + 8e-6 at ``fs/200``. The
current-loop lag is the analog current loop between the command and the
motor current. The plant's fed-back path is sampled exactly
(:func:`~drivefreq.lti.discretize_foh`), so the closed loop is one linear
discrete system whose command :func:`~drivefreq.lti.simulate_recurrence`
computes (no loop over samples), and every sensor then records the
open-loop rig's response to that command (:func:`~drivefreq.lti.simulate_foh`).
With no delay the hold needs the command of the next sample; the loop
equation is then solved for it at each step (an algebraic loop, linear).

The loop feeds back the tachometer's linear reading (true velocity plus its
white noise); ripple and quantization are not linear and are refused on that
sensor. The anti-alias filter, if any, acts on the recorded channels only
(the controller reads the drive's own velocity). Each sensor's white noise
is drawn as in the open-loop rig and added to its recorded channel (the
fed-back noise is the same samples).

What the estimates see
----------------------
The current command is the digital signal the plant is driven by, so the
FRF from it is the sampled plant ``A P`` with the hold, ``A P sinc²(f/fs)``
to the aliasing of the open-loop rig; the recording says so as the open-loop
one does (``command_channel``, ``command_hold``). ``S`` and ``T`` are those
of the digital loop, ``S = 1/(1 + K_d P_d)`` with ``K_d`` the Tustin
controller and ``P_d`` the sampled path from the command to the fed-back
velocity.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _validate as v
from .. import lti
from ..errors import DataError, ParameterError
from ..models.controllers import Controller
from .plants import _chain_to
from .recording import Recording
from .sensors import Tachometer, _name

__all__ = ["ClosedLoop", "EXCITATION_QUANTITY", "excitation_point"]

#: The input quantity of the excitation at each excitation point.
EXCITATION_QUANTITY: dict[Literal["current", "reference"], str] = {
    "current": "current",
    "reference": "velocity-command",
}


@dataclass(frozen=True, kw_only=True, eq=False)
class ClosedLoop:
    """The drive's velocity loop on a :class:`~drivefreq.measure.Rig` (module docstring).

    Parameters
    ----------
    controller : Controller
        PI, notches, current-loop lag and delay (:class:`~drivefreq.models.Controller`).
    excite : {"current", "reference"}
        Where the excitation is added: to the current command after the
        controller (its quantity ``current``, A) or to the velocity reference
        (``velocity-command``, rad/s).
    feedback : str
        Name of the rig's :class:`~drivefreq.measure.Tachometer` whose
        reading the loop feeds back (default ``tach``).
    reference_name : str
        Channel name of the recorded excitation (default ``r``).

    Raises
    ------
    ParameterError
        A controller that is not a :class:`~drivefreq.models.Controller`, an
        unknown excitation point, or a bad channel name.
    """

    controller: Controller
    excite: Literal["current", "reference"] = "current"
    feedback: str = "tach"
    reference_name: str = "r"

    def __post_init__(self) -> None:
        if not isinstance(self.controller, Controller):
            raise ParameterError(
                f"controller must be a drivefreq.models.Controller, got {type(self.controller).__name__}",
                parameter="controller",
            )
        v.choice("excite", self.excite, tuple(EXCITATION_QUANTITY))
        _name(self.feedback)
        _name(self.reference_name)

    @property
    def excitation_quantity(self) -> str:
        """``current`` or ``velocity-command``: the quantity of the excitation at :attr:`excite`."""
        return EXCITATION_QUANTITY[self.excite]

    def check(self, rig: Any) -> None:
        """That *rig* can run this loop (linear plant, current input, the fed-back tachometer).

        Raises
        ------
        ParameterError
            A time-domain plant, an input other than ``current``, no
            tachometer named :attr:`feedback`, ripple or quantization on it,
            or a reference channel name the rig already uses.
        """
        if not rig.is_linear:
            raise ParameterError(
                "the closed loop is simulated as one linear system; a time-domain plant cannot run in it",
                parameter="loop",
            )
        if rig.input != "current":
            raise ParameterError(
                f"the velocity loop drives the current; input={rig.input!r} cannot close it", parameter="loop"
            )
        names = [rig.command_name] + [s.name for s in rig.sensors]
        if self.reference_name in names:
            raise ParameterError(
                f"reference_name={self.reference_name!r} is already a channel of the rig ({', '.join(names)})",
                parameter="loop",
            )
        fb = next((s for s in rig.sensors if s.name == self.feedback), None)
        if not isinstance(fb, Tachometer):
            tachs = [s.name for s in rig.sensors if isinstance(s, Tachometer)]
            raise ParameterError(
                f"the loop feeds back the tachometer {self.feedback!r}, which the rig does not "
                f"have (its tachometers: {', '.join(tachs) or 'none'})",
                parameter="loop",
            )
        if fb.ripple_fraction or fb.quantization_rad_s is not None:
            raise ParameterError(
                f"the fed-back tachometer {fb.name!r} has ripple or quantization; the loop is "
                "simulated as a linear system, so its feedback sensor must be linear (record "
                "another tachometer with them)",
                parameter="loop",
            )

    # ------------------------------------------------------------ the closed-loop system
    def _actuator(self, rig: Any) -> tuple[lti.SingleInputSS | None, float]:
        """The analog current loop (or None) and the total delay from the command to the plant, s."""
        c = self.controller
        lag = c.current_loop.rational() if c.current_loop else None
        delay = (c.delay.delay_s if c.delay else 0.0) + rig._path.delay_s
        return (None if lag is None else lti.rational_ss(lag.num, lag.den)), delay

    def simulate(
        self,
        rig: Any,
        r: np.ndarray,
        noise: np.ndarray | None,
        *,
        fs_hz: float,
        progress: Callable[[int, int], None] | None = None,
    ) -> dict[str, np.ndarray]:
        """The current command and the noise-free part of each sensor's reading for the excitation *r*.

        *noise* holds the fed-back tachometer's white noise samples (or None);
        the loop's response to it is included, the noise itself is added to
        the recorded reading by the sensor (:meth:`Tachometer.finish`).
        *progress* counts the samples of the command (once per input) and of
        each sensor.
        """
        lag, delay = self._actuator(rig)
        plant_fb = _chain_to([lag, rig._path.prefilter], rig._row("motor-velocity"))
        inputs = [r] if noise is None else [r, np.asarray(noise, dtype=float)]
        n = r.size
        total = n * (len(inputs) + len(rig.sensors))
        command = np.zeros(n)
        for i, (system, x) in enumerate(
            zip(_digital_loop(self.controller, plant_fb, fs_hz=fs_hz, delay_s=delay, excite=self.excite), inputs)
        ):
            phi, taps, c_u, d_u = system
            command += lti.simulate_recurrence(phi, taps, c_u, x)[0] + d_u * x
            if progress is not None:
                progress((i + 1) * n, total)
        out = {rig.command_name: command}
        for j, s in enumerate(rig.sensors):
            out[s.name] = lti.simulate_foh(
                _chain_to([lag], rig._signal_system(s)), command, fs_hz=fs_hz, delay_s=delay
            )[0]
            if progress is not None:
                progress((len(inputs) + j + 1) * n, total)
        return out


def excitation_point(
    rec: Recording, *, reference: str, given: str | None = None, loop_signal: tuple[str, str] | None = None
) -> Literal["current", "reference"] | None:
    """Where the excitation of a closed-loop recording entered: ``current``, ``reference`` or None (not said).

    The reference channel's quantity (*given*, else the recording's) says
    it: ``current`` or ``velocity-command`` (:data:`EXCITATION_QUANTITY`).
    With *loop_signal* ``(input, output)`` — the channels of an estimate of S
    and T — the point must be known, and the loop signal S and T come from
    must be the one the recording names (``command_channel`` for an
    excitation at the current command, ``feedback_channel`` at the velocity
    reference), when it names one.

    Raises
    ------
    ParameterError
        A reference quantity that is no excitation point; a loop signal that
        is not the recording's.
    DataError
        *loop_signal* given and the reference's quantity unknown.
    """
    stated = given if given is not None else rec.quantity(reference)
    points = {q: point for point, q in EXCITATION_QUANTITY.items()}
    if stated is not None and stated not in points:
        raise ParameterError(
            f"the reference {reference!r} records {stated!r}; an excitation of a velocity loop is "
            f"added to the current command ({EXCITATION_QUANTITY['current']}) or the velocity "
            f"reference ({EXCITATION_QUANTITY['reference']})",
            parameter="reference_quantity",
        )
    excite = None if stated is None else points[stated]
    if loop_signal is None:
        return excite
    if excite is None:
        raise DataError(
            f"{rec.source or 'the recording'}: the reference channel {reference!r} has no stated quantity; "
            "say where the excitation entered for S and T (reference_quantity / --reference-quantity "
            "current|velocity-command)"
        )
    (role, spec, key) = (
        ("input", loop_signal[0], "command_channel")
        if excite == "current"
        else ("output", loop_signal[1], "feedback_channel")
    )
    named = rec.metadata.get(key)
    if named is not None and Recording.split_sign(spec)[0] != named:
        what = "current command the excitation was added to" if excite == "current" else "fed-back velocity"
        raise ParameterError(
            f"S and T need the {what} as the {role}: channel {named!r} of the recording, not {spec!r}", parameter=role
        )
    return excite


def _digital_loop(
    controller: Controller, plant_fb: lti.SingleInputSS, *, fs_hz: float, delay_s: float, excite: str
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """The closed loop as discrete systems from the excitation and from the noise to the current command.

    Each is ``(Φ, taps, c, d)`` for :func:`~drivefreq.lti.simulate_recurrence`
    (``u[k] = c x[k] + d v[k]``). State ``[ξ; z; u[k-1] … u[k-M]]``: the
    plant's sampled state shifted by the hold's look-ahead ``ξ = x - g₊ w``
    (which makes its update causal), the Tustin controller's state, and the
    past commands the delay needs (``M = m + 1`` for a delay of ``m + α``
    samples). The command solves ``u = C_K z + D_K (r_ref - n - y) + r_cur``
    with ``y = C ξ + D_u u + …`` (``D_u ≠ 0`` only without a whole-sample delay).
    """
    from scipy.signal import cont2discrete

    m, alpha = lti.split_delay(delay_s, fs_hz)
    h = 1.0 / fs_hz
    phi_p, taps_p = lti.discretize_foh(plant_fb, fs_hz=fs_hz, alpha=alpha)
    g_plus, g_zero, g_minus = taps_p.T
    c_p, d_p = plant_fb.c[0], float(plant_fb.d[0])
    gain = functools.reduce(
        lti.series,
        [
            lti.rational_ss(g.num, g.den)
            for g in (controller.pi.rational(), *(n.rational() for n in controller.notches))
        ],
    )
    nk = gain.n_states
    if nk:
        ak, bk, ck, dk, _ = cont2discrete((gain.a, gain.b[:, None], gain.c, gain.d[:, None]), h, method="bilinear")
        ak, bk, ck, dk = ak, bk[:, 0], ck[0], float(dk[0, 0])
    else:
        ak, bk, ck, dk = np.zeros((0, 0)), np.zeros(0), np.zeros(0), float(gain.d[0])
    npl, big_m = phi_p.shape[0], m + 1
    size = npl + nk + big_m
    zp, zk, zs = slice(0, npl), slice(npl, npl + nk), npl + nk  # blocks; slot j (u[k-j]) at zs + j - 1

    def slot(j: int) -> np.ndarray:
        row = np.zeros(size)
        row[zs + j - 1] = 1.0
        return row

    # the fed-back velocity y = c_y X + d_y u[k] (the hold's look-ahead and the delayed commands w[k], w[k-1])
    d_w, d_w1 = float(c_p @ g_plus) + (1.0 - alpha) * d_p, alpha * d_p
    c_y = np.zeros(size)
    c_y[zp] = c_p
    c_y += d_w1 * slot(m + 1)
    d_y = d_w if m == 0 else 0.0
    if m:
        c_y += d_w * slot(m)
    lead = 1.0 + dk * d_y
    if abs(lead) <= 1e-9 * max(1.0, abs(dk * d_y)):
        raise ParameterError(
            "the loop is not well posed: the controller's and the plant's feedthroughs give 1 + d_K d_P = 0",
            parameter="loop",
        )
    e_z = np.zeros(size)
    e_z[zk] = ck
    c_u = (e_z - dk * c_y) / lead
    c_e = -c_y - d_y * c_u
    a = np.zeros((size, size))
    a[zp, zp] = phi_p
    g_w = phi_p @ g_plus + g_zero  # ξ[k+1] = Φ ξ + g_w w[k] + g₋ w[k-1]
    a[zp] += np.outer(g_minus, slot(m + 1)) + (np.outer(g_w, c_u) if m == 0 else np.outer(g_w, slot(m)))
    a[zk, zk] = ak
    a[zk] += np.outer(bk, c_e)
    a[zs] += c_u  # u[k] moves into slot 1, the others shift
    for j in range(2, big_m + 1):
        a[zs + j - 1, zs + j - 2] = 1.0
    systems = []
    for d_u, d_ref in (
        ((dk if excite == "reference" else 1.0) / lead, 1.0 if excite == "reference" else 0.0),
        (-dk / lead, -1.0),
    ):  # the excitation, then the noise
        d_e = d_ref - d_y * d_u
        b = np.zeros(size)
        if m == 0:
            b[zp] = g_w * d_u
        b[zk] = bk * d_e
        b[zs] = d_u
        taps = np.column_stack([np.zeros(size), b, np.zeros(size)])
        systems.append((a, taps, c_u[None, :], d_u))
    return systems
