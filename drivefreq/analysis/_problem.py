"""The compiled residual and Jacobian of one fit (private): :class:`Problem`.

Built once per fit, from the parameter layout (:mod:`~drivefreq.analysis._params`)
and the prepared data (:func:`~drivefreq.analysis._engine.prepare`), it maps
the internal coordinates ``u`` (``ln θ`` or ``θ``) to the unit-variance
residual of :mod:`~drivefreq.analysis.fitting` and its Jacobian ``∂r/∂u`` as
whole-array numpy.

Precomputed per FRF (:class:`~drivefreq.analysis._kernels.Grid`): the
evaluation points ``s = 2πj f`` (the used lines, or the estimator stencil's
points around them), their powers ``1, s, s², s³``, the output's extra power
``s^n`` (an angle or acceleration of a native velocity), the measurement
chain's factor at every point (today the command hold), the stencil weights,
``1/ĥ`` and the weights ``w = √2/σ_log``; and a feature buffer into which the
blocks write.

The residual of line ``m`` is ``w_m [log|h_m/ĥ_m|, arg(h_m/ĥ_m)]`` with
``h_m = Σ_k a_mk c_mk H(s_mk)`` (stencil weights ``a``, chain ``c``, model
``H`` = the product of the blocks of :mod:`~drivefreq.analysis._kernels`), so
``∂ log h_m/∂u = Σ_k a_mk c_mk H_mk ∂log H_mk/∂u / h_m`` and
``∂ log H/∂u = Fᵀ M`` summed over the blocks; the rows of the Jacobian are
``w [Re, Im] (Fᵀ M)``, one real matrix product per FRF.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise
from typing import Any, Literal, overload

import numpy as np

from ..errors import FitError
from ..models.effects import TimeDelay
from ._kernel_nonlinear import Equivalent
from ._kernels import (
    BAD,
    DRIVES,
    RATIONAL_EFFECTS,
    UNEVALUABLE,
    Block,
    ClosedFormDrive,
    Delay,
    FactorEffect,
    Grid,
    RationalEffect,
    StateSpace,
)
from ._params import Layout

__all__: list[str] = []


class Problem:
    """Residual and Jacobian of one layout on prepared data (see the module docstring).

    Parameters
    ----------
    layout : Layout
    data : sequence of _Data
        From :func:`~drivefreq.analysis._engine.prepare`.

    Notes
    -----
    A problem keeps its buffers between evaluations (and the nonlinear
    block its last self-consistent solve): one fit, one thread.
    """

    def __init__(self, layout: Layout, data: Sequence[Any]) -> None:
        self.layout, self.data = layout, list(data)
        names = list(layout.values)
        self.index = {n: i for i, n in enumerate(names)}
        self.free_index = {n: i for i, n in enumerate(layout.free)}
        self.n_free = len(layout.free)
        self.theta0 = np.array([layout.values[n] for n in names], float)
        self.free_pos = np.array([self.index[n] for n in layout.free], int)
        self.log = np.array([layout.log[n] for n in layout.free], bool)
        self.lo, self.hi = layout.bounds_internal()
        try:
            probe = layout.build(layout.values)[0]
        except UNEVALUABLE:
            probe = None  # a structure that cannot be built at its start: every residual is BAD
        self.grids = [Grid(d, probe.channel(d.frf.output, d.frf.input) if probe else (0, 0, 0)) for d in self.data]
        self.n_rows = 2 * sum(g.n_lines for g in self.grids)
        self.blocks = self._blocks() if probe else None
        if self.blocks is not None:
            self._layout_features(self.blocks)

    def _blocks(self) -> list[Block]:
        info = self.layout.structure
        nonlinear = any(s.kind == "nonlinear" for s in self.layout.slots[1:])
        if nonlinear:
            blocks: list[Block] = [Equivalent(self)]
        elif info.build is None and info.cls in DRIVES:
            blocks = [ClosedFormDrive(self, info.cls)]
        else:
            blocks = [StateSpace(self)]
        for slot in self.layout.slots[1:]:
            if slot.kind != "linear":
                continue
            if slot.cls in RATIONAL_EFFECTS:
                blocks.append(RationalEffect(self, slot))
            elif slot.cls is TimeDelay:
                blocks.append(Delay(self, slot))
            else:
                blocks.append(FactorEffect(self, slot))
        return blocks

    def theta(self, u: np.ndarray) -> np.ndarray:
        """Every parameter's value (layout order) at internal coordinates ``u``."""
        theta = self.theta0.copy()
        theta[self.free_pos] = np.where(self.log, np.exp(np.where(self.log, u, 0.0)), u)
        return theta

    def _layout_features(self, blocks: list[Block]) -> None:
        """Per grid: the feature buffer (Σ widths × points), each block's rows in it, the ``M`` buffer and
        the features at the lines (Σ widths × lines; :meth:`_lines` replaces them when the grid has a stencil)."""
        self.features: list[np.ndarray] = []
        self.spans: list[list[tuple[int, int]]] = []
        self.coefs: list[np.ndarray] = []
        self.line_features: list[np.ndarray] = []
        for g in self.grids:
            widths = [b.width(g) for b in blocks]
            ends = np.cumsum([0, *widths])
            self.spans.append([(int(a), int(z)) for a, z in pairwise(ends)])
            self.features.append(np.zeros((int(ends[-1]), g.s.size), complex))
            self.coefs.append(np.zeros((int(ends[-1]), self.n_free)))
            self.line_features.append(np.zeros((int(ends[-1]), g.n_lines), complex))

    def _points(self, blocks: list[Block], u: np.ndarray, jac: bool) -> list[np.ndarray]:
        """Per FRF: the model times the chain at every point; with ``jac`` the features and ``M`` filled in.

        Features of a grid without a stencil carry the line weights ``w`` already.
        """
        theta = self.theta(u)
        dtheta = np.where(self.log, theta[self.free_pos], 1.0)
        hs = [g.chain for g in self.grids]
        for b, block in enumerate(blocks):
            sinks = (
                [
                    (f[span[b][0] : span[b][1]], g.w if g.weights is None else g.ones)
                    for g, f, span in zip(self.grids, self.features, self.spans)
                ]
                if jac
                else [None] * len(hs)
            )
            for k, part in enumerate(block.evaluate(theta, u, dtheta, jac, sinks)):
                if part is None:
                    continue
                hs[k] = hs[k] * part[0]
                if jac:
                    a, z = self.spans[k][b]
                    self.coefs[k][a:z] = part[1]
        return hs

    def _lines(self, blocks: list[Block], u: np.ndarray, jac: bool) -> list[np.ndarray]:
        """Per FRF: the model at the used lines (stencil applied; with ``jac``, its weighted features too)."""
        out = []
        for k, (g, h) in enumerate(zip(self.grids, self._points(blocks, u, jac))):
            if g.weights is not None:
                hk = h.reshape(g.n_lines, g.k) * g.weights
                h = hk.sum(axis=1)
                if jac:
                    f = self.features[k]
                    self.line_features[k] = np.einsum("lk,clk->cl", hk, f.reshape(-1, g.n_lines, g.k)) * (g.w / h)
            out.append(h)
        return out

    def responses(self, u: np.ndarray) -> list[np.ndarray]:
        """The model (with chain and stencil) at each FRF's lines; raises if it cannot be evaluated."""
        if self.blocks is None:
            raise FitError(f"the {self.layout.structure_name} model cannot be built at its start values")
        with np.errstate(all="ignore"):
            return self._lines(self.blocks, np.asarray(u, float), False)

    @overload
    def evaluate(self, u: np.ndarray, jac: Literal[True]) -> tuple[np.ndarray, np.ndarray]: ...

    @overload
    def evaluate(self, u: np.ndarray, jac: Literal[False]) -> tuple[np.ndarray, None]: ...

    def evaluate(self, u: np.ndarray, jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """(residual, Jacobian or None) at ``u``; ``BAD`` (and zero rows) where the model fails.

        The rows are, FRF after FRF, line after line, the line's log-magnitude and phase residual.
        """
        u = np.asarray(u, float)
        r = np.full(self.n_rows, BAD)
        jt = np.zeros((self.n_free, self.n_rows)) if jac else None  # the Jacobian's transpose
        if self.blocks is None:
            return r, None if jt is None else jt.T
        with np.errstate(all="ignore"):
            try:
                lines = self._lines(self.blocks, u, jac)
            except UNEVALUABLE:
                return r, None if jt is None else jt.T
            row = 0
            for k, (g, h) in enumerate(zip(self.grids, lines)):
                ratio = h * g.inv_h
                n = g.n_lines
                # log|·| and arg (principal value) are the parts of the complex log, at a fraction of its cost
                r[row : row + 2 * n : 2] = np.log(np.abs(ratio)) * g.w
                r[row + 1 : row + 2 * n : 2] = np.angle(ratio) * g.w
                if jt is not None:
                    # Mᵀ (w F) with F viewed as real: the columns are each line's (Re, Im) rows of the Jacobian
                    f = self.features[k] if g.weights is None else self.line_features[k]
                    jt[:, row : row + 2 * n] = self.coefs[k].T @ f.view(float)
                row += 2 * n
        bad = ~np.isfinite(r)
        r[bad] = BAD
        if jt is not None:
            jt[:, bad] = 0.0
            jt[~np.isfinite(jt)] = 0.0
        return r, None if jt is None else jt.T

    def residual(self, u: np.ndarray) -> np.ndarray:
        """Unit-variance residuals ``√2 [Re, Im] log(h_m/ĥ)/σ_log``: FRF after FRF, a line's two together."""
        return self.evaluate(u, False)[0]

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        """``∂ residual/∂u`` (rows × free parameters)."""
        return self.evaluate(u, True)[1]
