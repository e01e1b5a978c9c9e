"""The formation model of one spec, built once and shared by every stage of a run.

It holds what several stages need: the sensing-graph structure and its topological order
(Definition 2, leader-follower structure), the desired motion (one :class:`DesiredTrajectory`,
whose expression trajectories are compiled once), agents by id, and the per-follower data of the
error systems (neighbours, m_i, gains, desired relative positions p_ij*(0)).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..spec import Agent, Spec
from .graph import Structure, check_structure
from .trajectory import DesiredTrajectory


@dataclass(frozen=True)
class FollowerData:
    """Follower i of the error system [eq:states_f]: N_i, m_i, k_p_i, k_d_i and p_ij*(0)."""

    id: int
    neighbors: tuple[int, ...]
    kp: Fraction
    kd: Fraction
    desired_relative: tuple[tuple[float, float, float], ...]  # p_j*(0) - p_i*(0), j in N_i

    @property
    def m(self) -> int:
        return len(self.neighbors)


class Formation:
    """One spec's model: structure, motion and per-follower data (built once per run).

    Parameters
    ----------
    spec : Spec
        A validated formation spec.
    """

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.structure: Structure = check_structure(spec)
        self.by_id: dict[int, Agent] = {a.id: a for a in spec.agents}
        self.followers: tuple[Agent, ...] = tuple(a for a in spec.agents if not a.is_leader)
        self._traj: DesiredTrajectory | None = None
        self._p0: np.ndarray | None = None

    @property
    def traj(self) -> DesiredTrajectory:
        """The desired motion (built on first use: a spec whose graph fails has none)."""
        if self._traj is None:
            self._traj = DesiredTrajectory(self.spec)
        return self._traj

    def follower(self, agent_id: int) -> FollowerData:
        """Follower ``agent_id``'s data: N_i, gains and desired relative positions p_ij*(0)."""
        a = self.by_id[agent_id]
        if self._p0 is None:  # p*(0) of every agent, computed once
            self._p0 = self.traj.positions(np.zeros(1))[0]
        p0 = self._p0
        idx = self.traj.index
        rel = tuple(tuple(float(x) for x in (p0[idx[j]] - p0[idx[agent_id]])) for j in a.neighbors)
        return FollowerData(a.id, a.neighbors, a.kp, a.kd, rel)  # type: ignore[arg-type]

    @property
    def order(self) -> list[int]:
        """Agent ids in a topological order (leader first) when the structure is leader-follower."""
        return list(self.structure.order)


def as_formation(spec_or_model: Spec | Formation) -> Formation:
    """Accept either a spec or an already-built model (the model is then reused, not rebuilt)."""
    return spec_or_model if isinstance(spec_or_model, Formation) else Formation(spec_or_model)
