"""Shared test paths for guidance and the setpoint schemes."""

from __future__ import annotations

import numpy as np

from companion.guidance.vector_field import PathTable


def hairpin(gap_m: float = 240.0) -> PathTable:
    """North 400 m from the origin, a U-turn of radius ``gap_m`` / 2, and back south past the
    start, ``gap_m`` east of it (a detour loop whose way back passes where it began)."""
    up = np.stack([np.linspace(0.0, 400.0, 201), np.zeros(201)], axis=1)
    a = np.linspace(np.pi, 0.0, 190)[1:-1]
    turn = np.stack([400.0 + gap_m / 2 * np.sin(a), gap_m / 2 + gap_m / 2 * np.cos(a)], axis=1)
    down = np.stack([np.linspace(400.0, -200.0, 301), np.full(301, gap_m)], axis=1)
    return PathTable.from_points(np.concatenate([up, turn, down]))
