"""Test helpers: one tolerance helper with a message that shows both values."""

from __future__ import annotations

import numpy as np


def assert_close(
    actual, expected, *, rtol: float = 1e-9, atol: float = 1e-12, what: str = "value"
) -> None:
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    if not np.allclose(a, e, rtol=rtol, atol=atol):
        diff = np.max(np.abs(a - e))
        raise AssertionError(
            f"{what}: got {a!r}, expected {e!r} (max |diff| {diff:.3g}, rtol {rtol}, atol {atol})"
        )


PAPER_PYRAMID_AGENT2 = """
[[agent]]
id = 1
desired = [0, 0, 0]

[[agent]]
id = 2
neighbors = [1]
kp = {kp}
kd = {kd}
desired = [0, 1, 0]
position = {position}
velocity = {velocity}
"""


def two_agent_spec(
    kp="3.0",
    kd="10.0",
    rate="0.4",
    extra_motion="",
    position="[-1, 2, 1]",
    velocity="[0, 1, 0]",
    name="two",
) -> str:
    """Leader at the origin and one follower (desired [0, 1, 0]) as TOML text."""
    return (
        f'name = "{name}"\n[motion]\nrotation = {{ axis = [0, 0, 1], rate = {rate} }}\n{extra_motion}\n'
        + PAPER_PYRAMID_AGENT2.format(kp=kp, kd=kd, position=position, velocity=velocity)
    )
