"""Bearings and projections (Section 2): g_ij = p_ij/||p_ij||, pi_y = I - y y^T = -[y]x [y]x.

All functions accept stacks: the last axis (or last two) is the vector (matrix) axis.
"""

from __future__ import annotations

import numpy as np


def skew(y: np.ndarray) -> np.ndarray:
    """[y]x, the matrix of the cross product y x (.)."""
    y = np.asarray(y, dtype=float)
    out = np.zeros(y.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -y[..., 2], y[..., 1]
    out[..., 1, 0], out[..., 1, 2] = y[..., 2], -y[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -y[..., 1], y[..., 0]
    return out


def proj(y: np.ndarray) -> np.ndarray:
    """pi_y = I - y y^T for unit y (stacked)."""
    y = np.asarray(y, dtype=float)
    return np.eye(3) - y[..., :, None] * y[..., None, :]


def bearing(p_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(g, ||p_rel||) for stacked relative positions p_ij = p_j - p_i."""
    p_rel = np.asarray(p_rel, dtype=float)
    norm = np.linalg.norm(p_rel, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = p_rel / norm[..., None]
    return g, norm


def rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """R = exp(angle [axis]x) by Rodrigues' formula, for unit axis and stacked angles."""
    a = np.asarray(axis, dtype=float)
    angle = np.asarray(angle, dtype=float)
    k = skew(a)
    c, s = np.cos(angle)[..., None, None], np.sin(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)
