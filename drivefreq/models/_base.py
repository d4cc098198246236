"""The shared interface of drivefreq's linear models (private).

A model is a frozen dataclass of physical parameters that also knows its
state-space matrices. :class:`LinearModel` turns those into everything else:
per-channel transfer functions, frequency responses as :class:`~drivefreq.FRF`,
python-control objects, DC gains and modes. Subclasses provide

- ``inputs`` / ``outputs`` — quantity names of the columns of B and rows of C;
- ``_abcd()`` — ``(A, B, C, D)`` as float arrays;
- optionally ``_rational_native(i_out, i_in)`` — a closed-form transfer
  function for a native channel (otherwise computed from A, B, C, D);
- ``modes()``.

Outputs that differ from a native output by a derivative (``motor-angle`` from
``motor-velocity``) are served by multiplying with ``s^n``.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from ..frf import FRF
from ..lti import Mode, Rational, available_outputs, output_row, ss_response, ss_to_rational
from ..notation import FactoredTF, factor

__all__: list[str] = []


class LinearModel:
    """Mixin giving a state-space model its transfer functions and responses."""

    inputs: ClassVar[tuple[str, ...]] = ()
    outputs: ClassVar[tuple[str, ...]] = ()
    #: Names of the state variables (for python-control), same order as A.
    states: ClassVar[tuple[str, ...]] = ()
    #: Short name of the model structure (``two-inertia``, ...).
    structure: ClassVar[str] = ""

    # -- to be provided -------------------------------------------------
    def _abcd(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def _rational_native(self, i_out: int, i_in: int) -> Rational:
        a, b, c, d = self.matrices
        return ss_to_rational(a, b[:, i_in], c[i_out, :], d[i_out, i_in]).minreal()

    def modes(self) -> tuple[Mode, ...]:  # pragma: no cover
        raise NotImplementedError

    # -- derived -------------------------------------------------------
    @cached_property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """State-space matrices ``(A, B, C, D)`` (read-only float arrays, SI units)."""
        a, b, c, d = (np.array(m, dtype=float) for m in self._abcd())
        for m in (a, b, c, d):
            m.setflags(write=False)
        return a, b, c, d

    def channel(self, output: str, input: str) -> tuple[int, int, int]:
        """``(row, column, order)``: the channel is the ``order``-th derivative of native output ``row``
        for input ``column`` (:func:`drivefreq.lti.output_row`).

        Raises
        ------
        ParameterError
            *input* is not an input of the model, or no native output serves *output*.
        """
        if input not in self.inputs:
            raise ParameterError(
                f"input={input!r} is not an input of the {self.structure} model; use one of {', '.join(self.inputs)}"
            )
        i, n = output_row(self.outputs, output, owner=f"{self.structure} model")
        return i, self.inputs.index(input), n

    @property
    def closed_form(self) -> bool:
        """Whether :meth:`rational` evaluates a closed form of the model rather than one computed from A, B, C, D."""
        return type(self)._rational_native is not LinearModel._rational_native

    def available_outputs(self) -> tuple[str, ...]:
        """Native outputs plus their angle/velocity/acceleration relatives."""
        return available_outputs(self.outputs)

    def rational(self, output: str, input: str) -> Rational:
        """Transfer function of one channel as polynomials (no python-control needed)."""
        i, j, n = self.channel(output, input)
        g = self._rational_native(i, j)
        if n == 0:
            return g
        # g is already a valid Rational: multiplying by s^n keeps it valid (no re-validation in the fit's loop)
        make = Rational.unchecked if g.num[0] != 0.0 else Rational
        if n > 0:
            return make(np.polymul(g.num, np.r_[1.0, np.zeros(n)]), g.den)
        return make(g.num, np.polymul(g.den, np.r_[1.0, np.zeros(-n)]))

    def transfer_function(self, output: str, input: str) -> Any:
        """One channel as a :class:`control.TransferFunction` (SI units, s in rad/s)."""
        return self.rational(output, input).to_control(input=input, output=output)

    def factored(self, output: str, input: str) -> FactoredTF:
        """One channel in the paper's ``K(a)[z,w]`` notation (:mod:`drivefreq.notation`)."""
        return factor(self.rational(output, input))

    def state_space(self) -> Any:
        """The MIMO model as a :class:`control.StateSpace` with named signals."""
        import control

        a, b, c, d = self.matrices
        return control.ss(
            a,
            b,
            c,
            d,
            inputs=list(self.inputs),
            outputs=list(self.outputs),
            states=list(self.states) or None,
            name=self.structure,
        )

    def response(self, f_hz: Any) -> np.ndarray:
        """Native MIMO response, shape ``(n_outputs, n_inputs, n_f)``."""
        f = v.frequencies_hz("f_hz", f_hz)
        return ss_response(*self.matrices, 2j * np.pi * f)

    def frequency_response(self, f_hz: Any, *, output: str, input: str = "current") -> FRF:
        """Response of one channel at ``f_hz`` as an :class:`~drivefreq.FRF`.

        Parameters
        ----------
        f_hz : array_like
            Frequencies in Hz (>= 0, strictly increasing).
        output : str
            Output quantity, e.g. ``"motor-velocity"`` or ``"motor-angle"``.
        input : str
            Input quantity, default ``"current"``.
        """
        f = v.frequencies_hz("f_hz", f_hz)
        i, j, n = self.channel(output, input)
        s = 2j * np.pi * f
        if n < 0 and np.any(f == 0):
            raise ParameterError(f"output={output!r} integrates {self.outputs[i]!r}: f_hz must not contain 0")
        h = ss_response(*self.matrices, s)[i, j, :] * s**n
        return FRF(f_hz=f, h=h, input=input, output=output, metadata={"source": f"model:{self.structure}"})

    def dc_gain(self, output: str, input: str = "current") -> float:
        """Static gain of a channel (``inf`` if it integrates)."""
        return self.rational(output, input).dc_gain

    def poles(self) -> np.ndarray:
        """Eigenvalues of A in rad/s, sorted by magnitude."""
        p = np.linalg.eigvals(self.matrices[0])
        return p[np.argsort(np.abs(p), kind="stable")]

    def mode(self, name: str) -> Mode:
        """The mode called *name* (``torsional``, ``sway``, ...)."""
        for m in self.modes():
            if m.name == name:
                return m
        raise ParameterError(
            f"the {self.structure} model has no mode {name!r}; it has {', '.join(m.name for m in self.modes())}"
        )
