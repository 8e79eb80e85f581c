"""The exact planner ``shortest``: Euclidean shortest paths on a navigation mesh (Polyanya).

The free space is triangulated once per version of the zones (a constrained Delaunay triangulation
of its polygons by the CDT library, merged into convex polygons by
:mod:`~uav_planner.geometry.navmesh`, cached on the workspace). A query is then an exact
any-angle A* over the mesh: a search node is an interval of a polygon edge and a *root*, the last
turning point of every path it stands for (the start or a corner of the free space that sees the
whole interval); its cost is the length to the root plus the shortest way from the root through the
interval to the goal. A node is pushed through the polygon beyond its interval: the part of the far
edges that the root sees through it keeps the root (*observable* successors), the part behind an
end of the interval that is a corner turns there (*non-observable*, rooted at that corner). Of the
nodes with the same root only those with its best cost so far are kept.

A shortest path in the plane bends only at corners of the free space where it is locally
non-convex; so the first goal node popped from the queue is the shortest path, exactly.

References
----------
Cui, Harabor, Grastien, "Compromise-free pathfinding on a navigation mesh", IJCAI 2017.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..geometry.kernels import _dist, _orient
from ..geometry.navmesh import NavMesh, _containing, _vertex, build_mesh
from ..geometry.workspace import Query, Workspace
from .recipes import Recipe, register
from .search import Observer, SearchResult, Status, Tree


@njit(cache=True)
def _heuristic(
    rx: float,
    ry: float,
    lx: float,
    ly: float,
    qx: float,
    qy: float,
    tx: float,
    ty: float,
    collinear: bool,
) -> float:
    """Shortest root → interval [L, R] → target length (a lower bound on the node's rest)."""
    through_l = _dist(rx, ry, lx, ly) + _dist(lx, ly, tx, ty)
    through_r = _dist(rx, ry, qx, qy) + _dist(qx, qy, tx, ty)
    best = min(through_l, through_r)
    ex, ey = qx - lx, qy - ly
    e2 = ex * ex + ey * ey
    if collinear or e2 == 0.0:
        return best
    side_r = _orient(lx, ly, qx, qy, rx, ry)
    side_t = _orient(lx, ly, qx, qy, tx, ty)
    if (side_r > 0) == (side_t > 0) and side_t != 0.0:  # same side: mirror the target
        k = 2.0 * side_t / e2
        tx, ty = tx + k * ey, ty - k * ex
    if _orient(rx, ry, qx, qy, tx, ty) >= 0.0 and _orient(rx, ry, lx, ly, tx, ty) <= 0.0:
        return min(best, _dist(rx, ry, tx, ty))
    return best


# --- the search ------------------------------------------------------------------------------

# Node fields: float rows (L x, L y, R x, R y, root x, root y, g, f) and integer rows
# (polygon, entry edge, root vertex or -1 for the start, flags). Seen from the root, the entry
# edge's left end L is the polygon's corner j and its right end R corner j + 1; the far edges
# run from R round to L, at positions 0 … k − 1 (k corners) along them.
_L_VERTEX = 1
_R_VERTEX = 2
_COLLINEAR = 4
_FINAL = 8


@njit(cache=True)
def _polyline(m: NavMesh, t: int, j: int, p: float) -> tuple[float, float]:
    """The point at position ``p`` along the far edges of polygon ``t`` entered by edge ``j``."""
    k = m.poly_start[t + 1] - m.poly_start[t]
    s = min(int(p), k - 2)
    a = m.vertices[_vertex(m, t, j + 1 + s)]
    b = m.vertices[_vertex(m, t, j + 2 + s)]
    q = p - s
    return a[0] + q * (b[0] - a[0]), a[1] + q * (b[1] - a[1])


@njit(cache=True)
def _emit(
    m: NavMesh,
    t: int,
    j: int,
    lo: float,
    hi: float,
    root: int,
    rx: float,
    ry: float,
    g: float,
    out_f: NDArray[np.float64],
    out_i: NDArray[np.int64],
    n: int,
) -> int:
    """Write the successors for positions ``[lo, hi]`` of ``t``'s far edges; the new count.

    Each far edge's part becomes one node in the polygon beyond it (none at the boundary).
    """
    base = m.poly_start[t]
    k = m.poly_start[t + 1] - base
    for s in range(k - 1):
        a, b = max(lo, float(s)), min(hi, float(s + 1))
        if b - a <= 1e-12:
            continue
        e = j + 1 + s - k if j + 1 + s >= k else j + 1 + s
        q = m.poly_nbr[base + e]
        if q < 0:
            continue
        # In q the shared edge runs the other way: its left end is this edge's far end.
        lx, ly = _polyline(m, t, j, b)
        qx, qy = _polyline(m, t, j, a)
        flags = 0
        v0, v1 = _vertex(m, t, e), _vertex(m, t, e + 1)
        if b >= s + 1:
            flags |= _L_VERTEX
            lx, ly = m.vertices[v1, 0], m.vertices[v1, 1]
        if a <= s:
            flags |= _R_VERTEX
            qx, qy = m.vertices[v0, 0], m.vertices[v0, 1]
        if root in (v0, v1):
            flags |= _COLLINEAR
        out_f[n, 0], out_f[n, 1], out_f[n, 2], out_f[n, 3] = lx, ly, qx, qy
        out_f[n, 4], out_f[n, 5], out_f[n, 6] = rx, ry, g
        out_i[n, 0], out_i[n, 1], out_i[n, 2], out_i[n, 3] = q, m.poly_back[base + e], root, flags
        n += 1
    return n


@njit(cache=True)
def _hit(m: NavMesh, t: int, j: int, rx: float, ry: float, px: float, py: float) -> float:
    """Where the ray from r through p leaves polygon ``t`` (a position along its far edges)."""
    k = m.poly_start[t + 1] - m.poly_start[t]
    w = m.vertices[_vertex(m, t, j + 1)]
    prev = _orient(rx, ry, px, py, w[0], w[1])
    last_right = 0  # the last far corner strictly right of the ray
    for s in range(1, k):
        w = m.vertices[_vertex(m, t, j + 1 + s)]
        d = _orient(rx, ry, px, py, w[0], w[1])
        if d > 0.0:
            den = prev - d
            return s - 1 + (min(max(prev / den, 0.0), 1.0) if den < 0.0 else 0.0)
        if d < 0.0:
            last_right = s
        prev = d
    # No corner left of the ray: it leaves where the run of corners on it begins.
    return float(min(last_right + 1, k - 1))


@njit(cache=True)
def _expand(
    m: NavMesh,
    nf: NDArray[np.float64],
    ni: NDArray[np.int64],
    out_f: NDArray[np.float64],
    out_i: NDArray[np.int64],
) -> int:
    """The successors of one node (``nf``, ``ni`` its rows) into ``out_f``/``out_i``; the count."""
    t, j, root, flags = ni[0], ni[1], ni[2], ni[3]
    lx, ly, qx, qy, rx, ry, g = nf[0], nf[1], nf[2], nf[3], nf[4], nf[5], nf[6]
    k = m.poly_start[t + 1] - m.poly_start[t]
    none = int(np.int64(0))  # a count, not the literal 0, for which numba compiles _emit again
    if flags & _COLLINEAR:  # the root is a corner of t: it sees all of t
        return _emit(m, t, j, 0.0, k - 1.0, root, rx, ry, g, out_f, out_i, none)
    vl, vr = _vertex(m, t, j), _vertex(m, t, j + 1)
    a, b = m.vertices[vl], m.vertices[vr]
    p_r = _hit(m, t, j, rx, ry, qx, qy)
    p_l = max(_hit(m, t, j, rx, ry, lx, ly), p_r)
    n = _emit(m, t, j, p_r, p_l, root, rx, ry, g, out_f, out_i, none)
    if flags & _L_VERTEX and m.corner[vl]:
        g_l = g + _dist(rx, ry, a[0], a[1])
        n = _emit(m, t, j, p_l, k - 1.0, vl, a[0], a[1], g_l, out_f, out_i, n)
    if flags & _R_VERTEX and m.corner[vr]:
        g_r = g + _dist(rx, ry, b[0], b[1])
        n = _emit(m, t, j, 0.0, p_r, vr, b[0], b[1], g_r, out_f, out_i, n)
    return n


@njit(cache=True)
def _final(
    m: NavMesh, nf: NDArray[np.float64], ni: NDArray[np.int64], tx: float, ty: float
) -> tuple[int, float, float, float]:
    """The goal node of a node whose polygon holds the target: (root, x, y, g), root -2: none."""
    t, j, root, flags = ni[0], ni[1], ni[2], ni[3]
    lx, ly, qx, qy, rx, ry, g = nf[0], nf[1], nf[2], nf[3], nf[4], nf[5], nf[6]
    if flags & _COLLINEAR:
        return root, rx, ry, g
    tol = m.tolerance[0] * max(_dist(rx, ry, tx, ty), 1.0)
    o_r = _orient(rx, ry, qx, qy, tx, ty)
    o_l = _orient(rx, ry, lx, ly, tx, ty)
    if o_r >= -tol * _dist(rx, ry, qx, qy) and o_l <= tol * _dist(rx, ry, lx, ly):
        return root, rx, ry, g
    vl, vr = _vertex(m, t, j), _vertex(m, t, j + 1)
    if o_l > 0.0 and flags & _L_VERTEX and m.corner[vl]:
        a = m.vertices[vl]
        return vl, a[0], a[1], g + _dist(rx, ry, a[0], a[1])
    if o_r < 0.0 and flags & _R_VERTEX and m.corner[vr]:
        b = m.vertices[vr]
        return vr, b[0], b[1], g + _dist(rx, ry, b[0], b[1])
    return -2, 0.0, 0.0, 0.0


class _Open(NamedTuple):
    """The open list: a binary min-heap of node ids by f, over node rows that grow by doubling."""

    keys: NDArray[np.float64]
    ids: NDArray[np.int64]
    nf: NDArray[np.float64]
    ni: NDArray[np.int64]
    size: NDArray[np.int64]  # [heap entries, nodes stored]


@njit(cache=True)
def _new_open() -> _Open:
    return _Open(
        np.empty(1024),
        np.empty(1024, dtype=np.int64),
        np.empty((1024, 8)),
        np.empty((1024, 4), dtype=np.int64),
        np.zeros(2, dtype=np.int64),
    )


@njit(cache=True)
def _push(op: _Open, nf: NDArray[np.float64], ni: NDArray[np.int64]) -> _Open:
    """Store a node (its rows; ``nf[7]`` is its f) and put it on the heap."""
    h, n = op.size[0], op.size[1]
    # Copies by element: an array assignment compiles a shape check (seconds on a first run).
    if n == len(op.nf):
        big_f = np.empty((2 * n, 8))
        big_i = np.empty((2 * n, 4), dtype=np.int64)
        for r in range(n):
            for c in range(8):
                big_f[r, c] = op.nf[r, c]
            for c in range(4):
                big_i[r, c] = op.ni[r, c]
        op = _Open(op.keys, op.ids, big_f, big_i, op.size)
    if h == len(op.keys):
        keys, ids = np.empty(2 * h), np.empty(2 * h, dtype=np.int64)
        for r in range(h):
            keys[r], ids[r] = op.keys[r], op.ids[r]
        op = _Open(keys, ids, op.nf, op.ni, op.size)
    for c in range(8):
        op.nf[n, c] = nf[c]
    for c in range(4):
        op.ni[n, c] = ni[c]
    f = nf[7]
    i = h
    while i > 0:  # sift up
        parent = (i - 1) // 2
        if op.keys[parent] <= f:
            break
        op.keys[i], op.ids[i] = op.keys[parent], op.ids[parent]
        i = parent
    op.keys[i], op.ids[i] = f, n
    op.size[0], op.size[1] = h + 1, n + 1
    return op


@njit(cache=True)
def _pop(op: _Open) -> int:
    """Take the node of least f off the heap; its id."""
    top = op.ids[0]
    h = op.size[0] - 1
    op.size[0] = h
    f, v = op.keys[h], op.ids[h]
    i = 0
    while True:  # sift down
        c = 2 * i + 1
        if c >= h:
            break
        if c + 1 < h and op.keys[c + 1] < op.keys[c]:
            c += 1
        if op.keys[c] >= f:
            break
        op.keys[i], op.ids[i] = op.keys[c], op.ids[c]
        i = c
    op.keys[i], op.ids[i] = f, v
    return top


@njit(cache=True)
def _start_nodes(m: NavMesh, sx: float, sy: float, tx: float, ty: float, op: _Open) -> _Open:
    """Push a node per edge of each polygon holding the start (edges through it excepted)."""
    tol = m.tolerance[0]
    nf = np.zeros(8)
    ni = np.zeros(4, dtype=np.int64)
    for t in _containing(m, sx, sy):
        base = m.poly_start[t]
        for i in range(m.poly_start[t + 1] - base):
            a, b = m.vertices[_vertex(m, t, i)], m.vertices[_vertex(m, t, i + 1)]
            q = m.poly_nbr[base + i]
            d = _orient(a[0], a[1], b[0], b[1], sx, sy)
            if q < 0 or abs(d) <= tol * _dist(a[0], a[1], b[0], b[1]):
                continue
            # Seen from the start, the neighbour's left end of the edge is b.
            nf[0], nf[1], nf[2], nf[3], nf[4], nf[5], nf[6] = b[0], b[1], a[0], a[1], sx, sy, 0.0
            ni[0], ni[1], ni[2], ni[3] = q, m.poly_back[base + i], -1, _L_VERTEX | _R_VERTEX
            # The flag as the search computes it, not a literal False: numba would compile
            # _heuristic again for the literal.
            collinear = (ni[3] & _COLLINEAR) != 0
            nf[7] = _heuristic(sx, sy, b[0], b[1], a[0], a[1], tx, ty, collinear)
            op = _push(op, nf, ni)
    return op


@njit(cache=True)
def _turns(pred: NDArray[np.int64], root: int) -> NDArray[np.int64]:
    """The turning vertices start → ``root`` (``root`` last; none for the start, -1)."""
    chain = [root]
    while chain[-1] >= 0:
        chain.append(pred[chain[-1]])
    out = np.empty(len(chain) - 1, dtype=np.int64)
    for i in range(len(chain) - 1):
        out[i] = chain[len(chain) - 2 - i]
    return out


@njit(cache=True)
def _search(  # noqa: PLR0915
    m: NavMesh, sx: float, sy: float, tx: float, ty: float
) -> tuple[float, NDArray[np.int64], int]:
    """Polyanya from (sx, sy) to (tx, ty): length, turning vertices start → goal, nodes expanded.

    The length is ``inf`` (and the vertices empty) when the target is unreachable. A node with a
    single successor of the same root is followed at once, without the queue (the paper's
    intermediate pruning).
    """
    best = np.full(len(m.vertices), np.inf)
    pred = np.full(len(m.vertices), -1, dtype=np.int64)
    eps = m.tolerance[0]
    goal_tri = np.zeros(m.poly_start.shape[0] - 1, dtype=np.bool_)
    for t in _containing(m, tx, ty):
        goal_tri[t] = True
    start_tris = _containing(m, sx, sy)
    none = np.zeros(0, dtype=np.int64)
    if not goal_tri.any() or len(start_tris) == 0:
        return np.inf, none, 0
    for t in start_tris:
        if goal_tri[t]:  # one convex polygon holds both
            return _dist(sx, sy, tx, ty), none, 0
    op = _start_nodes(m, sx, sy, tx, ty, _new_open())
    # A node has at most one successor per far edge from each of its three parts.
    most = 0  # (a loop: np.diff compiles a shape check, seconds on a first run)
    for t in range(m.poly_start.shape[0] - 1):
        most = max(most, 3 * (m.poly_start[t + 1] - m.poly_start[t]))
    buf_f = np.empty((most, 8))
    buf_i = np.empty((most, 4), dtype=np.int64)
    cur_f = np.empty(8)
    cur_i = np.empty(4, dtype=np.int64)
    fin_f = np.zeros(8)
    fin_i = np.zeros(4, dtype=np.int64)
    expanded = 0
    while op.size[0] > 0:
        k = _pop(op)
        for c in range(8):  # rows by element, as in _push
            cur_f[c] = op.nf[k, c]
        for c in range(4):
            cur_i[c] = op.ni[k, c]
        root = cur_i[2]
        if root >= 0 and cur_f[6] > best[root] + eps:
            continue  # a shorter way to this root was found since
        if cur_i[3] & _FINAL:
            return cur_f[7], _turns(pred, root), expanded
        while True:
            expanded += 1
            if goal_tri[cur_i[0]]:
                groot, gx, gy, gg = _final(m, cur_f, cur_i, tx, ty)
                if groot != -2 and (groot < 0 or groot == root or gg <= best[groot] + eps):
                    if groot >= 0 and groot != root and gg < best[groot]:
                        best[groot], pred[groot] = gg, root
                    fin_f[4], fin_f[5], fin_f[6] = gx, gy, gg
                    fin_f[7] = gg + _dist(gx, gy, tx, ty)
                    fin_i[0], fin_i[1], fin_i[2], fin_i[3] = cur_i[0], cur_i[1], groot, _FINAL
                    op = _push(op, fin_f, fin_i)
            count = _expand(m, cur_f, cur_i, buf_f, buf_i)
            kept = 0
            for s in range(count):
                r2, g2 = buf_i[s, 2], buf_f[s, 6]
                if r2 != root:
                    if g2 > best[r2] + eps:
                        continue
                    if g2 < best[r2]:
                        best[r2], pred[r2] = g2, root
                if kept < s:
                    for c in range(8):
                        buf_f[kept, c] = buf_f[s, c]
                    for c in range(4):
                        buf_i[kept, c] = buf_i[s, c]
                kept += 1
            if kept == 1 and buf_i[0, 2] == root:
                for c in range(8):
                    cur_f[c] = buf_f[0, c]
                for c in range(4):
                    cur_i[c] = buf_i[0, c]
                continue
            for s in range(kept):
                # f only for the nodes that wait in the queue (a followed node needs none).
                buf_f[s, 7] = buf_f[s, 6] + _heuristic(
                    buf_f[s, 4],
                    buf_f[s, 5],
                    buf_f[s, 0],
                    buf_f[s, 1],
                    buf_f[s, 2],
                    buf_f[s, 3],
                    tx,
                    ty,
                    (buf_i[s, 3] & _COLLINEAR) != 0,
                )
                op = _push(op, buf_f[s], buf_i[s])
            break
    return np.inf, none, expanded


# --- the API ---------------------------------------------------------------------------------


def navigation_mesh(ws: Workspace, *, margin: bool = True) -> NavMesh:
    """The navigation mesh of ``ws``, built once per version of its zones.

    Parameters
    ----------
    ws
        The workspace.
    margin
        Mesh :attr:`~Workspace.planning_free` (what the planners see: the clearance and
        :data:`~uav_planner.geometry.workspace.PLANNING_MARGIN_M`); ``False``: :attr:`~Workspace.free`,
        the route checker's free space (the clearance only).
    """
    return ws.cached(_mesh_key(margin), lambda: build_mesh(ws.planning_free if margin else ws.free))


def mesh_ready(ws: Workspace, *, margin: bool = True) -> bool:
    """Whether :func:`navigation_mesh` of ``ws`` is built already (a query then takes ms)."""
    return ws.is_cached(_mesh_key(margin))


def _mesh_key(margin: bool) -> str:
    return "shortest_mesh" if margin else "shortest_mesh_route"


def shortest_path(
    ws: Workspace, query: Query, *, margin: bool = True
) -> tuple[float, NDArray[np.float64]]:
    """The exact shortest start → goal path of ``query`` in the closed free space of ``ws``.

    Parameters
    ----------
    ws, query
        The workspace and the start and goal (metres).
    margin
        As in :func:`navigation_mesh`: ``True`` plans in the planners' free space, ``False`` in
        the route checker's (the one :mod:`.optimal` searches).

    Returns
    -------
    length, path
        Length in metres (``inf`` when the goal is unreachable) and ``(k, 2)`` vertices in metres
        (empty when unreachable).
    """
    m = navigation_mesh(ws, margin=margin)
    s, t = query.start, query.goal
    length, turns, _ = _search(m, float(s[0]), float(s[1]), float(t[0]), float(t[1]))
    if not math.isfinite(length):
        return math.inf, np.zeros((0, 2))
    return float(length), np.vstack([s[None], m.vertices[turns], t[None]])


def solve(ws: Workspace, query: Query, observer: Observer | None = None) -> SearchResult:
    """The ``shortest`` recipe: one exact search, as a :class:`~.search.SearchResult`.

    Its one iteration's sample is the goal; its tree is the path (each vertex the parent of the
    next). Unreachable goals end as :attr:`~.search.Status.NO_PATH`, as a sampling planner's.
    """
    t0 = time.perf_counter()
    if observer is not None:
        observer.on_start(ws, query)
    cost, path = shortest_path(ws, query)
    solved = math.isfinite(cost)
    nodes = path if solved else query.start[None].copy()
    legs = np.hypot(*np.diff(nodes, axis=0).T) if len(nodes) > 1 else np.zeros(0)
    if solved and observer is not None:
        observer.on_best_cost(0, cost, path)
    elapsed = time.perf_counter() - t0
    result = SearchResult(
        status=Status.SUCCESS if solved else Status.NO_PATH,
        path=path,
        cost=cost,
        best_cost=np.array([cost]),
        iterations=1,
        time_s=elapsed,
        time_to_first_s=elapsed if solved else math.nan,
        iteration_of_first=0 if solved else -1,
        tree=Tree(
            nodes=nodes,
            parents=np.arange(-1, len(nodes) - 1, dtype=np.int64),
            costs=np.concatenate([[0.0], np.cumsum(legs)]),
            iteration=np.where(np.arange(len(nodes)) == 0, -1, 0).astype(np.int64),
        ),
        samples=query.goal[None].copy(),
        sample_sources=np.zeros(1, dtype=np.int8),
        new_node=np.array([len(nodes) - 1 if solved else -1], dtype=np.int64),
        rewires=np.zeros((0, 4), dtype=np.int64),
    )
    if observer is not None:
        observer.on_finish(result)
    return result


register(
    Recipe(
        "shortest",
        "exact Euclidean shortest path (Polyanya on a navigation mesh of the free space)",
        solve=solve,
    )
)
