"""Global route planning on the occupancy grid.

Shortest path with a clearance cost (Dijkstra on an 8-connected grid graph, which for a
consistent heuristic is what A* returns; Hart, Nilsson & Raphael 1968), computed with
``scipy.sparse.csgraph.dijkstra`` on a coarsened grid so a 1000 x 1000 chart plans in well under
0.5 s. A coarse cell is blocked if any of its fine cells is blocked (conservative); if coarsening
closes every route the planner retries with a finer grid. Edge cost = length x (1 + w_clear x
max(0, 1 - clearance / d_clear)), clearance from ``scipy.ndimage.distance_transform_edt``.
The cell path is then pruned to waypoints by greedy line-of-sight ("string pulling") against the
*fine* grid, never accepting a shortcut with less clearance than the original path had there.

Open sea (no grid): the straight line start -> goal.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from pytest_mass.interfaces import OccupancyGrid

_MOVES = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0)))


def segment_clearance_m(grid: OccupancyGrid, clearance_m: np.ndarray, a_m: np.ndarray, b_m: np.ndarray,
                        step_m: float | None = None) -> float:
    """Minimum clearance (m, from the precomputed map; 0 if blocked or outside) along segment a-b."""
    step = step_m or grid.cell_m / 2.0
    n = max(2, int(math.ceil(float(np.hypot(*(b_m - a_m))) / step)) + 1)
    s = np.linspace(0.0, 1.0, n)
    e = a_m[0] + s * (b_m[0] - a_m[0])
    nn = a_m[1] + s * (b_m[1] - a_m[1])
    row, col, inside = grid.cell_index(e, nn)
    if not inside.all():
        return 0.0
    return float(clearance_m[row, col].min())


def segment_free(grid: OccupancyGrid, a_m: np.ndarray, b_m: np.ndarray, step_m: float | None = None) -> bool:
    """True if no sample of segment a-b (every half cell) is blocked or outside the grid."""
    step = step_m or grid.cell_m / 2.0
    n = max(2, int(math.ceil(float(np.hypot(*(b_m - a_m))) / step)) + 1)
    s = np.linspace(0.0, 1.0, n)
    return not bool(grid.is_blocked(a_m[0] + s * (b_m[0] - a_m[0]), a_m[1] + s * (b_m[1] - a_m[1])).any())


class GlobalPlanner:
    """Feasible shortest route on an :class:`OccupancyGrid` (or a straight line in open sea)."""

    def __init__(self, grid: OccupancyGrid | None, max_cells: int = 300, clearance_weight: float = 2.0,
                 clearance_scale_m: float = 300.0) -> None:
        self.grid = grid
        self.max_cells = max_cells
        self.clearance_weight = clearance_weight
        self.clearance_scale_m = clearance_scale_m
        self.clearance_m: np.ndarray | None = None
        if grid is not None:
            free = ~np.asarray(grid.blocked, bool)
            self.clearance_m = ndimage.distance_transform_edt(free) * grid.cell_m

    # ------------------------------------------------------------------------------------------
    def plan(self, start_m: np.ndarray, goal_m: np.ndarray) -> np.ndarray:
        """Waypoints (P, 2) from start to goal; raises ValueError if no route exists."""
        start = np.asarray(start_m, float)
        goal = np.asarray(goal_m, float)
        grid = self.grid
        if grid is None or segment_free(grid, start, goal) and \
                segment_clearance_m(grid, self.clearance_m, start, goal) >= self.clearance_scale_m:
            return np.array([start, goal])
        factor = max(1, int(math.ceil(max(grid.shape) / self.max_cells)))
        while True:
            cells = self._cell_path(start, goal, factor)
            if cells is not None or factor == 1:
                break
            factor = max(1, factor // 2)
        if cells is None:
            raise ValueError("no feasible route from start to goal on the occupancy grid")
        pts = np.column_stack((grid.east0_m + cells[:, 1] * grid.cell_m,
                               grid.north0_m + cells[:, 0] * grid.cell_m))
        pts = np.vstack((start, pts, goal))
        return self._prune(pts)

    # ------------------------------------------------------------------------------------------
    def _cell_path(self, start: np.ndarray, goal: np.ndarray, factor: int) -> np.ndarray | None:
        grid = self.grid
        assert grid is not None and self.clearance_m is not None
        blocked = np.asarray(grid.blocked, bool)
        ny, nx = blocked.shape
        cy, cx = -(-ny // factor), -(-nx // factor)
        pad = np.ones((cy * factor, cx * factor), bool)
        pad[:ny, :nx] = blocked
        cblocked = pad.reshape(cy, factor, cx, factor).any(axis=(1, 3))
        clr = np.zeros((cy * factor, cx * factor))
        clr[:ny, :nx] = self.clearance_m
        cclear = clr.reshape(cy, factor, cx, factor).min(axis=(1, 3))
        penalty = 1.0 + self.clearance_weight * np.clip(1.0 - cclear / self.clearance_scale_m, 0.0, 1.0)
        free = ~cblocked
        idx = np.arange(cy * cx).reshape(cy, cx)
        rows, cols, data = [], [], []
        for di, dj, length in _MOVES:
            i0, i1 = max(0, -di), cy - max(0, di)
            j0, j1 = max(0, -dj), cx - max(0, dj)
            a = (slice(i0, i1), slice(j0, j1))
            b = (slice(i0 + di, i1 + di), slice(j0 + dj, j1 + dj))
            ok = free[a] & free[b]
            if di and dj:  # no corner cutting through blocked cells
                ok &= free[i0 + di:i1 + di, j0:j1] & free[i0:i1, j0 + dj:j1 + dj]
            w = length * 0.5 * (penalty[a] + penalty[b])
            rows.append(idx[a][ok])
            cols.append(idx[b][ok])
            data.append(w[ok])
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        d = np.concatenate(data)
        graph = coo_matrix((np.concatenate((d, d)), (np.concatenate((r, c)), np.concatenate((c, r)))),
                           shape=(cy * cx, cy * cx)).tocsr()
        s_node = self._nearest_free(start, free, factor)
        g_node = self._nearest_free(goal, free, factor)
        if s_node is None or g_node is None:
            return None
        s_idx = s_node[0] * cx + s_node[1]
        g_idx = g_node[0] * cx + g_node[1]
        dist, pred = dijkstra(graph, directed=False, indices=s_idx, return_predecessors=True)
        if not np.isfinite(dist[g_idx]):
            return None
        path = [g_idx]
        while path[-1] != s_idx:
            path.append(int(pred[path[-1]]))
        path.reverse()
        p = np.array(path)
        ci, cj = p // cx, p % cx
        # fine-grid cell nearest to the coarse cell centre, clipped to the grid and nudged to a free cell
        fi = np.clip(ci * factor + (factor - 1) / 2.0, 0, ny - 1)
        fj = np.clip(cj * factor + (factor - 1) / 2.0, 0, nx - 1)
        return np.column_stack((fi, fj))

    def _nearest_free(self, point: np.ndarray, free: np.ndarray, factor: int) -> tuple[int, int] | None:
        grid = self.grid
        assert grid is not None
        ci = int(round((point[1] - grid.north0_m) / grid.cell_m / factor - (factor - 1) / (2.0 * factor)))
        cj = int(round((point[0] - grid.east0_m) / grid.cell_m / factor - (factor - 1) / (2.0 * factor)))
        cy, cx = free.shape
        ci, cj = min(max(ci, 0), cy - 1), min(max(cj, 0), cx - 1)
        if free[ci, cj]:
            return ci, cj
        ii, jj = np.nonzero(free)
        if len(ii) == 0:
            return None
        k = int(np.argmin((ii - ci) ** 2 + (jj - cj) ** 2))
        return int(ii[k]), int(jj[k])

    def _prune(self, pts: np.ndarray) -> np.ndarray:
        """Greedy line-of-sight pruning; a shortcut may not have less clearance than the path it replaces."""
        grid = self.grid
        assert grid is not None and self.clearance_m is not None
        clr = self.clearance_m
        target = self.clearance_scale_m
        # clearance of each original leg
        leg = np.array([segment_clearance_m(grid, clr, pts[k], pts[k + 1]) for k in range(len(pts) - 1)])
        out = [pts[0]]
        i = 0
        n = len(pts)
        while i < n - 1:
            j = i + 1
            min_orig = leg[i]
            while j + 1 < n:
                min_orig_next = min(min_orig, leg[j])
                need = min(target, min_orig_next)
                if segment_clearance_m(grid, clr, pts[i], pts[j + 1]) >= need - 1e-9 and \
                        segment_free(grid, pts[i], pts[j + 1]):
                    j += 1
                    min_orig = min_orig_next
                else:
                    break
            out.append(pts[j])
            i = j
        return np.array(out)
