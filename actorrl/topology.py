"""Network topologies for gossip mode: connected undirected graphs over the peers.

``simulate(mode="gossip", topology=...)`` takes a name (``"complete"``, ``"ring"``,
``"line"``, ``"star"``, ``"grid"``, ``"erdos-renyi"``, ``"random-regular"``), an edge
list, or a :class:`Topology` from the constructors here. A disconnected graph is
rejected with an error naming its components.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

NAMES = ("complete", "ring", "line", "star", "grid", "erdos-renyi", "random-regular")


@dataclass(frozen=True)
class Topology:
    """An undirected simple graph on peers ``0..n-1`` (validated: connected, no loops)."""

    n: int
    edges: tuple[tuple[int, int], ...]
    name: str = "custom"
    neighbors: tuple[tuple[int, ...], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.n < 1:
            raise ValueError(f"a topology needs at least one peer, got n={self.n}")
        clean = set()
        for edge in self.edges:
            u, v = (int(x) for x in edge)
            if not (0 <= u < self.n and 0 <= v < self.n):
                raise ValueError(f"edge {edge} names a peer outside 0..{self.n - 1}")
            if u == v:
                raise ValueError(f"edge {edge} is a self-loop: connect two different peers")
            clean.add((min(u, v), max(u, v)))
        adjacency: list[list[int]] = [[] for _ in range(self.n)]
        for u, v in sorted(clean):
            adjacency[u].append(v)
            adjacency[v].append(u)
        object.__setattr__(self, "edges", tuple(sorted(clean)))
        object.__setattr__(self, "neighbors", tuple(tuple(sorted(a)) for a in adjacency))
        components = self.components()
        if len(components) > 1:
            listed = "; ".join(str(list(c)) for c in components)
            raise ValueError(
                f"topology {self.name!r} is not connected: its components are {listed}. "
                "Add edges so that every peer can reach every other"
            )

    def components(self) -> list[list[int]]:
        """Connected components, each sorted, in order of their smallest peer."""
        seen = [False] * self.n
        out = []
        for start in range(self.n):
            if not seen[start]:
                comp = []
                queue = deque([start])
                seen[start] = True
                while queue:
                    u = queue.popleft()
                    comp.append(u)
                    for v in self.neighbors[u]:
                        if not seen[v]:
                            seen[v] = True
                            queue.append(v)
                out.append(sorted(comp))
        return out

    def components_without(self, removed: set[int]) -> list[list[int]]:
        """Connected components of the peers left when ``removed`` are taken out."""
        left = [i for i in range(self.n) if i not in removed]
        seen = set(removed)
        out = []
        for start in left:
            if start in seen:
                continue
            comp, queue = [], deque([start])
            seen.add(start)
            while queue:
                u = queue.popleft()
                comp.append(u)
                for v in self.neighbors[u]:
                    if v not in seen:
                        seen.add(v)
                        queue.append(v)
            out.append(sorted(comp))
        return out

    def hops(self) -> np.ndarray:
        """``(n, n)`` hop distances (breadth-first search from every peer)."""
        dist = np.full((self.n, self.n), -1, dtype=np.int64)
        for source in range(self.n):
            dist[source, source] = 0
            queue = deque([source])
            while queue:
                u = queue.popleft()
                for v in self.neighbors[u]:
                    if dist[source, v] < 0:
                        dist[source, v] = dist[source, u] + 1
                        queue.append(v)
        return dist

    def spanning_tree(self, root: int = 0) -> tuple[list[int], list[list[int]]]:
        """A breadth-first spanning tree: ``(parent, children)``; the root's parent is -1."""
        parent = [-2] * self.n
        parent[root] = -1
        children: list[list[int]] = [[] for _ in range(self.n)]
        queue = deque([root])
        while queue:
            u = queue.popleft()
            for v in self.neighbors[u]:
                if parent[v] == -2:
                    parent[v] = u
                    children[u].append(v)
                    queue.append(v)
        return parent, children

    @property
    def diameter(self) -> int:
        return int(self.hops().max())


def complete(n: int) -> Topology:
    return Topology(n, tuple((u, v) for u in range(n) for v in range(u + 1, n)), "complete")


def ring(n: int) -> Topology:
    """A cycle (for n <= 2 the cycle degenerates to a line)."""
    if n <= 2:
        return Topology(n, tuple((i, i + 1) for i in range(n - 1)), "ring")
    return Topology(n, tuple((i, (i + 1) % n) for i in range(n)), "ring")


def line(n: int) -> Topology:
    return Topology(n, tuple((i, i + 1) for i in range(n - 1)), "line")


def star(n: int) -> Topology:
    return Topology(n, tuple((0, i) for i in range(1, n)), "star")


def grid(n: int) -> Topology:
    """A rows x cols grid with rows the largest divisor of ``n`` not above sqrt(n)."""
    rows = max(d for d in range(1, math.isqrt(n) + 1) if n % d == 0)
    cols = n // rows
    edges = []
    for r in range(rows):
        for c in range(cols):
            i = r * cols + c
            if c + 1 < cols:
                edges.append((i, i + 1))
            if r + 1 < rows:
                edges.append((i, i + cols))
    return Topology(n, tuple(edges), f"grid {rows}x{cols}")


def erdos_renyi(n: int, p: float | None = None, seed: int = 0,
                max_attempts: int = 1000) -> Topology:
    """A seeded G(n, p) graph, redrawn until connected (``p`` defaults to 2 ln(n) / n)."""
    if p is None:
        p = min(1.0, 2.0 * math.log(max(n, 2)) / max(n, 1))
    if not 0.0 < p <= 1.0:
        raise ValueError(f"erdos_renyi needs 0 < p <= 1, got p={p!r}")
    rng = np.random.default_rng(seed)
    pairs = [(u, v) for u in range(n) for v in range(u + 1, n)]
    for _ in range(max_attempts):
        keep = rng.random(len(pairs)) < p
        edges = tuple(e for e, k in zip(pairs, keep, strict=True) if k)
        if _connected(n, edges):
            return Topology(n, edges, f"erdos-renyi p={p:.3g}")
    raise ValueError(
        f"no connected G({n}, {p:.3g}) graph in {max_attempts} draws: raise p "
        f"(ln(n)/n = {math.log(max(n, 2)) / n:.3g} is the connectivity threshold)"
    )


def random_regular(n: int, degree: int = 3, seed: int = 0,
                   max_attempts: int = 1000) -> Topology:
    """A seeded connected random ``degree``-regular graph (pairing model with rejection)."""
    if not 1 <= degree < n or (n * degree) % 2:
        raise ValueError(
            f"random_regular needs 1 <= degree < n and n * degree even, got n={n}, "
            f"degree={degree}"
        )
    rng = np.random.default_rng(seed)
    for _ in range(max_attempts):
        stubs = rng.permutation(np.repeat(np.arange(n), degree)).reshape(-1, 2)
        edges = {(int(min(u, v)), int(max(u, v))) for u, v in stubs}
        if len(edges) == len(stubs) and all(u != v for u, v in edges) and _connected(n, edges):
            return Topology(n, tuple(sorted(edges)), f"random-regular d={degree}")
    raise ValueError(f"no connected simple {degree}-regular graph on {n} peers found in "
                     f"{max_attempts} draws: try another degree")


def from_edges(n: int, edges: Iterable[Sequence[int]]) -> Topology:
    return Topology(n, tuple((u, v) for u, v in edges), "edges")


def resolve(spec: object, n: int, seed: int = 0) -> Topology:
    """The topology meant by ``simulate``'s ``topology`` argument for ``n`` peers."""
    if spec is None:
        spec = "complete"
    if isinstance(spec, Topology):
        if spec.n != n:
            raise ValueError(f"topology has {spec.n} peers but agents={n}")
        return spec
    if isinstance(spec, str):
        builders = {"complete": complete, "ring": ring, "line": line, "star": star,
                    "grid": grid, "erdos-renyi": lambda k: erdos_renyi(k, seed=seed),
                    "random-regular": lambda k: (
                        random_regular(k, _default_degree(k), seed=seed) if k > 1
                        else Topology(k, (), "random-regular")
                    )}
        if spec not in builders:
            raise ValueError(f"topology must be one of {', '.join(NAMES)}, an edge list or "
                             f"a Topology; got {spec!r}")
        return builders[spec](n)
    if isinstance(spec, Sequence | np.ndarray):
        return from_edges(n, spec)
    raise ValueError(f"topology must be a name, an edge list or a Topology; got {spec!r}")


def _default_degree(n: int) -> int:
    """3, or 4 where ``3 n`` is odd, or ``n - 1`` for tiny graphs (then complete)."""
    if n <= 4:
        return n - 1
    return 3 if n % 2 == 0 else 4


def _connected(n: int, edges: Iterable[tuple[int, int]]) -> bool:
    parent = list(range(n))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for u, v in edges:
        parent[find(u)] = find(v)
    return len({find(x) for x in range(n)}) == 1
