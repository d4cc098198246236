"""Nonlinear effects seen through describing functions (placeholder until the nonlinear models land)."""

from __future__ import annotations

__all__ = ["NONLINEAR_EFFECTS"]

NONLINEAR_EFFECTS: dict[str, type] = {}
