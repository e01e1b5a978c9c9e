"""Leader-follower structure checks (Definition [def:relaxedLFF], Section 3), with networkx.

The sensing graph has an edge (i, j) when agent i measures agent j (j in N_i).  A digraph has a
leader-follower structure when it is acyclic and has a directed spanning tree rooted at the
leader; it is *minimal* when every follower has one neighbor; it is *leader-first-follower*
(LFF, Trinh et al. 2019) when the first follower senses only the leader and every other
follower senses exactly two earlier agents.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..spec import Spec

if TYPE_CHECKING:  # networkx is imported where a graph is built: only for a bad graph here, so
    import networkx as nx  # that certify of a valid spec does not pay its import (issue #27)


@dataclass(frozen=True)
class Structure:
    """Result of the structure checks.  ``order`` lists the user's ids in a topological order
    (leader first) such that N_i is a subset of the earlier agents; ``problems`` is empty
    exactly when ``leader_follower`` is True."""

    leader_follower: bool
    minimal: bool
    lff: bool
    leader: int | None
    order: tuple[int, ...]
    problems: tuple[str, ...] = field(default=())

    @property
    def rank(self) -> dict[int, int]:
        """User id -> paper index (1 for the leader, 2 for the first follower, ...)."""
        return {aid: k + 1 for k, aid in enumerate(self.order)}


def sensing_graph(spec: Spec) -> nx.DiGraph:
    import networkx as nx

    g = nx.DiGraph()
    g.add_nodes_from(a.id for a in spec.agents)
    g.add_edges_from((a.id, j) for a in spec.agents for j in a.neighbors)
    return g


def _lexicographic_order(spec: Spec) -> tuple[int, ...] | None:
    """Kahn's algorithm with a min-heap on ids: the order of ``nx.lexicographical_topological_sort``
    on the reversed graph (j before i when i senses j), in O(E log n); None when there is a cycle."""
    import heapq

    pending = {a.id: len(set(a.neighbors)) for a in spec.agents}
    sensed_by: dict[int, list[int]] = {}
    for a in spec.agents:
        for j in set(a.neighbors):
            sensed_by.setdefault(j, []).append(a.id)
    heap = [aid for aid, k in pending.items() if k == 0]
    heapq.heapify(heap)
    order = []
    while heap:
        j = heapq.heappop(heap)
        order.append(j)
        for i in sensed_by.get(j, ()):
            pending[i] -= 1
            if pending[i] == 0:
                heapq.heappush(heap, i)
    return tuple(order) if len(order) == len(pending) else None


def check_structure(spec: Spec) -> Structure:
    """Run every structure check; never raises on a bad graph, reports it instead.  Linear in the
    number of edges (networkx only to name a cycle)."""
    problems: list[str] = []
    roots = sorted(a.id for a in spec.agents if a.is_leader)
    leader = roots[0] if roots else None
    if len(roots) > 1:
        problems.append(
            f"agents {', '.join(map(str, roots))} have no neighbors: only the leader may have none, "
            f"so there is no directed spanning tree rooted at one leader"
        )
    loops = sorted(a.id for a in spec.agents if a.id in a.neighbors)
    for n in loops:
        problems.append(f"agent {n} lists itself as a neighbor (self-loop)")
    order_or_none = None if loops else _lexicographic_order(spec)
    acyclic = order_or_none is not None
    if loops or not acyclic:
        import networkx as nx
    if loops:  # decide acyclicity without the self-loops, as before
        g = sensing_graph(spec)
        g.remove_edges_from((n, n) for n in loops)
        acyclic = nx.is_directed_acyclic_graph(g)
    if not acyclic:
        h = sensing_graph(spec)
        h.remove_edges_from((n, n) for n in loops)
        cycle = [u for u, _ in nx.find_cycle(h)]
        problems.append(
            "directed cycle "
            + " -> ".join(map(str, cycle + cycle[:1]))
            + " (the graph must be acyclic)"
        )
    if leader is not None:
        sensed_by: dict[int, list[int]] = {}
        for a in spec.agents:
            for j in a.neighbors:
                if j != a.id:
                    sensed_by.setdefault(j, []).append(a.id)
        reach = {leader}  # agents with a directed path to the leader
        stack = [leader]
        while stack:
            for i in sensed_by.get(stack.pop(), ()):
                if i not in reach:
                    reach.add(i)
                    stack.append(i)
        missing = sorted(a.id for a in spec.agents if a.id not in reach)
        if missing:
            problems.append(
                f"agents {', '.join(map(str, missing))} have no directed path to the leader {leader}"
            )
    order: tuple[int, ...] = order_or_none if (acyclic and not loops and order_or_none) else ()
    ok = not problems
    followers = [a for a in spec.agents if not a.is_leader]
    minimal = ok and all(a.m == 1 for a in followers)
    lff = False
    if ok:
        ms = sorted(a.m for a in followers)
        first = [a for a in followers if a.m == 1]
        lff = ms.count(1) == 1 and all(m == 2 for m in ms[1:]) and first[0].neighbors == (leader,)
    return Structure(ok, minimal, lff, leader, order, tuple(problems))
