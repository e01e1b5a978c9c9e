"""Leader-follower structure checks (Definition [def:relaxedLFF], Section 3), with networkx.

The sensing graph has an edge (i, j) when agent i measures agent j (j in N_i).  A digraph has a
leader-follower structure when it is acyclic and has a directed spanning tree rooted at the
leader; it is *minimal* when every follower has one neighbor; it is *leader-first-follower*
(LFF, Trinh et al. 2019) when the first follower senses only the leader and every other
follower senses exactly two earlier agents.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx

from ..spec import Spec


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
    g = nx.DiGraph()
    g.add_nodes_from(a.id for a in spec.agents)
    g.add_edges_from((a.id, j) for a in spec.agents for j in a.neighbors)
    return g


def check_structure(spec: Spec) -> Structure:
    """Run every structure check; never raises on a bad graph, reports it instead."""
    g = sensing_graph(spec)
    problems: list[str] = []
    roots = sorted(a.id for a in spec.agents if a.is_leader)
    leader = roots[0] if roots else None
    if len(roots) > 1:
        problems.append(
            f"agents {', '.join(map(str, roots))} have no neighbors: only the leader may have none, "
            f"so there is no directed spanning tree rooted at one leader"
        )
    loops = sorted(n for n in g.nodes if g.has_edge(n, n))
    for n in loops:
        problems.append(f"agent {n} lists itself as a neighbor (self-loop)")
    h = g.copy()
    h.remove_edges_from((n, n) for n in loops)
    acyclic = nx.is_directed_acyclic_graph(h)
    if not acyclic:
        cycle = [u for u, _ in nx.find_cycle(h)]
        problems.append(
            "directed cycle "
            + " -> ".join(map(str, cycle + cycle[:1]))
            + " (the graph must be acyclic)"
        )
    if leader is not None:
        reach = nx.ancestors(h, leader)  # agents with a directed path to the leader
        missing = sorted(set(h.nodes) - reach - {leader})
        if missing:
            problems.append(
                f"agents {', '.join(map(str, missing))} have no directed path to the leader {leader}"
            )
    order: tuple[int, ...] = ()
    if acyclic and not loops:
        # in the reversed graph an edge j -> i means "i senses j": j comes first.
        order = tuple(nx.lexicographical_topological_sort(h.reverse(copy=False), key=lambda n: n))
    ok = not problems
    followers = [a for a in spec.agents if not a.is_leader]
    minimal = ok and all(a.m == 1 for a in followers)
    lff = False
    if ok:
        ms = sorted(a.m for a in followers)
        first = [a for a in followers if a.m == 1]
        lff = ms.count(1) == 1 and all(m == 2 for m in ms[1:]) and first[0].neighbors == (leader,)
    return Structure(ok, minimal, lff, leader, order, tuple(problems))
