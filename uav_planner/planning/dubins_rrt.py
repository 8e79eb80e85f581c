"""RRT* in the space of position and heading, with Dubins steering and rewiring.

Why a loop of its own: the one RRT* loop (:mod:`.engine`) grows a tree of points joined by
straight segments, its cost is Euclidean and its rewiring assumes that a motion's reverse costs
the same; a Dubins motion has a heading at each node, is not symmetric and is checked arc by
arc. Its samplers are shared: positions come from any sampling recipe's
:class:`~.samplers.Sampler` (the informed ellipse is admissible here too, since a Dubins path
is never shorter than the straight line), and headings are drawn uniformly. The planner is
also not run through :class:`~.planners.Planner`, whose straight-line smoothing would undo the
curvature bound; :mod:`.fixed_wing` calls it.

A leg may be guided by a 2D route (:func:`plan_dubins`'s ``guide``, in practice the exact
planner's shortest route, :func:`~.shortest.shortest_path`): the tree is seeded with poses
along it (:func:`guide_poses`: on the straights, and just outside each corner heading along
its bisector, where the shortest curvature-bounded path round the corner passes), and a
share of the samples is drawn in a corridor about it with headings along it
(:func:`corridor_poses`). The rest come from the sampler, so a route the corridor misses is
still found; the corridor only tells the tree where the short routes are, as the U-Net heatmap
does for the neural samplers.

The tree may have several roots (the start at several headings when the heading there is free)
and the goal several headings; a node connects to the goal when its Dubins path there is free.
The best route's nodes are then shortcut greedily with direct Dubins paths.

References
----------
Karaman, Frazzoli, "Optimal kinodynamic motion planning using incremental sampling-based
methods", CDC 2010 (RRT* with Dubins steering); "Sampling-based algorithms for optimal motion
planning", IJRR 2011 (the k-nearest rewiring, k = e·(1 + 1/d)·log n).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..geometry.kernels import EdgeGrid, _dist, point_free, points_free_many
from .dubins import SAGITTA_M, path_free, sample, shortest
from .samplers import Sampler

_EPS = 1e-9
_NO = -1


@dataclass(frozen=True)
class DubinsOptions:
    """Limits and parameters of the Dubins RRT*.

    Attributes
    ----------
    time_s
        Wall-clock budget of the search, seconds.
    iterations
        Most samples drawn.
    step_m
        Most straight-line distance from the nearest node to a new one, metres (``None``: four
        turn radii; :func:`~.fixed_wing.plan_leg_fixed_wing` takes the engine's default step
        for the map when that is longer).
    k_near
        Neighbours considered for the parent and rewired (``None``: ``e·(1 + 1/3)·log n``).
    headings
        Headings tried at an end whose heading is free.
    batch
        Samples per call of the JIT-compiled kernel (the sampler sees the new best cost between).
    stop_at_first
        Stop at the first route found.
    guide_share
        Share of the samples drawn in the guide route's corridor (when a guide is given).
    guide_width_radii
        Half width of that corridor, in turn radii.
    guide_heading_rad
        Standard deviation of a corridor sample's heading about the route's direction, radians.
    """

    time_s: float = 0.4
    iterations: int = 20000
    step_m: float | None = None
    k_near: int | None = None
    headings: int = 12
    batch: int = 64
    stop_at_first: bool = False
    guide_share: float = 0.5
    guide_width_radii: float = 2.0
    guide_heading_rad: float = 0.3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_s) and self.time_s > 0):
            raise ValueError(f"time budget must be a finite number > 0 s, got {self.time_s}")
        if self.iterations < 1 or self.headings < 1 or self.batch < 1:
            raise ValueError("iterations, headings and batch must be ≥ 1")
        if self.step_m is not None and not (math.isfinite(self.step_m) and self.step_m > 0):
            raise ValueError(f"step must be a finite number > 0 m, got {self.step_m}")
        if self.k_near is not None and self.k_near < 1:
            raise ValueError(f"k_near must be ≥ 1, got {self.k_near}")
        if not 0.0 <= self.guide_share <= 1.0:
            raise ValueError(f"guide share must be in [0, 1], got {self.guide_share}")
        if not (math.isfinite(self.guide_width_radii) and self.guide_width_radii > 0):
            raise ValueError(f"guide width must be > 0 turn radii, got {self.guide_width_radii}")
        if not (math.isfinite(self.guide_heading_rad) and self.guide_heading_rad >= 0):
            raise ValueError(f"guide heading spread must be ≥ 0 rad, got {self.guide_heading_rad}")


@dataclass(frozen=True)
class DubinsRoute:
    """A route of Dubins pieces, start to goal.

    Attributes
    ----------
    solved
        Whether a route was found.
    poses
        ``(m, 3)`` the route's nodes ``(x, y, θ)`` (metres, radians), start and goal included.
    pieces
        ``(m − 1, 4)`` rows ``(word code, t, p, q)``: the Dubins path from each node to the next.
    length_m
        Length, metres (``inf`` unless solved).
    radius_m
        Turn radius the pieces were solved at, metres.
    iterations, nodes, time_s
        Samples drawn, tree size and wall time of the search (seconds).
    first_length_m
        Length of the first route found, metres (``inf`` if none).
    """

    solved: bool
    poses: NDArray[np.float64]
    pieces: NDArray[np.float64]
    length_m: float
    radius_m: float
    iterations: int
    nodes: int
    time_s: float
    first_length_m: float

    def polyline(self, sagitta_m: float = SAGITTA_M) -> NDArray[np.float64]:
        """``(k, 3)`` poses along the whole route, arcs cut into chords within ``sagitta_m``."""
        if not self.solved:
            return np.zeros((0, 3))
        parts = [self.poses[:1]]
        for pose, (code, t, p, q) in zip(self.poses[:-1], self.pieces, strict=True):
            x, y, th = (float(v) for v in pose)
            parts.append(sample(x, y, th, int(code), t, p, q, self.radius_m, sagitta_m)[1:])
        return np.concatenate(parts)


@njit(cache=True)
def _knn(pos: NDArray[np.float64], n: int, x: float, y: float, out: NDArray[np.int64]) -> int:
    """The ``len(out)`` nodes nearest to (x, y) by straight distance, nearest first; how many."""
    k = min(out.shape[0], n)
    d = np.empty(k)
    m = 0
    for j in range(n):
        dj = _dist(x, y, pos[j, 0], pos[j, 1])
        if m < k or dj < d[m - 1]:
            q = m if m < k else k - 1
            while q > 0 and d[q - 1] > dj:
                out[q] = out[q - 1]
                d[q] = d[q - 1]
                q -= 1
            out[q] = j
            d[q] = dj
            if m < k:
                m += 1
    return m


@njit(cache=True)
def _detach(parent: int, node: int, first: NDArray[np.int64], nxt: NDArray[np.int64]) -> None:
    j = first[parent]
    if j == node:
        first[parent] = nxt[node]
        return
    while j >= 0:
        if nxt[j] == node:
            nxt[j] = nxt[node]
            return
        j = nxt[j]


@njit(cache=True)
def _shift_subtree(
    root: int,
    delta: float,
    cost: NDArray[np.float64],
    first: NDArray[np.int64],
    nxt: NDArray[np.int64],
) -> None:
    stack = [root]
    while stack:
        j = stack.pop()
        c = first[j]
        while c >= 0:
            cost[c] += delta
            stack.append(c)
            c = nxt[c]


class _Tree(NamedTuple):
    """The search tree, preallocated (numba takes a named tuple of arrays as one argument).

    A node's ``edge`` is its Dubins piece from its parent ``(code, t, p, q)``; ``first``/``nxt``
    link each node's children; ``goal_len``/``goal_edge`` are its free piece to the goal (``inf``
    if none yet; ``goal_edge[:, 4]`` the goal heading's index); ``state[0]`` the node count.
    """

    pos: NDArray[np.float64]
    parent: NDArray[np.int64]
    cost: NDArray[np.float64]
    edge: NDArray[np.float64]
    first: NDArray[np.int64]
    nxt: NDArray[np.int64]
    goal_len: NDArray[np.float64]
    goal_edge: NDArray[np.float64]
    state: NDArray[np.int64]


def _new_tree(roots: NDArray[np.float64], cap: int) -> _Tree:
    tree = _Tree(
        np.zeros((cap, 3)),
        np.full(cap, _NO, dtype=np.int64),
        np.zeros(cap),
        np.zeros((cap, 4)),
        np.full(cap, _NO, dtype=np.int64),
        np.full(cap, _NO, dtype=np.int64),
        np.full(cap, math.inf),
        np.zeros((cap, 5)),
        np.array([len(roots)], dtype=np.int64),
    )
    tree.pos[: len(roots)] = roots
    return tree


@njit(cache=True)
def _choose_parent(
    g: EdgeGrid,
    tr: _Tree,
    near: NDArray[np.int64],
    m: int,
    x: float,
    y: float,
    th: float,
    r: float,
    best: float,
    sagitta: float,
    piece: NDArray[np.float64],
) -> tuple[int, float]:
    """The neighbour whose free piece to (x, y, th) gives the lowest cost, and that cost.

    ``(-1, inf)`` when none is free or none could improve on ``best``; the piece goes to ``piece``.
    """
    cand_c = np.empty(m)
    cand_e = np.empty((m, 4))
    for i in range(m):
        j = near[i]
        w, t, p, q, length = shortest(tr.pos[j, 0], tr.pos[j, 1], tr.pos[j, 2], x, y, th, r)
        cand_c[i] = tr.cost[j] + length
        cand_e[i, 0], cand_e[i, 1], cand_e[i, 2], cand_e[i, 3] = w, t, p, q
    for i in np.argsort(cand_c):
        if cand_c[i] >= best:  # cannot improve the route: not worth a node
            break
        j = near[i]
        e = cand_e[i]
        if path_free(
            g, tr.pos[j, 0], tr.pos[j, 1], tr.pos[j, 2], int(e[0]), e[1], e[2], e[3], r, sagitta
        ):
            piece[:] = e
            return j, cand_c[i]
    return _NO, math.inf


@njit(cache=True)
def _rewire(
    g: EdgeGrid, tr: _Tree, n: int, near: NDArray[np.int64], m: int, r: float, sagitta: float
) -> bool:
    """Re-parent each neighbour through node ``n`` where that is shorter and free; whether any was."""
    sx, sy, sth = tr.pos[n, 0], tr.pos[n, 1], tr.pos[n, 2]
    rewired = False
    for i in range(m):
        j = near[i]
        if j == tr.parent[n] or tr.parent[j] == _NO:
            continue
        w, t, p, q, length = shortest(sx, sy, sth, tr.pos[j, 0], tr.pos[j, 1], tr.pos[j, 2], r)
        c = tr.cost[n] + length
        if c < tr.cost[j] - _EPS and path_free(g, sx, sy, sth, w, t, p, q, r, sagitta):
            _detach(tr.parent[j], j, tr.first, tr.nxt)
            tr.parent[j] = n
            tr.nxt[j] = tr.first[n]
            tr.first[n] = j
            tr.edge[j, 0], tr.edge[j, 1], tr.edge[j, 2], tr.edge[j, 3] = w, t, p, q
            delta = c - tr.cost[j]
            tr.cost[j] = c
            _shift_subtree(j, delta, tr.cost, tr.first, tr.nxt)
            rewired = True
    return rewired


@njit(cache=True)
def _connect_goal(
    g: EdgeGrid,
    tr: _Tree,
    n: int,
    goals: NDArray[np.float64],
    r: float,
    best: float,
    sagitta: float,
    reach: float,
) -> None:
    """Give node ``n`` its shortest free piece to a goal pose, if one could improve on ``best``.

    Only from within ``reach`` of the goal (metres): a piece across the map is almost never
    free, and trying one for every node before the first route was most of the search's time.
    The route's shortcuts (:func:`_shortcut`) still try the long pieces, once.
    """
    sx, sy, sth = tr.pos[n, 0], tr.pos[n, 1], tr.pos[n, 2]
    for k in range(goals.shape[0]):
        gx, gy, gth = goals[k, 0], goals[k, 1], goals[k, 2]
        if _dist(sx, sy, gx, gy) > reach:
            return
        if tr.cost[n] + _dist(sx, sy, gx, gy) >= min(best, tr.cost[n] + tr.goal_len[n]):
            continue
        w, t, p, q, length = shortest(sx, sy, sth, gx, gy, gth, r)
        if (
            length < tr.goal_len[n]
            and tr.cost[n] + length < best
            and path_free(g, sx, sy, sth, w, t, p, q, r, sagitta)
        ):
            tr.goal_len[n] = length
            tr.goal_edge[n, 0], tr.goal_edge[n, 1], tr.goal_edge[n, 2] = w, t, p
            tr.goal_edge[n, 3], tr.goal_edge[n, 4] = q, k


@njit(cache=True)
def _extend(
    g: EdgeGrid,
    tr: _Tree,
    samples: NDArray[np.float64],
    goals: NDArray[np.float64],
    r: float,
    step: float,
    k_near: int,
    best: float,
    sagitta: float,
) -> float:
    """Grow the tree by ``samples`` (``(b, 3)`` poses); returns the best route length after them."""
    cap = tr.pos.shape[0]
    near = np.empty(k_near, dtype=np.int64)
    piece = np.empty(4)
    for s in range(samples.shape[0]):
        n = tr.state[0]
        if n >= cap:
            break
        sx, sy, sth = samples[s, 0], samples[s, 1], samples[s, 2]
        m = _knn(tr.pos, n, sx, sy, near)
        j0 = near[0]
        d0 = _dist(sx, sy, tr.pos[j0, 0], tr.pos[j0, 1])
        if d0 > step:  # steer: no farther than the step from the nearest node
            sx = tr.pos[j0, 0] + (sx - tr.pos[j0, 0]) * step / d0
            sy = tr.pos[j0, 1] + (sy - tr.pos[j0, 1]) * step / d0
            m = _knn(tr.pos, n, sx, sy, near)
        if not point_free(g, sx, sy):
            continue
        pj, c = _choose_parent(g, tr, near, m, sx, sy, sth, r, best, sagitta, piece)
        if pj == _NO:
            continue
        tr.pos[n, 0], tr.pos[n, 1], tr.pos[n, 2] = sx, sy, sth
        tr.parent[n] = pj
        tr.cost[n] = c
        tr.edge[n] = piece
        tr.first[n] = _NO
        tr.nxt[n] = tr.first[pj]
        tr.first[pj] = n
        tr.goal_len[n] = math.inf
        tr.state[0] = n + 1
        rewired = _rewire(g, tr, n, near, m, r, sagitta)
        _connect_goal(g, tr, n, goals, r, best, sagitta, 2.0 * step)
        best = min(best, tr.cost[n] + tr.goal_len[n])
        if rewired:  # routes through the rewired subtrees got shorter
            for j in range(tr.state[0]):
                best = min(best, tr.cost[j] + tr.goal_len[j])
    return best


def _ends(pose: NDArray[np.float64], heading: float | None, n: int) -> NDArray[np.float64]:
    """``(k, 3)`` poses at a point: its heading, or ``n`` headings evenly spaced if it is free."""
    if heading is not None:
        return np.array([[pose[0], pose[1], heading]])
    th = np.arange(n) * (2.0 * math.pi / n)
    return np.column_stack([np.full(n, pose[0]), np.full(n, pose[1]), th])


def guide_poses(
    route: NDArray[np.float64], radius_m: float, spacing_m: float
) -> NDArray[np.float64]:
    """``(m, 3)`` poses along a 2D route, start to goal, where a plane turning at ``radius_m`` passes.

    A vertex of the shortest route is a corner of an obstacle on the inside of the turn. The
    shortest curvature-bounded path round a corner touches it: an arc of ``radius_m`` through
    the corner, centred inside, heading along the bisector of the two legs there, its tangents
    outside the legs' lines. So each corner gets a pose ``radius_m / 10`` outside it (room for
    the margins), on that bisector; corners closer than ``radius_m / 2`` to the last one kept
    (the vertices of a rounded edge) are passed over. Between corners, poses at most
    ``spacing_m`` apart on the line joining them. The route's own start and goal are left out
    (they are the search's roots and goals).
    """
    pts = np.asarray(route, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return np.zeros((0, 3))
    keep = np.r_[True, np.hypot(*np.diff(pts, axis=0).T) > 1e-6]
    pts = pts[keep]
    corners: list[tuple[float, float, float]] = []
    last = pts[0]
    for j in range(1, len(pts) - 1):
        if float(np.hypot(*(pts[j] - last))) < 0.5 * radius_m:
            continue
        u1 = (pts[j] - pts[j - 1]) / float(np.hypot(*(pts[j] - pts[j - 1])))
        u2 = (pts[j + 1] - pts[j]) / float(np.hypot(*(pts[j + 1] - pts[j])))
        mid = u1 + u2
        if float(np.hypot(*mid)) < 1e-9:  # a reversal: round the end
            mid = np.array([-u1[1], u1[0]])
        mid /= float(np.hypot(*mid))
        cross = u1[0] * u2[1] - u1[1] * u2[0]
        out = np.array([mid[1], -mid[0]]) * (1.0 if cross >= 0 else -1.0)  # outside the turn
        p = pts[j] + 0.1 * radius_m * out
        corners.append((float(p[0]), float(p[1]), math.atan2(mid[1], mid[0])))
        last = pts[j]
    ends = [np.array(c[:2]) for c in corners] + [pts[-1]]
    out_poses: list[tuple[float, float, float]] = []
    a = pts[0]
    for k, b in enumerate(ends):
        seg = b - a
        length = float(np.hypot(*seg))
        n = max(1, math.ceil(length / spacing_m))
        th = math.atan2(seg[1], seg[0])
        for i in range(1, n):
            q = a + seg * (i / n)
            out_poses.append((float(q[0]), float(q[1]), th))
        if k < len(corners):
            out_poses.append(corners[k])
        a = b
    return np.array(out_poses).reshape(-1, 3)


def corridor_poses(
    grid: EdgeGrid,
    route: NDArray[np.float64],
    n: int,
    width_m: float,
    heading_sd_rad: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Up to ``n`` free poses within ``width_m`` of a 2D route, headings along it.

    A pose's position is uniform along the route's length and across the corridor; its heading
    is the route's direction there plus a normal error of ``heading_sd_rad``. Points outside
    the free space are drawn again, three rounds at most (a corridor all blocked gives fewer).
    """
    pts = np.asarray(route, dtype=np.float64).reshape(-1, 2)
    seg = np.diff(pts, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    total = float(length.sum())
    if n <= 0 or total <= 1e-9:
        return np.zeros((0, 3))
    cum = np.concatenate([[0.0], np.cumsum(length)])
    got: list[NDArray[np.float64]] = []
    need = n
    for _ in range(3):
        m = 2 * need
        s = rng.uniform(0.0, total, m)
        i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        ok = length[i] > 1e-9
        i, s = i[ok], s[ok]
        u = seg[i] / length[i][:, None]
        off = rng.uniform(-width_m, width_m, len(i))
        xy = (
            pts[i] + u * (s - cum[i])[:, None] + np.column_stack([-u[:, 1], u[:, 0]]) * off[:, None]
        )
        th = np.arctan2(u[:, 1], u[:, 0]) + rng.normal(0.0, heading_sd_rad, len(i))
        free = points_free_many(grid, xy)
        got.append(np.column_stack([xy, th])[free][:need])
        need -= len(got[-1])
        if need <= 0:
            break
    return np.concatenate(got)


def plan_dubins(
    grid: EdgeGrid,
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    radius_m: float,
    sampler: Sampler,
    rng: np.random.Generator,
    *,
    start_heading: float | None = None,
    goal_heading: float | None = None,
    options: DubinsOptions | None = None,
    guide: NDArray[np.float64] | None = None,
) -> DubinsRoute:
    """Search for the shortest free Dubins route from ``start`` to ``goal``.

    Parameters
    ----------
    grid
        The free space's edge grid (:attr:`~uav_planner.geometry.workspace.Workspace.grid`).
    start, goal
        ``(2,)`` positions, metres.
    radius_m
        Turn radius, metres.
    sampler
        Where to sample positions (any sampling recipe's sampler).
    rng
        The run's random generator.
    start_heading, goal_heading
        Headings there, radians anticlockwise from east (``None``: free).
    options
        Budget and parameters.
    guide
        ``(k, 2)`` a 2D route from ``start`` to ``goal`` (metres) to seed the tree along and
        draw :attr:`DubinsOptions.guide_share` of the samples about (``None``: none).

    Returns
    -------
    DubinsRoute
        The best route found (``solved`` False if none within the budget).
    """
    o = options or DubinsOptions()
    step = o.step_m if o.step_m is not None else 4.0 * radius_m
    roots = _ends(np.asarray(start, dtype=np.float64), start_heading, o.headings)
    goals = _ends(np.asarray(goal, dtype=np.float64), goal_heading, o.headings)
    tree = _new_tree(roots, len(roots) + o.iterations)
    # Compiled (or loaded from numba's cache) before the clock starts, as the engine's kernels.
    _extend(grid, tree, np.zeros((0, 3)), goals, radius_m, step, 1, math.inf, SAGITTA_M)
    has_guide = guide is not None and len(guide) >= 2 and o.guide_share > 0
    seeds = np.zeros((0, 3))
    width = o.guide_width_radii * radius_m
    if has_guide:
        assert guide is not None
        seeds = guide_poses(guide, radius_m, 0.5 * step)
        corridor_poses(grid, guide[:2], 1, width, 0.0, np.random.default_rng(0))  # compiled
    t0 = time.perf_counter()
    best = _connect_roots(grid, tree, roots, goals, radius_m)
    first_len = best
    drawn = 0
    while drawn < o.iterations and time.perf_counter() - t0 < o.time_s:
        if o.stop_at_first and math.isfinite(best):
            break
        want = min(o.batch, o.iterations - drawn)
        if len(seeds):  # the guide's poses first, in order, so that the tree grows along it
            batch, seeds = seeds[:want], seeds[want:]
        else:
            k = int(rng.binomial(want, o.guide_share)) if has_guide else 0
            pts, _ = sampler.sample(rng, want - k, best)
            batch = np.column_stack([pts, rng.uniform(0.0, 2.0 * math.pi, len(pts))])
            if k:
                assert guide is not None
                near = corridor_poses(grid, guide, k, width, o.guide_heading_rad, rng)
                batch = np.concatenate([near, batch])
            if len(batch) == 0:
                break
        n = int(tree.state[0])
        k_near = o.k_near or max(1, math.ceil(math.e * (1 + 1 / 3) * math.log(max(n, 2))))
        best = _extend(grid, tree, batch, goals, radius_m, step, k_near, best, SAGITTA_M)
        drawn += len(batch)
        if not math.isfinite(first_len):
            first_len = best
    n = int(tree.state[0])
    if not math.isfinite(best):
        return DubinsRoute(
            False,
            np.zeros((0, 3)),
            np.zeros((0, 4)),
            math.inf,
            radius_m,
            drawn,
            n,
            time.perf_counter() - t0,
            math.inf,
        )
    poses, pieces = _best_chain(tree, goals)
    poses, pieces = _shortcut(grid, poses, pieces, radius_m)
    poses, pieces = _refine(grid, poses, pieces, radius_m)
    length = float(sum(_piece_length(pc, radius_m) for pc in pieces))
    return DubinsRoute(
        True, poses, pieces, length, radius_m, drawn, n, time.perf_counter() - t0, first_len
    )


def _connect_roots(
    grid: EdgeGrid, tree: _Tree, roots: NDArray[np.float64], goals: NDArray[np.float64], r: float
) -> float:
    """Join each root to the goal directly where a free piece does; the best length (or inf)."""
    for j in range(len(roots)):
        for k in range(len(goals)):
            piece = _free_piece(grid, roots[j], goals[k], r)
            if piece is not None and _piece_length(piece, r) < tree.goal_len[j]:
                tree.goal_len[j] = _piece_length(piece, r)
                tree.goal_edge[j, :4], tree.goal_edge[j, 4] = piece, k
    return float(tree.goal_len[: len(roots)].min())


def _best_chain(
    tree: _Tree, goals: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The poses and pieces of the best route in the tree, root to goal."""
    n = int(tree.state[0])
    end = int(np.argmin(tree.cost[:n] + tree.goal_len[:n]))
    chain = [end]
    while tree.parent[chain[-1]] != _NO:
        chain.append(int(tree.parent[chain[-1]]))
    chain.reverse()
    poses = np.concatenate([tree.pos[chain], goals[int(tree.goal_edge[end, 4])][None]])
    pieces = np.concatenate([tree.edge[chain[1:]], tree.goal_edge[end, :4][None]])
    return poses, pieces


def _piece_length(piece: NDArray[np.float64], r: float) -> float:
    return float(piece[1] + piece[2] + piece[3]) * r


def _shortcut(
    grid: EdgeGrid, poses: NDArray[np.float64], pieces: NDArray[np.float64], r: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Greedy shortcuts: from each kept node, the farthest later node a free Dubins path reaches."""
    keep_p, keep_e = [poses[0]], []
    i, m = 0, len(poses) - 1
    while i < m:
        for j in range(m, i, -1):
            if j == i + 1:
                keep_e.append(pieces[i])
                break
            piece = _free_piece(grid, poses[i], poses[j], r)
            old = sum(_piece_length(pc, r) for pc in pieces[i:j])
            if piece is not None and _piece_length(piece, r) < old:
                keep_e.append(piece)
                break
        i = j
        keep_p.append(poses[i])
    return np.array(keep_p), np.array(keep_e)


def _free_piece(
    grid: EdgeGrid, a: NDArray[np.float64], b: NDArray[np.float64], r: float
) -> NDArray[np.float64] | None:
    """The shortest Dubins piece ``(code, t, p, q)`` from pose a to pose b if it is free, else None."""
    ax, ay, ath = float(a[0]), float(a[1]), float(a[2])
    w, t, p, q, _ = shortest(ax, ay, ath, float(b[0]), float(b[1]), float(b[2]), r)
    if w < 0 or not path_free(grid, ax, ay, ath, w, t, p, q, r, SAGITTA_M):
        return None
    return np.array([w, t, p, q], dtype=np.float64)


def _refine(
    grid: EdgeGrid, poses: NDArray[np.float64], pieces: NDArray[np.float64], r: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Local search on the interior nodes of a route.

    Each node's position and heading are nudged while the two pieces through it get shorter
    and stay free, coarse to fine: half a turn radius to 1 m, 20° to 1°.
    """
    poses, pieces = poses.copy(), pieces.copy()
    if len(poses) < 3:
        return poses, pieces
    moves = []
    for dxy, dth in ((r / 2, 0.35), (r / 8, 0.17), (r / 32, 0.05), (1.0, 0.02)):
        for dx, dy, dt in (
            (dxy, 0, 0),
            (-dxy, 0, 0),
            (0, dxy, 0),
            (0, -dxy, 0),
            (0, 0, dth),
            (0, 0, -dth),
        ):
            moves.append(np.array([dx, dy, dt]))
    for move in moves:
        for i in range(1, len(poses) - 1):
            for _ in range(8):  # follow a move while it pays
                old = _piece_length(pieces[i - 1], r) + _piece_length(pieces[i], r)
                cand = poses[i] + move
                if not point_free(grid, cand[0], cand[1]):
                    break
                before = _free_piece(grid, poses[i - 1], cand, r)
                if before is None or _piece_length(before, r) >= old:
                    break
                after = _free_piece(grid, cand, poses[i + 1], r)
                if (
                    after is None
                    or _piece_length(before, r) + _piece_length(after, r) >= old - 1e-6
                ):
                    break
                poses[i], pieces[i - 1], pieces[i] = cand, before, after
    return poses, pieces
