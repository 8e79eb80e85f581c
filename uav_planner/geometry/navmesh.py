"""The navigation mesh of a free space: convex polygons, their adjacency, a point locator.

The free space is triangulated (a constrained Delaunay triangulation of its polygons by the CDT
library), and the triangles are merged into convex polygons. :mod:`uav_planner.planning.shortest`
searches it (Polyanya) and caches it on the workspace, once per version of the zones.

References
----------
Cui, Harabor, Grastien, "Compromise-free pathfinding on a navigation mesh", IJCAI 2017.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pythoncdt
import shapely
from numba import njit
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .kernels import _dist, _orient


class NavMesh(NamedTuple):
    """Convex polygons covering a free space, with what the search needs (lengths in metres).

    Polygon ``p`` has the vertices ``poly_verts[poly_start[p]:poly_start[p + 1]]``,
    counter-clockwise; its edge ``i`` runs from its vertex ``i`` to vertex ``i + 1``.

    Attributes
    ----------
    vertices
        ``(V, 2)`` vertex positions.
    poly_start
        ``(P + 1,)`` where each polygon's rows start in the per-edge arrays.
    poly_verts
        Vertex index of each polygon corner.
    poly_nbr
        The polygon across each edge, -1 at the free space's boundary.
    poly_back
        The index of that shared edge in the neighbour.
    corner
        ``(V,)`` whether a path may turn at the vertex: on the boundary, with a free angle of at
        least π (a reflex corner of the free space).
    cell_origin
        ``(2,)`` lower-left corner of the locator grid.
    cell
        ``(1,)`` its cell side.
    cell_shape
        ``(2,)`` its cells along x and y.
    cell_start
        ``(nx*ny + 1,)`` where each cell's polygons start in :attr:`cell_polys`.
    cell_polys
        Polygon indices, cell by cell (every polygon whose bounding box meets the cell).
    tolerance
        ``(1,)`` distance under which a point counts as on a line, metres.
    """

    vertices: NDArray[np.float64]
    poly_start: NDArray[np.int64]
    poly_verts: NDArray[np.int64]
    poly_nbr: NDArray[np.int64]
    poly_back: NDArray[np.int64]
    corner: NDArray[np.bool_]
    cell_origin: NDArray[np.float64]
    cell: NDArray[np.float64]
    cell_shape: NDArray[np.int64]
    cell_start: NDArray[np.int64]
    cell_polys: NDArray[np.int64]
    tolerance: NDArray[np.float64]

    @property
    def polygons(self) -> int:
        """Number of polygons."""
        return len(self.poly_start) - 1


# --- the mesh --------------------------------------------------------------------------------


def build_mesh(free: BaseGeometry) -> NavMesh:
    """Mesh ``free`` (a polygon or multipolygon, metres) into convex polygons.

    A constrained Delaunay triangulation (:func:`_triangulate`), then triangles merged across
    their shared edges while the union stays convex (Hertel–Mehlhorn, longest edges first): fewer,
    larger polygons make fewer search nodes.
    """
    verts, tri, neighbours = _triangulate(free)
    back = _back(neighbours)
    angles = _angles(verts, tri)
    corner = _corners(len(verts), tri, neighbours, angles)
    owner = _merge(verts, tri, neighbours, back, angles)
    start, pverts, pnbr, pback = _polygons(tri, neighbours, back, owner)
    if len(verts):
        (xmin, ymin), (xmax, ymax) = verts.min(axis=0), verts.max(axis=0)
    else:
        xmin = ymin = 0.0
        xmax = ymax = 1.0
    side = max(xmax - xmin, ymax - ymin, 1e-9)
    n = int(np.clip(math.sqrt(max(len(start) - 1, 1)), 1, 1024))
    cell = side / n * 1.0001
    shape = np.array(
        [max(1, math.ceil((xmax - xmin) / cell)), max(1, math.ceil((ymax - ymin) / cell))],
        dtype=np.int64,
    )
    origin = np.array([xmin, ymin], dtype=np.float64)
    cstart, cpolys = _bucket(verts, start, pverts, origin, cell, shape)
    return NavMesh(
        vertices=np.ascontiguousarray(verts),
        poly_start=start,
        poly_verts=pverts,
        poly_nbr=pnbr,
        poly_back=pback,
        corner=corner,
        cell_origin=origin,
        cell=np.array([cell]),
        cell_shape=shape,
        cell_start=cstart,
        cell_polys=cpolys,
        tolerance=np.array([1e-9 * side]),
    )


def _triangulate(
    free: BaseGeometry,
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
    """A constrained Delaunay triangulation of exactly ``free``, by the CDT library (PythonCDT).

    Its vertices are the free space's boundary vertices, each once (rings that touch share
    theirs), and no more: every ring edge is a constraint, and one that crosses another is refused
    rather than split at a new vertex (the rings of a valid polygon never cross; a ring edge that
    runs through a vertex is split there, at that vertex). The whole point set is triangulated
    inside CDT's enclosing triangle; of the regions that the constraints bound, those are kept
    whose largest triangle's centroid lies in ``free`` (a triangle is wholly inside or outside: no
    constraint crosses it). CDT's exact predicates make every triangle counter-clockwise, none of
    them flat.

    Returns
    -------
    vertices, triangles, neighbours
        ``(V, 2)`` positions in metres, ``(T, 3)`` vertex indices, and the triangle across each
        edge ``i`` (from corner ``i`` to ``i + 1``), -1 at the boundary.

    Raises
    ------
    ValueError
        When ``free`` is invalid: two of its rings cross.

    References
    ----------
    Amirkhanov, CDT: constrained Delaunay triangulation, https://github.com/artem-ogre/CDT
    (Sloan's incremental insertion, Anglada's constraint insertion, Shewchuk's predicates).
    """
    rings = shapely.get_rings(shapely.get_parts(free))
    xy, ring = shapely.get_coordinates(rings, return_index=True)
    # One complex number per point sorts as (x, y) pairs do, much faster than unique rows; CDT
    # refuses a point given twice.
    points, inverse = np.unique(xy.view(np.complex128).ravel(), return_inverse=True)
    verts = np.ascontiguousarray(points.view(np.float64).reshape(-1, 2))
    # Each row to the next of its ring (the last row of a ring repeats its first).
    inner = np.flatnonzero(ring[1:] == ring[:-1])
    segments = np.stack([inverse[inner], inverse[inner + 1]], axis=1)
    segments = segments[segments[:, 0] != segments[:, 1]]
    if len(segments) == 0:
        return verts, np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3), dtype=np.int64)
    cdt = pythoncdt.Triangulation(
        pythoncdt.VertexInsertionOrder.AUTO, pythoncdt.IntersectingConstraintEdges.NOT_ALLOWED, 0.0
    )
    # numpy's stubs give arrays the buffer protocol only from Python 3.12 (mypy checks 3.11).
    cdt.insert_vertices(verts)  # type: ignore[call-overload]
    try:
        cdt.insert_edges(segments.astype(np.uintc))
    except RuntimeError as err:  # CDT's IntersectingConstraintsError
        raise ValueError(f"the free space's rings cross: {str(err).splitlines()[0]}") from None
    # Not finalised: the enclosing triangle's corners are vertices 0-2, ``verts`` follow; its
    # neighbour i is across edge i (corner i to i + 1), as here.
    out = cdt.vertices_array(copy=False)
    every = np.stack([out["x"], out["y"]], axis=1)
    out = cdt.triangles_array(copy=False)
    tri = out["vertices"].astype(np.int64)
    neighbours = out["neighbors"].astype(np.int64)
    neighbours[neighbours == pythoncdt.NO_NEIGHBOR] = -1
    # A ring edge through another ring's vertex (where rings touch) is split there into pieces.
    pieces = np.array([(e.v1, e.v2) for e in cdt.piece_to_originals], dtype=np.int64)
    region, largest = _regions(
        every, tri, neighbours, np.vstack([segments + 3, pieces.reshape(-1, 2)])
    )
    centre = every[tri[largest]].mean(axis=1)
    keep = shapely.contains_xy(free, centre[:, 0], centre[:, 1])[region]
    renumber = np.cumsum(keep) - 1
    neighbours = neighbours[keep]
    inside = neighbours >= 0
    inside[inside] = keep[neighbours[inside]]
    return verts, tri[keep] - 3, np.where(inside, renumber[neighbours], -1)


@njit(cache=True)
def _regions(
    verts: NDArray[np.float64],
    tri: NDArray[np.int64],
    neighbours: NDArray[np.int64],
    segments: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Each triangle's region, and each region's largest triangle.

    Triangles are in one region when a chain of shared edges that are no segment joins them.
    """
    nv, nt = len(verts), len(tri)
    # The segments at each vertex (two, or four where rings touch), as CSR lists.
    count = np.zeros(nv + 1, dtype=np.int64)
    for s in range(len(segments)):
        count[segments[s, 0] + 1] += 1
        count[segments[s, 1] + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    other = np.empty(start[-1], dtype=np.int64)
    for s in range(len(segments)):
        u, v = segments[s, 0], segments[s, 1]
        other[fill[u]], other[fill[v]] = v, u
        fill[u] += 1
        fill[v] += 1
    parent = np.arange(nt)
    for t in range(nt):
        for i in range(3):
            q = neighbours[t, i]
            if q <= t:
                continue
            u, v = tri[t, i], tri[t, (i + 1) % 3]
            if v in other[start[u] : start[u + 1]]:
                continue
            a, b = _find(parent, t), _find(parent, q)
            if a != b:  # the least triangle of a region is its root
                parent[max(a, b)] = min(a, b)
    label = np.empty(nt, dtype=np.int64)
    largest = np.empty(nt, dtype=np.int64)
    area = np.empty(nt)
    count_regions = 0
    for t in range(nt):
        p, q, r = verts[tri[t, 0]], verts[tri[t, 1]], verts[tri[t, 2]]
        area[t] = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
        root = _find(parent, t)
        if root == t:
            label[t] = count_regions
            largest[count_regions] = t
            count_regions += 1
        else:
            label[t] = label[root]
            if area[t] > area[largest[label[t]]]:
                largest[label[t]] = t
    return label, largest[:count_regions]


def _back(neighbours: NDArray[np.int64]) -> NDArray[np.int64]:
    """For each triangle edge with a neighbour, the index of that edge in it (-1: none)."""
    t = np.arange(len(neighbours))[:, None, None]
    across = neighbours[np.maximum(neighbours, 0)]  # (T, 3, 3): the neighbours' neighbours
    return np.where(neighbours >= 0, np.argmax(across == t, axis=2), -1)


@njit(cache=True)
def _angles(verts: NDArray[np.float64], tri: NDArray[np.int64]) -> NDArray[np.float64]:
    """``(T, 3)`` each triangle's interior angle at each of its corners, radians."""
    out = np.empty(tri.shape, dtype=np.float64)
    for t in range(len(tri)):
        for i in range(3):
            p, q, r = verts[tri[t, i]], verts[tri[t, (i + 1) % 3]], verts[tri[t, (i + 2) % 3]]
            d1x, d1y, d2x, d2y = q[0] - p[0], q[1] - p[1], r[0] - p[0], r[1] - p[1]
            out[t, i] = math.atan2(abs(d1x * d2y - d1y * d2x), d1x * d2x + d1y * d2y)
    return out


def _corners(
    nv: int, tri: NDArray[np.int64], neighbours: NDArray[np.int64], angles: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Boundary vertices whose triangles' angles add up to π or more (a little less counts)."""
    total = np.bincount(tri.reshape(-1), angles.reshape(-1), minlength=nv)
    on_boundary = np.zeros(nv, dtype=np.bool_)
    edge = np.flatnonzero(neighbours.reshape(-1) < 0)
    on_boundary[tri.reshape(-1)[edge]] = True
    on_boundary[tri[:, [1, 2, 0]].reshape(-1)[edge]] = True
    # Marking a vertex a corner only lets paths turn there: too many costs time, never length.
    return on_boundary & (total > math.pi * (1 - 1e-9))


@njit(cache=True)
def _find(parent: NDArray[np.int64], i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def _merge(
    verts: NDArray[np.float64],
    tri: NDArray[np.int64],
    neighbours: NDArray[np.int64],
    back: NDArray[np.int64],
    angles: NDArray[np.float64],
) -> NDArray[np.int64]:
    """The polygon (a representative triangle) of each triangle after the convex merges.

    An edge is dropped when the angles of the merged polygon at both its ends stay below π;
    each polygon corner's angle is summed over the triangle corners that form it.
    """
    nt = len(tri)
    owner = np.arange(nt)
    acc = np.arange(3 * nt)
    angle = angles.reshape(-1).copy()
    length = np.full(3 * nt, -1.0)
    for t in range(nt):
        for i in range(3):
            if neighbours[t, i] > t:
                a, b = verts[tri[t, i]], verts[tri[t, (i + 1) % 3]]
                length[3 * t + i] = math.hypot(b[0] - a[0], b[1] - a[1])
    limit = math.pi * (1 - 1e-9)
    for h in np.argsort(-length):
        if length[h] < 0:
            break
        t, i = h // 3, h % 3
        q, j = neighbours[t, i], back[t, i]
        if _find(owner, t) == _find(owner, q):
            continue
        # At u = tri[t, i] the corners are (t, i) and (q, j + 1); at v, (t, i + 1) and (q, j).
        ua, ub = _find(acc, 3 * t + i), _find(acc, 3 * q + (j + 1) % 3)
        va, vb = _find(acc, 3 * t + (i + 1) % 3), _find(acc, 3 * q + j)
        if angle[ua] + angle[ub] >= limit or angle[va] + angle[vb] >= limit:
            continue
        owner[_find(owner, q)] = _find(owner, t)
        acc[ub] = ua
        angle[ua] += angle[ub]
        acc[vb] = va
        angle[va] += angle[vb]
    for t in range(nt):
        owner[t] = _find(owner, t)
    return owner


@njit(cache=True)
def _polygons(
    tri: NDArray[np.int64],
    neighbours: NDArray[np.int64],
    back: NDArray[np.int64],
    owner: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """CSR polygons from merged triangles: starts, vertices, neighbours, back edges.

    A polygon's boundary is every edge of its triangles whose other side is in another polygon
    (or none); from each such edge the next starts at its end vertex.
    """
    nt = len(tri)
    pid = np.full(nt, -1, dtype=np.int64)
    npoly = 0
    for t in range(nt):
        if owner[t] == t:
            pid[t] = npoly
            npoly += 1
    count = np.zeros(npoly + 1, dtype=np.int64)
    for t in range(nt):
        p = pid[owner[t]]
        for i in range(3):
            q = neighbours[t, i]
            if q < 0 or owner[q] != owner[t]:
                count[p + 1] += 1
    start = np.cumsum(count)
    # Boundary half-edges of each polygon, then chained by their start vertex.
    fill = start[:-1].copy()
    half = np.empty(start[-1], dtype=np.int64)  # triangle half-edge id 3 t + i
    for t in range(nt):
        p = pid[owner[t]]
        for i in range(3):
            q = neighbours[t, i]
            if q < 0 or owner[q] != owner[t]:
                half[fill[p]] = 3 * t + i
                fill[p] += 1
    verts = np.empty(start[-1], dtype=np.int64)
    local = np.full(3 * nt, -1, dtype=np.int64)
    for p in range(npoly):
        s, e = start[p], start[p + 1]
        h = half[s]
        for k in range(s, e):
            t, i = h // 3, h % 3
            verts[k] = tri[t, i]
            local[h] = k - s
            nxt = tri[t, (i + 1) % 3]
            for c in range(s, e):  # polygons are small: a scan finds the next edge
                g = half[c]
                if tri[g // 3, g % 3] == nxt:
                    h = g
                    break
    nbr = np.full(start[-1], -1, dtype=np.int64)
    bk = np.full(start[-1], -1, dtype=np.int64)
    for p in range(npoly):
        for c in range(start[p], start[p + 1]):
            h = half[c]
            k = start[p] + local[h]
            t, i = h // 3, h % 3
            q = neighbours[t, i]
            if q >= 0:
                nbr[k] = pid[owner[q]]
                bk[k] = local[3 * q + back[t, i]]
    return start, verts, nbr, bk


@njit(cache=True)
def _bucket(
    verts: NDArray[np.float64],
    start: NDArray[np.int64],
    pverts: NDArray[np.int64],
    origin: NDArray[np.float64],
    cell: float,
    shape: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """CSR lists of the polygons whose bounding box meets each cell of the locator grid."""
    nx, ny = shape[0], shape[1]
    npoly = len(start) - 1
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    span = np.empty((npoly, 4), dtype=np.int64)
    for p in range(npoly):
        pts = verts[pverts[start[p] : start[p + 1]]]
        span[p, 0] = min(max(int((pts[:, 0].min() - origin[0]) / cell), 0), nx - 1)
        span[p, 1] = min(max(int((pts[:, 1].min() - origin[1]) / cell), 0), ny - 1)
        span[p, 2] = min(max(int((pts[:, 0].max() - origin[0]) / cell), 0), nx - 1)
        span[p, 3] = min(max(int((pts[:, 1].max() - origin[1]) / cell), 0), ny - 1)
        for iy in range(span[p, 1], span[p, 3] + 1):
            for ix in range(span[p, 0], span[p, 2] + 1):
                count[iy * nx + ix + 1] += 1
    cstart = np.cumsum(count)
    fill = cstart[:-1].copy()
    out = np.empty(cstart[-1], dtype=np.int64)
    for p in range(npoly):
        for iy in range(span[p, 1], span[p, 3] + 1):
            for ix in range(span[p, 0], span[p, 2] + 1):
                c = iy * nx + ix
                out[fill[c]] = p
                fill[c] += 1
    return cstart, out


# --- point location --------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _vertex(m: NavMesh, p: int, i: int) -> int:
    """Vertex index of corner ``i`` (``0 ≤ i < 2k`` for ``k`` corners, taken modulo k) of ``p``."""
    s = m.poly_start[p]
    k = m.poly_start[p + 1] - s
    return m.poly_verts[s + i - k if i >= k else s + i]


@njit(cache=True)
def _containing(m: NavMesh, x: float, y: float) -> NDArray[np.int64]:
    """Every polygon that holds (x, y), boundary included (within the mesh's tolerance)."""
    ix = int((x - m.cell_origin[0]) / m.cell[0])
    iy = int((y - m.cell_origin[1]) / m.cell[0])
    if not (0 <= ix < m.cell_shape[0] and 0 <= iy < m.cell_shape[1]):
        return np.zeros(0, dtype=np.int64)
    c = iy * m.cell_shape[0] + ix
    found = []
    tol = m.tolerance[0]
    for j in range(m.cell_start[c], m.cell_start[c + 1]):
        p = m.cell_polys[j]
        k = m.poly_start[p + 1] - m.poly_start[p]
        inside = True
        for i in range(k):
            a = m.vertices[_vertex(m, p, i)]
            b = m.vertices[_vertex(m, p, i + 1)]
            if _orient(a[0], a[1], b[0], b[1], x, y) < -tol * _dist(a[0], a[1], b[0], b[1]):
                inside = False
                break
        if inside:
            found.append(p)
    out = np.empty(len(found), dtype=np.int64)
    for k in range(len(found)):
        out[k] = found[k]
    return out
