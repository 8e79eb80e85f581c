"""The one RRT* loop, shared by every planner.

Sample → nearest → steer → check → choose parent → insert → rewire → connect to the goal.

Every planner in the package is this loop with a different :class:`~.samplers.Sampler`, as OMPL
makes InformedRRT* a configuration of RRT*. The loop asks the sampler for points in small batches
(so that informed samplers see each new best cost at once), and grows the tree in a JIT-compiled
kernel that checks motions with the workspace's exact segment query. It never touches shapely or
torch. An optional :class:`Observer` is told, batch by batch, of every iteration, rewire and new
best cost, so a recorder can replay the run.

One departure from the textbook loop (:attr:`EngineOptions.steer_candidates`): when the motion
from the nearest node towards a sample is blocked, the step is tried from the next nearest nodes
before the sample is given up. Near a thin wall the nearest node is often on the wall's far side;
textbook RRT* then wastes the sample, and a tree creeping along a corridor beside a wall grows
only from samples that happen to be nearer to its tip than to anything behind the wall.

References
----------
Karaman, Frazzoli, "Sampling-based algorithms for optimal motion planning", IJRR 2011.
"""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..errors import OptionsError
from ..geometry.kernels import EdgeGrid, _dist, segment_free
from ..geometry.workspace import Query, Workspace
from .samplers import Sampler
from .search import EngineOptions, Observer, SearchResult, Status, Termination, Tree

_EPS = 1e-9
_IMPROVED = 1
_LOG_FULL = 2


@njit(cache=True)
def _cell_index(
    x: float, y: float, org: NDArray[np.float64], cs: float, shp: NDArray[np.int64]
) -> tuple[int, int]:
    ix = min(max(int((x - org[0]) / cs), 0), shp[0] - 1)
    iy = min(max(int((y - org[1]) / cs), 0), shp[1] - 1)
    return ix, iy


@njit(cache=True)
def _nearest(
    x: float,
    y: float,
    pos: NDArray[np.float64],
    org: NDArray[np.float64],
    cs: float,
    shp: NDArray[np.int64],
    head: NDArray[np.int64],
    nxt: NDArray[np.int64],
    n_nodes: int,
    out: NDArray[np.int64],
    out_d: NDArray[np.float64],
) -> int:
    """The ``len(out)`` nodes nearest to ``(x, y)`` of the ``n_nodes`` in the tree.

    They go nearest first into ``out``/``out_d``; returns how many were found (fewer when the tree
    is smaller).
    """
    kmax = min(out.shape[0], n_nodes)
    cx, cy = _cell_index(x, y, org, cs, shp)
    m = 0
    for k in range(max(shp[0], shp[1]) + 1):
        for iy in range(cy - k, cy + k + 1):
            if iy < 0 or iy >= shp[1]:
                continue
            edge_row = iy == cy - k or iy == cy + k
            ix = cx - k
            while ix <= cx + k:
                if 0 <= ix < shp[0]:
                    j = head[iy * shp[0] + ix]
                    while j >= 0:
                        d = _dist(x, y, pos[j, 0], pos[j, 1])
                        if m < kmax or d < out_d[m - 1]:
                            # Insert j in the sorted list, dropping the farthest if full.
                            q = m if m < kmax else kmax - 1
                            while q > 0 and out_d[q - 1] > d:
                                out[q] = out[q - 1]
                                out_d[q] = out_d[q - 1]
                                q -= 1
                            out[q] = j
                            out_d[q] = d
                            if m < kmax:
                                m += 1
                        j = nxt[j]
                ix += 1 if (edge_row or k == 0) else 2 * k
        # Nodes in rings beyond k lie at least k cells away.
        if m == kmax and (m == n_nodes or out_d[m - 1] <= k * cs):
            break
    return m


@njit(cache=True)
def _steer(
    g: EdgeGrid,
    pos: NDArray[np.float64],
    sx: float,
    sy: float,
    step: float,
    cand: NDArray[np.int64],
    cand_d: NDArray[np.float64],
) -> tuple[int, float, float]:
    """The first candidate node that can step freely towards ``(sx, sy)``, and the point reached.

    The candidates are ``cand`` (nearest first, ``cand_d`` their distances); returns
    ``(node, x, y)``, or ``(-1, 0, 0)`` if none can. The caller passes slices, not bounds: a
    constant bound is a literal type to numba, and each literal a compilation of its own.

    A function of its own rather than a loop inside :func:`_grow`: with the loop inlined there,
    numba's cached ``_grow`` crashed when loaded by a later process (the test
    ``test_cached_engine_reloads_in_a_new_process`` reproduces it).
    """
    for ci in range(cand.shape[0]):
        j = cand[ci]
        f = min(1.0, step / cand_d[ci])
        xn = pos[j, 0] + (sx - pos[j, 0]) * f
        yn = pos[j, 1] + (sy - pos[j, 1]) * f
        if segment_free(g, pos[j, 0], pos[j, 1], xn, yn):
            return j, xn, yn
    return -1, 0.0, 0.0


@njit(cache=True)
def _unlink(first_child: NDArray[np.int64], next_sib: NDArray[np.int64], p: int, c: int) -> None:
    if first_child[p] == c:
        first_child[p] = next_sib[c]
    else:
        k = first_child[p]
        while next_sib[k] != c:
            k = next_sib[k]
        next_sib[k] = next_sib[c]
    next_sib[c] = -1


class _Params(NamedTuple):
    """The search's constants, as the kernel reads them (lengths in metres).

    Attributes
    ----------
    cell
        Side of the node-bucketing grid's cells.
    step
        Steering step.
    radius
        Rewiring radius (the cap of the shrinking radius when ``gamma`` > 0).
    gamma
        Karaman–Frazzoli's γ for the ``"auto"`` radius; 0 for a fixed radius.
    goal_tolerance
        Distance from which a node connects to the goal.
    refresh
        Relative fall of the best cost that cuts a batch short.
    steer_candidates
        Nodes tried to steer from.
    """

    cell: float
    step: float
    radius: float
    gamma: float
    goal_tolerance: float
    refresh: float
    steer_candidates: int


class _State(NamedTuple):
    """The growing tree and the run's logs, as arrays the kernel updates in place.

    ``counters`` = [nodes, goal nodes, rewires, best goal node]; ``c_best`` = [best cost];
    ``grid_origin``/``grid_shape`` and ``head``/``nxt`` bucket the nodes on a grid of cells
    :attr:`_Params.cell` metres wide (linked lists per cell); the children of each node are a
    linked list (``first_child``/``next_sib``).
    """

    pos: NDArray[np.float64]
    parent: NDArray[np.int64]
    cost: NDArray[np.float64]
    node_iter: NDArray[np.int64]
    first_child: NDArray[np.int64]
    next_sib: NDArray[np.int64]
    grid_origin: NDArray[np.float64]
    grid_shape: NDArray[np.int64]
    head: NDArray[np.int64]
    nxt: NDArray[np.int64]
    goal: NDArray[np.float64]
    goal_nodes: NDArray[np.int64]
    counters: NDArray[np.int64]
    c_best: NDArray[np.float64]
    new_node: NDArray[np.int64]
    best_log: NDArray[np.float64]
    params: _Params


# One kernel, not split into helpers: with each iteration's steps as @njit(cache=True) functions,
# benchmarks/engine_speed.py's RRT* median rose from ~3.0 to ~4.2 ms (~60 % when they took the
# _State), and still ~20 % in CPU time with inline="always"; the results were bit-identical.
@njit(cache=True)
def _grow(  # noqa: PLR0915
    g: EdgeGrid, samples: NDArray[np.float64], it0: int, st: _State, rewires: NDArray[np.int64]
) -> tuple[int, int]:
    """Grow the tree with ``samples``; returns (samples used, code 0 | improved | log full).

    Each sample is one iteration: nearest → steer → check → choose parent → insert → rewire →
    connect to the goal. Returns early when the best cost improves (so the sampler can adapt).
    """
    pos, parent, cost, node_iter = st.pos, st.parent, st.cost, st.node_iter
    first_child, next_sib, head, nxt = st.first_child, st.next_sib, st.head, st.nxt
    org, shp, goal, goal_nodes = st.grid_origin, st.grid_shape, st.goal, st.goal_nodes
    counters, c_best, new_node_log, best_log = st.counters, st.c_best, st.new_node, st.best_log
    prm = st.params
    cs, step, radius, gamma, goal_tol = (
        prm.cell,
        prm.step,
        prm.radius,
        prm.gamma,
        prm.goal_tolerance,
    )
    refresh = prm.refresh
    c_seen = c_best[0]  # the best cost the sampler drew this batch for
    cap = pos.shape[0]
    nb = np.empty(cap, dtype=np.int64)
    nb_cost = np.empty(cap, dtype=np.float64)
    nb_feas = np.empty(cap, dtype=np.int8)  # -1 unknown, 0 blocked, 1 free
    stack = np.empty(cap, dtype=np.int64)
    cand = np.empty(prm.steer_candidates, dtype=np.int64)
    cand_d = np.empty(prm.steer_candidates, dtype=np.float64)
    for s in range(samples.shape[0]):
        it = it0 + s
        new_node_log[it] = -1
        sx, sy = samples[s, 0], samples[s, 1]
        n = counters[0]
        if counters[2] + n > rewires.shape[0] or n >= cap:
            return s, _LOG_FULL
        # Steer from the nearest node; if that motion is blocked, from the next nearest.
        _nearest(sx, sy, pos, org, cs, shp, head, nxt, n, cand[:1], cand_d[:1])
        if cand_d[0] <= _EPS:
            best_log[it] = c_best[0]
            continue
        near, xn, yn = _steer(g, pos, sx, sy, step, cand[:1], cand_d[:1])
        if near < 0 and cand.shape[0] > 1:
            n_cand = _nearest(sx, sy, pos, org, cs, shp, head, nxt, n, cand, cand_d)
            near, xn, yn = _steer(g, pos, sx, sy, step, cand[1:n_cand], cand_d[1:n_cand])
        if near < 0:
            best_log[it] = c_best[0]
            continue
        r = radius
        if gamma > 0.0:
            r = min(gamma * math.sqrt(math.log(n + 1.0) / (n + 1.0)), step)
        # Neighbours within r (the node steered from always takes part).
        k = 0
        reach = math.ceil(r / cs)
        cx, cy = _cell_index(xn, yn, org, cs, shp)
        for iy in range(max(cy - reach, 0), min(cy + reach, shp[1] - 1) + 1):
            for ix in range(max(cx - reach, 0), min(cx + reach, shp[0] - 1) + 1):
                j = head[iy * shp[0] + ix]
                while j >= 0:
                    dj = _dist(xn, yn, pos[j, 0], pos[j, 1])
                    if dj <= r or j == near:
                        nb[k] = j
                        nb_cost[k] = cost[j] + dj
                        nb_feas[k] = 1 if j == near else -1
                        k += 1
                    j = nxt[j]
        # Choose the parent: cheapest cost-to-come first, first free motion wins. The cheapest
        # untried one is found by a scan (ties: the first listed, as a stable sort orders them),
        # not by np.argsort, whose sort compiles for about 1.2 s and usually serves one try.
        best_p = -1
        best_c = math.inf
        while True:
            q = -1
            for i in range(k):
                if nb_feas[i] != 0 and (q < 0 or nb_cost[i] < nb_cost[q]):
                    q = i
            if q < 0:
                break
            j = nb[q]
            if nb_feas[q] < 0:
                nb_feas[q] = 1 if segment_free(g, pos[j, 0], pos[j, 1], xn, yn) else 0
            if nb_feas[q] == 1:
                best_p = j
                best_c = nb_cost[q]
                break
        # Insert.
        pos[n, 0] = xn
        pos[n, 1] = yn
        parent[n] = best_p
        cost[n] = best_c
        node_iter[n] = it
        first_child[n] = -1
        next_sib[n] = first_child[best_p]
        first_child[best_p] = n
        hx, hy = _cell_index(xn, yn, org, cs, shp)
        nxt[n] = head[hy * shp[0] + hx]
        head[hy * shp[0] + hx] = n
        counters[0] = n + 1
        new_node_log[it] = n
        # Rewire the neighbours through the new node where that is cheaper.
        for q in range(k):
            j = nb[q]
            if j == best_p:
                continue
            c_new = best_c + _dist(xn, yn, pos[j, 0], pos[j, 1])
            if c_new >= cost[j] - _EPS:
                continue
            if nb_feas[q] == 0:
                continue
            if nb_feas[q] < 0 and not segment_free(g, xn, yn, pos[j, 0], pos[j, 1]):
                continue
            old = parent[j]
            _unlink(first_child, next_sib, old, j)
            parent[j] = n
            next_sib[j] = first_child[n]
            first_child[n] = j
            delta = cost[j] - c_new
            top = 0
            stack[0] = j
            top = 1
            while top > 0:
                top -= 1
                u = stack[top]
                cost[u] -= delta
                c = first_child[u]
                while c >= 0:
                    stack[top] = c
                    top += 1
                    c = next_sib[c]
            m = counters[2]
            rewires[m, 0] = it
            rewires[m, 1] = j
            rewires[m, 2] = old
            rewires[m, 3] = n
            counters[2] = m + 1
        # Connect to the goal.
        if _dist(xn, yn, goal[0], goal[1]) <= goal_tol and segment_free(
            g, xn, yn, goal[0], goal[1]
        ):
            goal_nodes[counters[1]] = n
            counters[1] += 1
        best = c_best[0]
        best_g = counters[3]
        for gi in range(counters[1]):
            u = goal_nodes[gi]
            c = cost[u] + _dist(pos[u, 0], pos[u, 1], goal[0], goal[1])
            if c < best - _EPS:
                best = c
                best_g = u
        best_log[it] = best
        if best < c_best[0] - _EPS:
            c_best[0] = best
            counters[3] = best_g
            if math.isinf(c_seen) or best < c_seen * (1.0 - refresh):
                return s + 1, _IMPROVED
        else:
            c_best[0] = best
    return samples.shape[0], 0


def _trace(
    pos: NDArray[np.float64], parent: NDArray[np.int64], node: int, goal: NDArray[np.float64]
) -> NDArray[np.float64]:
    chain = []
    while node >= 0:
        chain.append(node)
        node = int(parent[node])
    return np.vstack([pos[chain[::-1]], goal[None]])


def grow_tree(
    ws: Workspace,
    query: Query,
    sampler: Sampler,
    rng: np.random.Generator,
    options: EngineOptions | None = None,
    termination: Termination | None = None,
    observer: Observer | None = None,
) -> SearchResult:
    """Run RRT* from ``query.start`` to ``query.goal`` drawing points from ``sampler``.

    Parameters
    ----------
    ws
        The workspace: free-space queries (metres).
    query
        Start and goal, metres.
    sampler
        Where to sample; see :mod:`.samplers`.
    rng
        The run's random generator (all randomness comes from it).
    options
        Step, rewiring radius, goal tolerance.
    termination
        Iterations, wall-clock budget, first solution.
    observer
        Told of every iteration, rewire and improvement, after each batch.

    Returns
    -------
    SearchResult
        Status, path, costs, timings, the tree and the run's logs.
    """
    opts = options or EngineOptions()
    term = termination or Termination()
    t0 = time.perf_counter()
    n_iter = term.iterations
    # Arrays start small and double as the tree grows, so that a large iteration cap with a
    # short time budget costs only what the search uses.
    cap = min(n_iter, _FIRST_CAPACITY) + 1
    n_log = cap - 1
    start, goal = query.start.astype(np.float64), query.goal.astype(np.float64)
    st = _new_state(ws, goal, _params(ws, opts), cap, n_log)
    samples: NDArray[np.float64] = np.zeros((n_log, 2))
    sources: NDArray[np.int8] = np.zeros(n_log, dtype=np.int8)
    rewires: NDArray[np.int64] = np.zeros((4 * cap, 4), dtype=np.int64)

    if observer is not None:
        observer.on_start(ws, query)
    if not ws.points_free(np.stack([start, goal])).all():
        st.counters[0] = 0
        return _result(
            Status.INVALID_START_GOAL, st, samples, sources, rewires, 0, t0, math.nan, -1
        )
    _plant_root(st, start)

    it = 0
    t_first = math.nan
    it_first = -1
    reported = (0, 0)
    rest: tuple[NDArray[np.float64], NDArray[np.int8]] | None = None  # a batch's unused part
    while it < n_iter:
        if term.time_s is not None and time.perf_counter() - t0 >= term.time_s:
            break
        if rest is None:
            pts, src = sampler.sample(rng, min(opts.batch, n_iter - it), float(st.c_best[0]))
            if len(pts) == 0:
                break
        else:
            (pts, src), rest = rest, None
        st, samples, sources = _with_log_room(st, samples, sources, it + len(pts), n_iter)
        used, code = _grow(ws.grid, np.ascontiguousarray(pts, dtype=np.float64), it, st, rewires)
        samples[it : it + used] = pts[:used]
        sources[it : it + used] = src[:used]
        it += used
        if code == _LOG_FULL:  # grow the arrays, then go on with the rest of the batch
            st, rewires = _with_tree_room(st, rewires, n_iter + 1)
            rest = (pts[used:], src[used:]) if used < len(pts) else None
        if code == _IMPROVED and it_first < 0:
            t_first = time.perf_counter() - t0
            it_first = it - 1
        if observer is not None:
            reported = _report(
                observer, reported, it, st, samples, sources, rewires, code == _IMPROVED
            )
        if code == _IMPROVED and term.first_solution:
            break
    status = Status.SUCCESS if st.counters[3] >= 0 else Status.NO_PATH
    result = _result(status, st, samples, sources, rewires, it, t0, t_first, it_first)
    if observer is not None:
        observer.on_finish(result)
    return result


_FIRST_CAPACITY = 4096
"""Nodes (and iterations) the arrays of a search hold before they first grow."""

_NODE_FILL = {
    "pos": 0.0,
    "parent": -1,
    "cost": 0.0,
    "node_iter": -1,
    "first_child": -1,
    "next_sib": -1,
    "nxt": -1,
    "goal_nodes": 0,
}
"""The per-node arrays of :class:`_State` and the value their unused rows hold."""


def _grown(a: NDArray[Any], size: int, fill: float) -> NDArray[Any]:
    """``a`` with its first axis extended to ``size`` rows of ``fill``."""
    out = np.full((size, *a.shape[1:]), fill, dtype=a.dtype)
    out[: len(a)] = a
    return out


def _params(ws: Workspace, opts: EngineOptions) -> _Params:
    """The kernel's constants for ``opts`` on ``ws``; an ``"auto"`` radius sets γ from its area."""
    radius = opts.rewire_radius_m
    gamma = 0.0
    if radius == "auto":
        gamma = 2.0 * math.sqrt(1.5 * ws.free_area / math.pi)
        radius = opts.step_m
    return _Params(
        cell=float(max(opts.step_m, float(radius))),
        step=float(opts.step_m),
        radius=float(radius),
        gamma=float(gamma),
        goal_tolerance=float(opts.goal_tolerance_m or opts.step_m),
        refresh=float(opts.refresh_fraction),
        steer_candidates=int(opts.steer_candidates),
    )


MAX_GRID_CELLS = 16_000_000
"""Most cells of the node grid (8 bytes each, allocated before the first sample): bounds the step
from below on a map."""


def _node_grid_shape(bounds: tuple[float, float, float, float], cell: float) -> list[int]:
    """Cells along x and y of the node grid over ``bounds`` with cells of ``cell`` metres.

    Raises
    ------
    OptionsError
        The grid would have more than :data:`MAX_GRID_CELLS` cells (the step is too fine).
    """
    xmin, ymin, xmax, ymax = bounds
    w, h = xmax - xmin, ymax - ymin
    shape = [max(1, math.ceil(w / cell)), max(1, math.ceil(h / cell))]
    if shape[0] * shape[1] > MAX_GRID_CELLS:
        least = 1.01 * math.sqrt(w * h / MAX_GRID_CELLS)  # 1 %: room for the cells rounding up
        raise OptionsError(
            f"a step (step_m, --step) of {cell:g} m is too fine for this {w:.0f} m × {h:.0f} m "
            f"map: the node grid would have {shape[0] * shape[1]} cells, more than "
            f"{MAX_GRID_CELLS} (use a step of at least {least:.3g} m)"
        )
    return shape


def _new_state(
    ws: Workspace, goal: NDArray[np.float64], params: _Params, cap: int, n_log: int
) -> _State:
    """An empty tree of room ``cap`` nodes and logs of ``n_log`` iterations on ``ws``'s bounds.

    The node grid covers the workspace's bounding box with cells of ``params.cell`` metres.
    """
    xmin, ymin = ws.bounds[:2]
    shape = _node_grid_shape(ws.bounds, params.cell)
    return _State(
        pos=np.zeros((cap, 2)),
        parent=np.full(cap, -1, dtype=np.int64),
        cost=np.zeros(cap),
        node_iter=np.full(cap, -1, dtype=np.int64),
        first_child=np.full(cap, -1, dtype=np.int64),
        next_sib=np.full(cap, -1, dtype=np.int64),
        grid_origin=np.array([xmin, ymin]),
        grid_shape=np.array(shape, dtype=np.int64),
        head=np.full(shape[0] * shape[1], -1, dtype=np.int64),
        nxt=np.full(cap, -1, dtype=np.int64),
        goal=goal,
        goal_nodes=np.zeros(cap, dtype=np.int64),
        counters=np.array([1, 0, 0, -1], dtype=np.int64),
        c_best=np.array([np.inf]),
        new_node=np.full(n_log, -1, dtype=np.int64),
        best_log=np.full(n_log, np.inf),
        params=params,
    )


def _plant_root(st: _State, start: NDArray[np.float64]) -> None:
    """Make ``start`` (metres) node 0, the root, in its cell of the node grid."""
    xmin, ymin = st.grid_origin
    cs, shape = st.params.cell, st.grid_shape
    st.pos[0] = start
    hx = min(int((start[0] - xmin) / cs), int(shape[0]) - 1)
    hy = min(int((start[1] - ymin) / cs), int(shape[1]) - 1)
    st.head[hy * int(shape[0]) + hx] = 0


def _with_log_room(
    st: _State, samples: NDArray[np.float64], sources: NDArray[np.int8], need: int, n_iter: int
) -> tuple[_State, NDArray[np.float64], NDArray[np.int8]]:
    """The per-iteration logs (the state's and ``samples``/``sources``) with room for ``need``.

    They are returned as they are when they have the room, else at least doubled (at most
    ``n_iter`` iterations).
    """
    if need <= len(samples):
        return st, samples, sources
    size = min(n_iter, max(2 * len(samples), need))
    st = st._replace(
        new_node=_grown(st.new_node, size, -1), best_log=_grown(st.best_log, size, np.inf)
    )
    return st, _grown(samples, size, 0.0), _grown(sources, size, 0)


def _with_tree_room(
    st: _State, rewires: NDArray[np.int64], max_nodes: int
) -> tuple[_State, NDArray[np.int64]]:
    """The node arrays (up to ``max_nodes``) and the rewire log doubled where the kernel ran out."""
    n, n_rw = int(st.counters[0]), int(st.counters[2])
    if n >= len(st.pos):
        size = min(max_nodes, 2 * len(st.pos))
        grown: dict[str, Any] = {f: _grown(getattr(st, f), size, _NODE_FILL[f]) for f in _NODE_FILL}
        st = st._replace(**grown)
    if n_rw + n > len(rewires):
        rewires = _grown(rewires, max(2 * len(rewires), n_rw + n + 1), 0)
    return st, rewires


def _report(
    observer: Observer,
    done: tuple[int, int],
    it: int,
    st: _State,
    samples: NDArray[np.float64],
    sources: NDArray[np.int8],
    rewires: NDArray[np.int64],
    improved: bool,
) -> tuple[int, int]:
    """Tell ``observer`` of iterations ``done[0]`` … ``it`` − 1 and of the rewires since ``done[1]``."""
    n_rw = int(st.counters[2])
    rw = rewires[done[1] : n_rw]
    for i in range(done[0], it):
        node = int(st.new_node[i])
        first_parent = int(st.parent[node]) if node >= 0 else -1
        if node >= 0:
            # Later rewires in the batch may have moved it; the first one says where it began.
            moved = rw[rw[:, 1] == node]
            if len(moved):
                first_parent = int(moved[0, 2])
        where = st.pos[node] if node >= 0 else samples[i]
        observer.on_iteration(i, samples[i], int(sources[i]), node, first_parent, where)
        for row in rw[rw[:, 0] == i]:
            observer.on_rewire(i, int(row[1]), int(row[2]), int(row[3]))
    if improved:
        path = _trace(st.pos, st.parent, int(st.counters[3]), st.goal)
        observer.on_best_cost(it - 1, float(st.best_log[it - 1]), path)
    return it, n_rw


def _result(
    status: Status,
    st: _State,
    samples: NDArray[np.float64],
    sources: NDArray[np.int8],
    rewires: NDArray[np.int64],
    it: int,
    t0: float,
    t_first: float,
    it_first: int,
) -> SearchResult:
    n = int(st.counters[0])
    if status is Status.SUCCESS:
        g = int(st.counters[3])
        path = _trace(st.pos, st.parent, g, st.goal)
        c = float(st.cost[g] + np.hypot(*(st.pos[g] - st.goal)))
    else:
        path, c = np.zeros((0, 2)), math.inf
    return SearchResult(
        status=status,
        path=path,
        cost=c,
        best_cost=st.best_log[:it].copy(),
        iterations=it,
        time_s=time.perf_counter() - t0,
        time_to_first_s=t_first,
        iteration_of_first=it_first,
        tree=Tree(
            st.pos[:n].copy(), st.parent[:n].copy(), st.cost[:n].copy(), st.node_iter[:n].copy()
        ),
        samples=samples[:it].copy(),
        sample_sources=sources[:it].copy(),
        new_node=st.new_node[:it].copy(),
        rewires=rewires[: int(st.counters[2])].copy(),
    )
