"""The navigation graph as the agent has observed it, and shortest distances over it.

``d_G(v_t, v)`` in the BD-MCTS score (paper eq. 12, ``eq:bd_score``) is "the shortest path length in
graph G". The agent only knows the edges it has seen (ARCHITECTURE §2, ``d_G`` row): each visited
waypoint reveals edges to its navigable candidates, with metre weights. :class:`KnownGraph` holds
those edges and answers single-source shortest distances (Dijkstra) and shortest paths — the one
place the agent's routes are computed (the search's ``d_G`` and the moves along known edges alike).

Reuse between steps: distances are cached per source. Observed graphs only ever *gain* edges (or a
shorter weight for a known pair), which can only shorten distances, so a cached table is repaired in
place by relaxing from the endpoints of the new edges instead of being recomputed from scratch.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Mapping, Sequence
from types import MappingProxyType

from profocus_graph.errors import SearchError

__all__ = ["KnownGraph"]

Edge = tuple[str, str, float]


class KnownGraph:
    """Undirected graph of observed edges; ``distances_from`` is Dijkstra with a per-source cache.

    Args:
        max_cached_sources: how many sources keep a distance table (least recently used is dropped).
            The agent asks from its current waypoint, which changes each step; a few tables cover
            returning to a recent waypoint without holding one table per visited node.
    """

    __slots__ = ("_adj", "_cache", "_max_cached")

    def __init__(self, *, max_cached_sources: int = 4) -> None:
        self._adj: dict[str, dict[str, float]] = {}
        self._cache: dict[str, dict[str, float]] = {}
        self._max_cached = max(0, int(max_cached_sources))

    @classmethod
    def from_edges(cls, edges: Iterable[Sequence[object]], *, max_cached_sources: int = 4) -> KnownGraph:
        """A graph holding ``edges``, each ``(a, b, metres)`` (lists from JSON state work too)."""
        graph = cls(max_cached_sources=max_cached_sources)
        graph.add_edges(edges)
        return graph

    def add_edges(self, edges: Iterable[Sequence[object]]) -> int:
        """Add undirected edges ``(a, b, metres)``; returns how many changed the graph.

        A pair seen again keeps the shorter weight (the same edge observed from both ends may carry
        slightly different rounding). Self-loops are ignored: they never shorten a path.
        """
        changed: list[Edge] = []
        for i, edge in enumerate(edges):
            a, b, w = _check_edge(i, edge)
            if a == b:
                self._adj.setdefault(a, {})
                continue
            nbrs = self._adj.get(a)
            if nbrs is None:
                nbrs = self._adj[a] = {}
            elif b in nbrs and nbrs[b] <= w:
                continue
            nbrs[b] = w
            self._adj.setdefault(b, {})[a] = w
            changed.append((a, b, w))
        if changed:
            for dist in self._cache.values():
                self._repair(dist, changed)
        return len(changed)

    def __contains__(self, node: object) -> bool:
        return node in self._adj

    def __len__(self) -> int:
        return len(self._adj)

    def neighbours(self, node: str) -> Mapping[str, float]:
        """The observed neighbours of ``node`` with their metre weights (empty if unknown)."""
        return MappingProxyType(self._adj.get(node, {}))

    def edges(self) -> list[list[object]]:
        """Every edge once as ``[a, b, metres]`` with ``a < b``, sorted: plain data for state."""
        return sorted([a, b, w] for a, nbrs in self._adj.items() for b, w in nbrs.items() if a < b)

    def hops(self, a: str, b: str) -> int | None:
        """Fewest observed edges from ``a`` to ``b`` (breadth first); None when no observed path joins them.

        An upper bound of the true graph's count: the true graph may join them by edges not yet observed.
        """
        return self.hops_from(a).get(b)

    def hops_from(self, source: str) -> dict[str, int]:
        """Fewest observed edges from ``source`` to every node reachable over observed edges
        (breadth first; ``source`` itself at 0). Each count is an upper bound of the true graph's."""
        out, frontier = {source: 0}, [source]
        while frontier:
            nxt = []
            for v in frontier:
                for u in self._adj.get(v, {}):
                    if u not in out:
                        out[u] = out[v] + 1
                        nxt.append(u)
            frontier = nxt
        return out

    def distances_from(self, source: str) -> Mapping[str, float]:
        """Shortest metres from ``source`` to every node reachable over observed edges.

        Nodes that cannot be reached are absent (not ``inf``). A source the graph has never seen
        reaches only itself, at 0. The mapping is a read-only view: ask again after ``add_edges``
        (cheap, since a cached table is repaired rather than recomputed).
        """
        dist = self._cache.pop(source, None)  # pop + reinsert keeps the dict in LRU order
        if dist is None:
            dist = {source: 0.0}
            if source in self._adj:
                self._relax(dist, [(0.0, source)])
        if self._max_cached:
            self._cache[source] = dist
            while len(self._cache) > self._max_cached:
                del self._cache[next(iter(self._cache))]
        return MappingProxyType(dist)

    def distance(self, a: str, b: str) -> float:
        """Shortest metres from ``a`` to ``b``; ``math.inf`` when no observed path joins them."""
        return self.distances_from(a).get(b, math.inf)

    def path(self, a: str, b: str) -> tuple[str, ...]:
        """A shortest path ``(a, …, b)`` over observed edges; :class:`SearchError` if none joins them.

        Ties between equally short paths go to the one found first, exploring neighbours in the
        order their edges were observed (so the route is reproducible from the state's edge list).
        """
        if a == b:
            return (a,)
        seen: dict[str, float] = {a: 0.0}
        parent: dict[str, str] = {}
        done: set[str] = set()
        order = 0
        heap: list[tuple[float, int, str]] = [(0.0, order, a)]
        while heap:
            d, _, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == b:
                break
            for v, w in self._adj.get(u, {}).items():
                nd = d + w
                if v not in done and nd < seen.get(v, math.inf):
                    seen[v] = nd
                    parent[v] = u
                    order += 1
                    heapq.heappush(heap, (nd, order, v))
        if b not in done:
            raise SearchError(f"no observed path from {a!r} to {b!r}")
        route = [b]
        while route[-1] != a:
            route.append(parent[route[-1]])
        return tuple(reversed(route))

    def _repair(self, dist: dict[str, float], changed: list[Edge]) -> None:
        # Edge insertions only shorten paths: seed Dijkstra with every endpoint the new edge improves.
        seeds: list[tuple[float, str]] = []
        for a, b, w in changed:
            for x, y in ((a, b), (b, a)):
                dx = dist.get(x)
                if dx is not None and dx + w < dist.get(y, math.inf):
                    dist[y] = dx + w
                    seeds.append((dx + w, y))
        if seeds:
            heapq.heapify(seeds)
            self._relax(dist, seeds)

    def _relax(self, dist: dict[str, float], heap: list[tuple[float, str]]) -> None:
        adj = self._adj
        push, pop = heapq.heappush, heapq.heappop
        while heap:
            d, u = pop(heap)
            if d > dist[u]:
                continue  # stale heap entry
            for v, w in adj[u].items():
                nd = d + w
                if nd < dist.get(v, math.inf):
                    dist[v] = nd
                    # A node whose only edge leads back to the settled u is final now and relaxes
                    # nothing: skip the heap. Most frontier waypoints are such dead ends (they are
                    # only ever seen from one visited waypoint), so this removes most heap traffic.
                    if len(adj[v]) > 1:
                        push(heap, (nd, v))


def _check_edge(i: int, edge: Sequence[object]) -> Edge:
    try:
        a, b, w = edge
    except (TypeError, ValueError):
        raise SearchError(f"known edge {i}: {edge!r} is not a triple [a, b, metres]") from None
    if not isinstance(a, str) or not isinstance(b, str):
        raise SearchError(f"known edge {i}: {edge!r} needs viewpoint ids as strings")
    if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w < 0:
        raise SearchError(f"known edge {i}: {edge!r} needs a finite, non-negative length in metres")
    return a, b, float(w)
