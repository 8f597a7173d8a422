"""Tree storage for the RRT* family: preallocated numpy arrays and vectorised neighbour search.

Nodes live in structure-of-arrays form (one contiguous array per coordinate). The squared
distance to every searchable node is ``‖a‖² − 2 a·q + ‖q‖²`` with ``‖a‖²`` kept per node: one
matrix-vector product, 5.5 µs at 3000 nodes against 9.5 µs for the three-pass difference
(the rounding, ~1e-11 m² on a 150 m map, is clipped at 0). Capacity doubles when full.
Each node keeps its parent, cost-to-come and a list of children, so a rewire can push its
cost change down the subtree without scanning the whole tree.

Nodes can be *retired* (module D of DASRRT*): they stay in the tree, so paths through them
remain valid, but nearest / near searches no longer see them. The searchable ("active") nodes
are kept in their own compact arrays, rebuilt only when nodes are retired, so retiring really
does make later searches cheaper.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


class Tree:
    """A rooted tree of 3-D points with costs-to-come.

    Attributes:
        n: number of nodes stored (live and retired).
        xyz: (3, capacity) node positions, m, one row per coordinate (valid up to ``n``).
        parent: (capacity,) parent index per node, -1 for the root (valid up to ``n``).
        cost: (capacity,) cost-to-come per node, m (valid up to ``n``).
        live: (capacity,) whether the node is searchable (valid up to ``n``).
        clearance: (capacity,) cached obstacle clearance per node, m (NaN = not computed).
        children: children indices per node.
    """

    def __init__(self, root: npt.ArrayLike, capacity: int = 1024) -> None:
        """Create a tree holding only ``root``.

        Args:
            root: (3,) root position, m.
            capacity: initial number of preallocated node slots (≥ 1).

        Raises:
            ValueError: ``root`` is not a finite (3,) vector or ``capacity`` < 1.
        """
        q = np.asarray(root, dtype=np.float64)
        if q.shape != (3,) or not np.all(np.isfinite(q)):
            raise ValueError(f"tree root: expected a finite (3,) vector, got {q.tolist()}")
        if capacity < 1:
            raise ValueError(f"tree capacity: must be ≥ 1, got {capacity}")
        self.xyz = np.zeros((3, capacity))
        self.parent: IntArray = np.full(capacity, -1, dtype=np.int64)
        self.cost: FloatArray = np.zeros(capacity)
        self.live: BoolArray = np.zeros(capacity, dtype=bool)
        self.clearance: FloatArray = np.full(capacity, np.nan)
        self.children: list[list[int]] = []
        self.n = 0
        # compact copy of the active (live) nodes for searches
        self._act_xyz = np.zeros((3, capacity))
        self._act_sq = np.zeros(capacity)  # ‖a‖² of each active node, m²
        self._act_idx: IntArray = np.zeros(capacity, dtype=np.int64)
        self._n_act = 0
        self.add(q, -1, 0.0)

    # ----------------------------------------------------------------------------------------
    # storage
    # ----------------------------------------------------------------------------------------

    @property
    def capacity(self) -> int:
        """Number of preallocated node slots."""
        return int(self.parent.shape[0])

    @property
    def num_live(self) -> int:
        """Number of searchable nodes."""
        return self._n_act

    def _grow(self) -> None:
        cap = 2 * self.capacity
        xyz = np.zeros((3, cap))
        xyz[:, : self.n] = self.xyz[:, : self.n]
        self.xyz = xyz
        self.parent = np.concatenate([self.parent, np.full(cap // 2, -1, dtype=np.int64)])
        self.cost = np.concatenate([self.cost, np.zeros(cap // 2)])
        self.live = np.concatenate([self.live, np.zeros(cap // 2, dtype=bool)])
        self.clearance = np.concatenate([self.clearance, np.full(cap // 2, np.nan)])
        act = np.zeros((3, cap))
        act[:, : self._n_act] = self._act_xyz[:, : self._n_act]
        self._act_xyz = act
        self._act_sq = np.concatenate([self._act_sq, np.zeros(cap // 2)])
        self._act_idx = np.concatenate([self._act_idx, np.zeros(cap // 2, dtype=np.int64)])

    def add(self, q: FloatArray, parent: int, cost: float) -> int:
        """Append a live node.

        Args:
            q: (3,) position, m.
            parent: index of the parent node (-1 only for the root).
            cost: cost-to-come, m.

        Returns:
            The new node's index.
        """
        if self.n == self.capacity:
            self._grow()
        i = self.n
        self.xyz[:, i] = q
        self.parent[i] = parent
        self.cost[i] = cost
        self.live[i] = True
        self.children.append([])
        if parent >= 0:
            self.children[parent].append(i)
        self._act_xyz[:, self._n_act] = q
        self._act_sq[self._n_act] = float(q @ q)
        self._act_idx[self._n_act] = i
        self._n_act += 1
        self.n += 1
        return i

    def position(self, i: int) -> FloatArray:
        """(3,) position of node ``i``, m (a copy)."""
        return self.xyz[:, i].copy()

    @property
    def positions(self) -> FloatArray:
        """(n, 3) positions of every node, m (a copy)."""
        return np.ascontiguousarray(self.xyz[:, : self.n].T)

    # ----------------------------------------------------------------------------------------
    # search
    # ----------------------------------------------------------------------------------------

    def _sqdist_active(self, q: FloatArray) -> FloatArray:
        m = self._n_act
        d2 = q @ self._act_xyz[:, :m]
        d2 *= -2.0
        d2 += self._act_sq[:m]
        d2 += float(q @ q)
        return np.asarray(d2)

    def nearest(self, q: FloatArray) -> int:
        """Index of the live node closest to ``q`` (3,) (the root is always live)."""
        d2 = self._sqdist_active(q)
        return int(self._act_idx[int(np.argmin(d2))])

    def near(self, q: FloatArray, radius: float) -> tuple[IntArray, FloatArray]:
        """Live nodes within ``radius`` of ``q``.

        Args:
            q: (3,) query position, m.
            radius: search radius, m.

        Returns:
            ((k,) node indices, (k,) distances, m), in index order.
        """
        d2 = self._sqdist_active(q)
        sel = np.flatnonzero(d2 <= radius * radius)
        return self._act_idx[sel], np.sqrt(np.maximum(d2[sel], 0.0))

    # ----------------------------------------------------------------------------------------
    # edits
    # ----------------------------------------------------------------------------------------

    def subtree(self, i: int) -> IntArray:
        """Indices of ``i`` and all its descendants."""
        out = [i]
        stack = [i]
        children = self.children
        while stack:
            kids = children[stack.pop()]
            if kids:
                out.extend(kids)
                stack.extend(kids)
        return np.asarray(out, dtype=np.int64)

    def propagate_cost_to_leaves(self, i: int, delta: float) -> None:
        """Add ``delta`` (m) to the cost of ``i`` and of every descendant of ``i``."""
        self.cost[self.subtree(i)] += delta

    def reparent(self, i: int, new_parent: int, new_cost: float) -> None:
        """Make ``new_parent`` the parent of ``i`` with cost-to-come ``new_cost``.

        The cost change is pushed down to all descendants of ``i``. The caller guarantees
        ``new_parent`` is not a descendant of ``i`` (true whenever the cost drops).
        """
        old = int(self.parent[i])
        if old >= 0:
            self.children[old].remove(i)
        self.children[new_parent].append(i)
        self.parent[i] = new_parent
        self.propagate_cost_to_leaves(i, new_cost - float(self.cost[i]))

    def retire(self, mask: BoolArray) -> int:
        """Exclude nodes from future searches.

        Args:
            mask: (n,) True for nodes to retire (already-retired nodes are ignored).

        Returns:
            Number of nodes newly retired.
        """
        n = self.n
        newly = mask[:n] & self.live[:n]
        count = int(newly.sum())
        if count:
            self.live[:n] &= ~mask[:n]
            idx = np.flatnonzero(self.live[:n])
            self._n_act = idx.size
            self._act_idx[: idx.size] = idx
            self._act_xyz[:, : idx.size] = self.xyz[:, idx]
            self._act_sq[: idx.size] = np.einsum("ij,ij->j", self.xyz[:, idx], self.xyz[:, idx])
        return count

    def path_to_root(self, i: int) -> IntArray:
        """Node indices from the root to ``i`` (inclusive)."""
        out = []
        while i >= 0:
            out.append(i)
            i = int(self.parent[i])
        return np.asarray(out[::-1], dtype=np.int64)

    def live_view(self) -> tuple[FloatArray, IntArray]:
        """The live nodes as a drawable tree.

        A live node whose parent is retired is attached to its nearest live ancestor (the
        root is always live), so the picture stays connected.

        Returns:
            ((m, 3) live positions, m; (m,) parent index into those rows, -1 for the root).
        """
        n = self.n
        live = self.live[:n]
        par = self.parent[:n].copy()
        dead_parent = (par >= 0) & ~live[np.maximum(par, 0)]
        while np.any(dead_parent):
            par[dead_parent] = self.parent[par[dead_parent]]
            dead_parent = (par >= 0) & ~live[np.maximum(par, 0)]
        idx = np.flatnonzero(live)
        remap = np.full(n, -1, dtype=np.int64)
        remap[idx] = np.arange(idx.size)
        p = par[idx]
        new_parent = np.where(p >= 0, remap[np.maximum(p, 0)], -1)
        return np.ascontiguousarray(self.xyz[:, idx].T), new_parent.astype(np.int64)
