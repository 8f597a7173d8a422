"""Communication topology of the consensus law (paper §5.2): U1 tracks the leader, U2…UN
track U1, plus neighbours within the communication range."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uav_env.config import ControllerConfig
from uav_env.control.forces import consensus_force, consensus_force_slots
from uav_env.control.topology import adjacency, leader_weights, paper_topology, slot_weights
from uav_env.task.observation import nearest_neighbours

CFG = dataclasses.replace(ControllerConfig(), k1f=1.0, k2f=1.5)
# paper Table 5 start: U1 (2,30,5), U2 (2,32,5), U3 (2,28,5), U4 (2,34,5), U5 (2,26,5)
TABLE5 = np.array([[2, 30, 5], [2, 32, 5], [2, 28, 5], [2, 34, 5], [2, 26, 5]], dtype=float)


def test_leader_weights() -> None:
    np.testing.assert_array_equal(leader_weights(5), [1, 0, 0, 0, 0])
    np.testing.assert_array_equal(leader_weights(1), [1])
    np.testing.assert_array_equal(leader_weights(3, all_followers=True), [1, 1, 1])
    for bad in (0, -1, 2.0, True):
        with pytest.raises(ValueError, match="n: expected an integer"):
            leader_weights(bad)  # type: ignore[arg-type]


def test_adjacency_of_table5_by_hand() -> None:
    # all within 10 m: U1's row is empty, every other row links U1 and every other follower
    a = adjacency(TABLE5, 10.0)
    want = np.ones((5, 5)) - np.eye(5)
    want[0] = 0.0
    np.testing.assert_array_equal(a, want)
    # within 2.5 m only the 2 m pairs of followers: U2–U4 and U3–U5; U1 links stay
    a = adjacency(TABLE5, 2.5)
    want = np.zeros((5, 5))
    want[1:, 0] = 1.0
    want[1, 3] = want[3, 1] = want[2, 4] = want[4, 2] = 1.0
    np.testing.assert_array_equal(a, want)
    # the pure chain
    chain = adjacency(TABLE5, 10.0, include_neighbours=False)
    want = np.zeros((5, 5))
    want[1:, 0] = 1.0
    np.testing.assert_array_equal(chain, want)


def test_adjacency_links_a_pair_exactly_at_r_comm() -> None:
    p = np.array([[50.0, 0, 0], [0.0, 0, 0], [0.0, 0, 10.0]])
    assert adjacency(p, 10.0)[1, 2] == 1.0
    assert adjacency(p, float(np.nextafter(10.0, 0.0)))[1, 2] == 0.0
    assert adjacency(p, 1.0)[1, 0] == 1.0  # the U1 link is designed, not range-limited


def test_u3_with_only_u1_as_neighbour() -> None:
    # U3 alone, far from U2, U4, U5, with a 1 m error; U1 on station
    p = TABLE5.copy()
    p[2] = [2.0, -30.0, 5.0]
    topo = paper_topology(p, 10.0)
    np.testing.assert_array_equal(topo.adjacency[2], [1, 0, 0, 0, 0])
    e_p = np.zeros((5, 3))
    e_p[2] = [1.0, 0.0, 0.0]
    f = consensus_force(e_p, np.zeros((5, 3)), topo.adjacency, topo.h, CFG)
    # −k1f (e_3 − e_1) = −1.0 (the old scalar a_i0 = 1 on every follower gave −2.0)
    np.testing.assert_allclose(f[2], [-CFG.k1f * 1.0, 0.0, 0.0])
    np.testing.assert_array_equal(np.delete(f, 2, axis=0), 0.0)  # U1 tracks the leader only
    e_p[0] = [0.0, 2.0, 0.0]  # U1 off station: U1 tracks the leader, U3 tracks U1
    f = consensus_force(e_p, np.zeros((5, 3)), topo.adjacency, topo.h, CFG)
    np.testing.assert_allclose(f[0], [0.0, -2.0, 0.0])
    np.testing.assert_allclose(f[2], [-1.0, 2.0, 0.0])


@pytest.mark.parametrize("seed", range(4))
def test_slot_weights_give_the_all_pairs_law(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 8))
    p = rng.uniform(0, 12, size=(n, 3))
    e_p, e_v = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    topo = paper_topology(p, 6.0)
    want = consensus_force(e_p, e_v, topo.adjacency, topo.h, CFG)
    # every other UAV in a slot (nearest first), plus an empty slot: the per-agent form
    index, valid = nearest_neighbours(p, np.ones(n, dtype=bool), n, 1e9)
    w = slot_weights(topo.adjacency, index, valid)
    assert np.all(w[~valid] == 0.0)
    got = consensus_force_slots(e_p, e_v, e_p[index], e_v[index], w, topo.h, CFG)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_topology_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="p: expected shape"):
        adjacency(np.zeros(3), 10.0)
    with pytest.raises(ValueError, match="p: contains NaN"):
        adjacency(np.array([[0.0, np.nan, 0.0]]), 10.0)
    with pytest.raises(ValueError, match="r_comm"):
        adjacency(TABLE5, 0.0)
    a, idx, ok = np.zeros((3, 3)), np.zeros((3, 2), dtype=np.int64), np.ones((3, 2), dtype=bool)
    with pytest.raises(ValueError, match="adjacency: expected shape"):
        slot_weights(np.zeros((3, 2)), idx, ok)
    with pytest.raises(ValueError, match="adjacency: weights"):
        slot_weights(-np.ones((3, 3)), idx, ok)
    with pytest.raises(ValueError, match="index: expected an integer"):
        slot_weights(a, idx.astype(float), ok)
    with pytest.raises(ValueError, match="valid: expected a bool"):
        slot_weights(a, idx, ok.astype(int))
    with pytest.raises(ValueError, match="index: valid slots"):
        slot_weights(a, idx + 3, ok)
    np.testing.assert_array_equal(slot_weights(a, idx + 3, ~ok), 0.0)  # ignored where empty
