"""Topologies: connected by construction, the right shapes, seeded random graphs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from actorrl import topology as topo


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 16])
@pytest.mark.parametrize("name", topo.NAMES)
def test_every_named_topology_is_connected(name, n):
    graph = topo.resolve(name, n, seed=3)
    assert graph.n == n and len(graph.components()) == 1
    hops = graph.hops()
    assert (hops >= 0).all() and (np.diag(hops) == 0).all() and (hops == hops.T).all()


def test_shapes_and_diameters():
    assert len(topo.complete(6).edges) == 15 and topo.complete(6).diameter == 1
    assert len(topo.ring(8).edges) == 8 and topo.ring(8).diameter == 4
    assert len(topo.line(8).edges) == 7 and topo.line(8).diameter == 7
    assert topo.star(8).diameter == 2 and topo.star(8).neighbors[0] == tuple(range(1, 8))
    grid = topo.grid(12)
    assert grid.name == "grid 3x4" and len(grid.edges) == 17 and grid.diameter == 5
    regular = topo.random_regular(10, 3, seed=1)
    assert all(len(nb) == 3 for nb in regular.neighbors)


def test_spanning_tree_covers_every_peer_once():
    graph = topo.grid(16)
    parent, children = graph.spanning_tree(0)
    assert parent[0] == -1 and sum(len(c) for c in children) == 15
    for child, p in enumerate(parent):
        if p >= 0:
            assert child in children[p] and p in graph.neighbors[child]


@given(st.integers(2, 30), st.integers(0, 1000))
def test_random_graphs_are_seeded_and_connected(n, seed):
    a = topo.erdos_renyi(n, seed=seed)
    assert a == topo.erdos_renyi(n, seed=seed)
    assert len(a.components()) == 1


def test_bad_topologies_are_rejected():
    with pytest.raises(ValueError, match=r"components are \[0, 1\]; \[2\]"):
        topo.from_edges(3, [(0, 1)])
    with pytest.raises(ValueError, match="self-loop"):
        topo.from_edges(2, [(0, 0), (0, 1)])
    with pytest.raises(ValueError, match=r"outside 0\.\.1"):
        topo.from_edges(2, [(0, 5)])
    with pytest.raises(ValueError, match="n \\* degree even"):
        topo.random_regular(5, 3)
    with pytest.raises(ValueError, match="topology has 3 peers but agents=4"):
        topo.resolve(topo.ring(3), 4)
    assert topo.line(5).components_without({2}) == [[0, 1], [3, 4]]
