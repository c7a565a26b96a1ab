"""CellsPlanner: the paper's planner, a cell decomposition of the known workspace (§2.1).

The deliberative module of Low, Leow & Ang (2002) plans on a cell decomposition and hands
the reactive layer only a few checkpoints (in the three rooms: the two doorways and the
goal), leaving the metres between them to target reaching and obstacle avoidance.
"""

from __future__ import annotations

import heapq
import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely  # type: ignore[import-untyped, unused-ignore]

from hybridnav.errors import HybridNavError, check_number
from hybridnav.plan.workspace import Workspace, contains_point, segments_visible, workspace
from hybridnav.plugins import planners
from hybridnav.signals import Checkpoints, FloatArray, Pose
from hybridnav.world.geometry import clearance
from hybridnav.world.model import World

IntArray = npt.NDArray[np.int64]

_X_TOL_M = 1e-9
"""Vertex abscissae closer than this are one cut; shared boundaries shorter are no portal."""

_PORTAL_SPACING_M = 0.05
"""Route-costing samples along a portal are at most this far apart."""

_CACHE_SIZE = 16

_NO_SAMPLES = np.zeros(0, dtype=np.int64)


@dataclass(frozen=True, slots=True, eq=False)
class Decomposition:
    """Vertical trapezoidal (slab) decomposition of a free space F, and its route graph.

    Attributes:
        cells: ``(N,)`` shapely polygons, each convex (prepared).
        portal_xy: ``(M, 2)`` midpoints of the portals [m]: where routes cross them.
        portal_length_m: ``(M,)`` their lengths [m].
        cell_portals: per cell, the indices of the portals on its boundary.
        sample_xy: ``(S, 2)`` points spread along the portals, ends and midpoint included
            [m]: the nodes of the graph that costs routes.
        sample_portal: ``(S,)`` the portal of each sample.
        cell_samples: per cell, the samples on its portals.
        indptr, neighbour, weight_m: the graph's edges in CSR form: sample ``u`` joins
            ``neighbour[indptr[u]:indptr[u + 1]]`` (samples of the other portals of a cell
            they share) at those distances [m].
    """

    cells: npt.NDArray[np.object_]
    portal_xy: FloatArray
    portal_length_m: FloatArray
    cell_portals: tuple[tuple[int, ...], ...]
    sample_xy: FloatArray
    sample_portal: IntArray
    cell_samples: tuple[IntArray, ...]
    indptr: IntArray
    neighbour: IntArray
    weight_m: FloatArray


def slab_cuts(free: shapely.Geometry) -> FloatArray:
    """The sorted distinct abscissae of F's vertices [m]: where the slabs begin and end."""
    xs = np.unique(shapely.get_coordinates(free)[:, 0])
    if len(xs) == 0:
        return xs
    keep = np.concatenate([[True], np.diff(xs) > _X_TOL_M])
    return np.asarray(xs[keep], dtype=np.float64)


def side_intervals(cells: npt.NDArray[np.object_], x_m: FloatArray) -> FloatArray:
    """``(N, 2)`` ``[y_low, y_high]`` of each cell's vertices at abscissa ``x_m[i]`` [m].

    A convex cell meets a vertical line in one segment; ``[inf, -inf]`` where it only
    touches the line elsewhere (a cell with no vertex there).
    """
    coords, owner = shapely.get_coordinates(cells, return_index=True)
    on_side = np.abs(coords[:, 0] - x_m[owner]) < _X_TOL_M
    interval = np.empty((len(cells), 2))
    interval[:, 0], interval[:, 1] = np.inf, -np.inf
    np.minimum.at(interval[:, 0], owner[on_side], coords[on_side, 1])
    np.maximum.at(interval[:, 1], owner[on_side], coords[on_side, 1])
    return interval


def slabs(free: shapely.Geometry, xs_m: FloatArray) -> npt.NDArray[np.object_]:
    """F cut into the slabs between consecutive ``xs_m``: one geometry per slab.

    GEOS's rectangle clip is several times faster than an intersection, but may return an
    invalid polygon (two cells touching at a point, as over and under a disc): those slabs
    are cut again by the robust intersection.
    """
    y0, y1 = shapely.bounds(free)[[1, 3]]
    bounds = zip(xs_m[:-1].tolist(), xs_m[1:].tolist(), strict=True)
    pieces = np.array([shapely.clip_by_rect(free, a, y0 - 1.0, b, y1 + 1.0) for a, b in bounds])
    bad = np.flatnonzero(~shapely.is_valid(pieces))
    if len(bad):
        boxes = shapely.box(xs_m[bad], y0 - 1.0, xs_m[bad + 1], y1 + 1.0)
        pieces[bad] = shapely.intersection(free, boxes)
    return pieces


def portal_samples(
    low_m: FloatArray, high_m: FloatArray, spacing_m: float
) -> tuple[FloatArray, IntArray]:
    """Ordinates [m] along each portal ``[low, high]``, at most ``spacing_m`` apart.

    An even number of intervals, so the ends and the midpoint are always samples.  Returns
    the ordinates and the portal of each.
    """
    intervals = 2 * np.maximum(1, np.ceil((high_m - low_m) / (2.0 * spacing_m))).astype(np.int64)
    portal = np.repeat(np.arange(len(low_m)), intervals + 1)
    first = np.concatenate([[0], np.cumsum(intervals + 1)[:-1]])
    fraction = (np.arange(len(portal)) - first[portal]) / intervals[portal]
    return low_m[portal] + fraction * (high_m - low_m)[portal], portal


def decompose(free: shapely.Geometry) -> Decomposition:
    """Cut F at every vertex abscissa; each piece of a slab is a convex cell.

    Between two cuts no vertex of F lies strictly inside a slab, so each piece is bounded by
    two vertical lines and two edges of F: a trapezoid.  Portals are the vertical segments
    of positive length that cells of adjacent slabs share.
    """
    xs = slab_cuts(free)
    if len(xs) < 2:
        none = np.zeros(0, dtype=np.int64)
        return Decomposition(
            np.empty(0, dtype=object), np.zeros((0, 2)), np.zeros(0), (), np.zeros((0, 2)),
            none, (), np.zeros(1, dtype=np.int64), none, np.zeros(0),
        )  # fmt: skip
    parts, slab = shapely.get_parts(slabs(free, xs), return_index=True)
    # the cut also returns the boundary lines F shares with a cut: keep polygons of area
    is_cell = (shapely.get_type_id(parts) == 3) & (shapely.area(parts) > _X_TOL_M**2)
    cells, slab = parts[is_cell], slab[is_cell]
    shapely.prepare(cells)
    left = side_intervals(cells, xs[slab])
    right = side_intervals(cells, xs[slab + 1])
    # pairs (a, b) with b in the slab right of a's: the overlap of a's right and b's left side
    a, b = np.nonzero(slab[None, :] == slab[:, None] + 1)
    low = np.maximum(right[a, 0], left[b, 0])
    high = np.minimum(right[a, 1], left[b, 1])
    shared = high - low > _X_TOL_M
    a, b, low, high = a[shared], b[shared], low[shared], high[shared]
    portal_x = xs[slab[a] + 1]
    cell_portals: list[list[int]] = [[] for _ in range(len(cells))]
    for k, (ca, cb) in enumerate(zip(a.tolist(), b.tolist(), strict=True)):
        cell_portals[ca].append(k)
        cell_portals[cb].append(k)
    sample_y, sample_portal = portal_samples(low, high, _PORTAL_SPACING_M)
    sample_xy = np.column_stack([portal_x[sample_portal], sample_y])
    first = np.searchsorted(sample_portal, np.arange(len(low) + 1))
    cell_samples = tuple(
        np.concatenate([_NO_SAMPLES, *(np.arange(first[p], first[p + 1]) for p in members)])
        for members in cell_portals
    )
    # every pair of samples on different portals of a cell sees the other: an edge
    sources, targets = [], []
    for samples in cell_samples:
        u, v = np.repeat(samples, len(samples)), np.tile(samples, len(samples))
        other = sample_portal[u] != sample_portal[v]
        sources.append(u[other])
        targets.append(v[other])
    source = np.concatenate([np.zeros(0, dtype=np.int64), *sources])
    target = np.concatenate([np.zeros(0, dtype=np.int64), *targets])
    order = np.argsort(source, kind="stable")
    source, target = source[order], target[order]
    return Decomposition(
        cells=cells,
        portal_xy=np.column_stack([portal_x, (low + high) / 2.0]),
        portal_length_m=high - low,
        cell_portals=tuple(tuple(m) for m in cell_portals),
        sample_xy=sample_xy,
        sample_portal=sample_portal,
        cell_samples=cell_samples,
        indptr=np.searchsorted(source, np.arange(len(sample_xy) + 1)).astype(np.int64),
        neighbour=target,
        weight_m=np.linalg.norm(sample_xy[source] - sample_xy[target], axis=1),
    )


_decompositions: OrderedDict[bytes, Decomposition] = OrderedDict()


def decomposition(ws: Workspace) -> Decomposition:
    """The (cached) decomposition of ``ws.free``."""
    cached = _decompositions.get(ws.key)
    if cached is not None:
        _decompositions.move_to_end(ws.key)
        return cached
    result = decompose(ws.free)
    _decompositions[ws.key] = result
    if len(_decompositions) > _CACHE_SIZE:
        _decompositions.popitem(last=False)
    return result


def clear_cache() -> None:
    """Forget every cached decomposition (the workspaces stay cached)."""
    _decompositions.clear()


def containing_cells(dec: Decomposition, xy_m: FloatArray) -> list[int]:
    """Indices of the cells containing ``xy_m`` (several on a shared side)."""
    if len(dec.cells) == 0:
        return []
    inside = shapely.intersects_xy(dec.cells, float(xy_m[0]), float(xy_m[1]))
    return [int(i) for i in np.flatnonzero(inside)]


def entry(
    dec: Decomposition, ws: Workspace, xy_m: FloatArray, *, must_see: bool
) -> tuple[FloatArray, list[int]] | None:
    """Where a point outside F joins the decomposition: a point of the nearest cell it sees.

    Cells are tried nearest first; the segment from ``xy_m`` to the cell's nearest point must
    lie in ``ws.reach``.  Without ``must_see`` the nearest cell is used when none is seen
    (a start in contact with a wall must still get a way out).  None if there is no cell.
    """
    if len(dec.cells) == 0:
        return None
    point = shapely.Point(float(xy_m[0]), float(xy_m[1]))
    order = np.argsort(shapely.distance(dec.cells, point))
    nearest = shapely.get_coordinates(shapely.shortest_line(point, dec.cells[order]))[1::2]
    seen = np.flatnonzero(segments_visible(ws.reach, xy_m, nearest))
    if len(seen):
        k = int(seen[0])
    elif must_see:
        return None
    else:
        k = 0
    q = nearest[k]
    return q, containing_cells(dec, q) or [int(order[k])]


def route(
    dec: Decomposition,
    start_cells: list[int],
    start_m: FloatArray,
    goal_cells: list[int],
    goal_m: FloatArray,
) -> list[int] | None:
    """Indices of the portal samples on the shortest route from ``start_m`` to ``goal_m``
    (one per portal crossed; ``dec.sample_portal`` names the portals), or None.

    A* (Euclidean heuristic) over the portal samples: ``start_m`` lies in every cell of
    ``start_cells``, ``goal_m`` in every cell of ``goal_cells``, and points of one convex
    cell see each other, so edges join them.  Costing on samples spread along each portal,
    not on its midpoint alone, lets the shorter side of an obstacle win.
    """
    if set(start_cells) & set(goal_cells):
        return []
    n = len(dec.sample_xy)
    start, goal = n, n + 1
    goal_edges = {
        int(s): math.dist(dec.sample_xy[s], goal_m) for c in goal_cells for s in dec.cell_samples[c]
    }
    to_goal = [*np.linalg.norm(dec.sample_xy - goal_m, axis=1).tolist(), 0.0, 0.0]
    cost = {start: 0.0}
    parent: dict[int, int] = {}
    heap: list[tuple[float, int]] = []
    for c in start_cells:
        for s in dec.cell_samples[c].tolist():
            d = math.dist(start_m, dec.sample_xy[s])
            if d < cost.get(s, math.inf):
                cost[s], parent[s] = d, start
                heapq.heappush(heap, (d + to_goal[s], s))
    done: set[int] = set()
    indptr, neighbour, weight = dec.indptr, dec.neighbour, dec.weight_m
    while heap:
        _, u = heapq.heappop(heap)
        if u == goal:
            path = []
            u = parent[goal]
            while u != start:
                path.append(u)
                u = parent[u]
            return path[::-1]
        if u in done:
            continue
        done.add(u)
        lo, hi = indptr[u], indptr[u + 1]
        edges = list(zip(neighbour[lo:hi].tolist(), weight[lo:hi].tolist(), strict=True))
        if u in goal_edges:
            edges.append((goal, goal_edges[u]))
        d = cost[u]
        for v, w in edges:
            if d + w < cost.get(v, math.inf):
                cost[v], parent[v] = d + w, u
                heapq.heappush(heap, (d + w + to_goal[v], v))
    return None


def line_of_sight(points_m: FloatArray, in_free: npt.NDArray[np.bool_], ws: Workspace) -> list[int]:
    """Indices of the route points kept: from each, jump to the farthest one it sees.

    A leg between two points flagged ``in_free`` must lie in F; a leg from or to another
    point (a start near a wall, a goal in a narrow spot, a passage's centre) must lie in
    ``ws.reach``.  The next point is always a valid jump: consecutive route points share a
    convex cell, or a merge checked that they see each other.
    """
    kept = [0]
    i, last = 0, len(points_m) - 1
    while i < last:
        later = points_m[i + 1 :]
        in_f = in_free[i] & in_free[i + 1 :]
        seen = np.zeros(len(later), dtype=bool)
        if np.any(in_f):
            seen[in_f] = segments_visible(ws.free, points_m[i], later[in_f])
        if not np.all(in_f):
            seen[~in_f] = segments_visible(ws.reach, points_m[i], later[~in_f])
        hits = np.flatnonzero(seen)
        i = i + 1 + (int(hits[-1]) if len(hits) else 0)
        kept.append(i)
    return kept


def merge_close(
    points_m: FloatArray,
    prev_m: FloatArray,
    region: shapely.Geometry,
    merge_distance_m: float,
    mergeable: npt.NDArray[np.bool_] | None = None,
) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Merge consecutive points closer than ``merge_distance_m`` into their midpoint.

    The last point (the goal) never merges, nor do points outside ``mergeable``.  A merge
    happens only if the midpoint sees the point before it (``prev_m`` for the first) and the
    one after the pair in ``region``: the two ends of a doorway passage become one point
    in the doorway.  Returns the points and which of them are midpoints.
    """
    ok = np.ones(len(points_m), dtype=bool) if mergeable is None else mergeable
    out: list[FloatArray] = []
    merged: list[bool] = []
    prev = prev_m
    i, n = 0, len(points_m)
    while i < n:
        a = points_m[i]
        if i + 2 < n and ok[i] and ok[i + 1] and math.dist(a, points_m[i + 1]) < merge_distance_m:
            mid = (a + points_m[i + 1]) / 2.0
            legs = segments_visible(region, np.stack([prev, mid]), np.stack([mid, points_m[i + 2]]))
            if np.all(legs):
                out.append(mid)
                merged.append(True)
                prev, i = mid, i + 2
                continue
        out.append(a)
        merged.append(False)
        prev, i = a, i + 1
    return np.array(out, dtype=np.float64).reshape(-1, 2), np.array(merged, dtype=bool)


_RING_DIRECTIONS = 16
_RING_STEPS = 4


def keep_clear(
    checkpoints: FloatArray, start_m: FloatArray, ws: Workspace, clearance_m: float
) -> FloatArray:
    """Move each intermediate checkpoint closer than ``clearance_m`` to a solid (a jamb, a
    corner) to the nearby point that keeps the most clearance up to ``clearance_m``.

    Line of sight puts a checkpoint where the route must turn, which is a vertex of F: a
    grown jamb's or corner's, exactly ``robot_radius_m + margin_m`` from the solid; a robot
    that turns there cuts it.  Candidates lie on rings around the checkpoint out to sqrt(2)
    times the shortfall; one is taken only if the legs from the checkpoint before (the start for the
    first, in ``ws.reach``) and to the one after stay in F, so the plan stays valid.  The goal
    never moves.
    """
    out = checkpoints.copy()
    angles = np.linspace(0.0, 2.0 * math.pi, _RING_DIRECTIONS, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles)])
    for i in range(len(out) - 1):
        point = out[i]
        gap = float(clearance(point.reshape(1, 2), ws.geometry)[0])
        if gap >= clearance_m:
            continue
        # out to sqrt(2) x the shortfall: in a corner the way out is the diagonal
        reach_m = math.sqrt(2.0) * (clearance_m - gap)
        radii = reach_m * np.arange(1, _RING_STEPS + 1) / _RING_STEPS
        candidates = (point + radii[:, None, None] * ring[None, :, :]).reshape(-1, 2)
        prev = start_m if i == 0 else out[i - 1]
        region = ws.reach if i == 0 else ws.free
        ok = segments_visible(region, prev, candidates) & segments_visible(
            ws.free, candidates, out[i + 1]
        )
        if not ok.any():
            continue
        candidates = candidates[ok]
        score = np.minimum(clearance(candidates, ws.geometry), clearance_m)
        best = np.flatnonzero(score >= score.max() - 1e-9)
        shift = np.linalg.norm(candidates[best] - point, axis=1)
        choice = candidates[best[int(np.argmin(shift))]]
        if score.max() > gap:
            out[i] = choice
    return out


def doorway_axes(world: World) -> list[tuple[FloatArray, FloatArray]]:
    """Each open doorway's centre and unit normal (across the gap, the way through) [m]."""
    axes = []
    for door in world.doorways:
        if not door.is_open:
            continue
        edges = np.diff(np.vstack([door.polygon_m, door.polygon_m[:1]]), axis=0)
        along = edges[int(np.argmax(np.linalg.norm(edges, axis=1)))]
        normal = np.array([-along[1], along[0]]) / np.linalg.norm(along)
        axes.append((np.asarray(door.center_m, dtype=np.float64), normal))
    return axes


def through_doorways(
    checkpoints: FloatArray,
    start_m: FloatArray,
    world: World,
    ws: Workspace,
    approach_m: float,
) -> FloatArray:
    """Send the robot straight through each doorway the plan crosses: an approach checkpoint
    ``approach_m`` before the gap's centre on its normal and an exit one as far beyond,
    in place of the checkpoints the plan had within ``approach_m`` of the centre.

    A plan that turns in a doorway has the robot turn in the gap, where a jamb is a
    robot's radius away: on generated floor plans most contacts were with jambs.  The pair
    is used only where every leg it makes lies in F (from the start, in ``ws.reach``).
    """
    out = [np.asarray(p, dtype=np.float64) for p in checkpoints]
    for centre, normal in doorway_axes(world):
        points = [start_m, *out]
        near = [  # never the start or the goal
            i for i in range(1, len(points) - 1) if np.linalg.norm(points[i] - centre) <= approach_m
        ]
        crossing = None
        for i in range(len(points) - 1):
            a, b = points[i], points[i + 1]
            side_a, side_b = np.dot(a - centre, normal), np.dot(b - centre, normal)
            if side_a * side_b < 0 and np.linalg.norm((a + b) / 2 - centre) <= 2 * approach_m:
                crossing = i
                break
        if near:
            first, last = min(near), max(near)
        elif crossing is not None:
            first, last = crossing + 1, crossing
        else:
            continue
        before, after = points[first - 1], points[last + 1]
        way = normal if np.dot(after - before, normal) >= 0 else -normal
        pair = np.vstack([centre - approach_m * way, centre + approach_m * way])
        legs_a = np.vstack([before, pair])
        legs_b = np.vstack([pair, after])
        region = ws.reach if first == 1 else ws.free
        first_leg = segments_visible(region, legs_a[:1], legs_b[:1])
        if first_leg.all() and segments_visible(ws.free, legs_a[1:], legs_b[1:]).all():
            points = [*points[:first], pair[0], pair[1], *points[last + 1 :]]
            out = points[1:]
    return np.array(out, dtype=np.float64).reshape(-1, 2)


@planners.register("cells")
class CellsPlanner:
    """Checkpoints through a vertical trapezoidal decomposition of the free space.

    1. The known solids are grown by ``robot_radius_m + margin_m`` (:mod:`.workspace`) and
       the free space F is cut at every vertex abscissa into convex cells (slabs).
    2. Portals are the vertical sides adjacent cells share.  A* over points spread along
       the portals (ends and midpoints, every 5 cm or closer), joined when they bound a
       common cell, picks the sequence of portals of the shortest route.
    3. The route is laid through the chosen portals' midpoints, away from the walls, and
       a passage (consecutive portals shorter than ``merge_distance_m`` and closer than
       it: the two ends of a doorway) becomes one point, its centre, if that point sees
       its neighbours in F, with the margin kept.  Where the route turns sharply in a
       doorway the centre does not see the next point with margin to spare, and both ends
       stay: a robot that takes the centre 2 cm early and then turns hard would cut the
       jamb (measured: Fig. 9's upper doorway went from 50 % to 100 % success).
    4. A greedy line of sight in F (from each checkpoint, the farthest route point it
       sees) keeps only the points where the route must turn, and checkpoints still
       closer than ``merge_distance_m`` merge into their midpoint as in step 3.

    In the three rooms this gives the paper's plan: the west doorway's centre, the lower
    doorway's centre, the goal.  Two departures from the plainest version (Dijkstra on the
    portal midpoints, line of sight, then merging) are deliberate: midpoint-only costs
    misjudge tall portals and can send the route round the longer side of an obstacle; and
    merging only after the line of sight finds no pair to merge at the lower doorway (the
    goal is in sight from its near end, so the far end is dropped) and leaves a checkpoint
    at the passage's mouth rather than in the doorway.

    A start outside F (replanning from a doorway, or near a wall) joins the nearest cell it
    sees; a start in contact with a solid joins the nearest cell regardless, so the robot
    still gets a way out.  A goal outside F joins a cell only if it sees one.  A passage
    narrower than ``2 * (robot_radius_m + margin_m)`` is closed to this planner even when
    the robot would fit.

    Plans are for the known static world: moving obstacles are ignored, even known ones.
    The free space and the decomposition are cached per world state, so a replan on an
    unchanged world costs a cell lookup, a small A* and a few visibility tests.

    5. Beyond the paper, a checkpoint left closer than ``robot_radius_m + margin_m +
       checkpoint_margin_m`` to a solid (at a jamb or a corner, where the route turns) moves
       to the nearby point with the most clearance up to that, its legs kept in F
       (:func:`keep_clear`); 0 keeps the paper's checkpoints.

    Args:
        robot_radius_m: the robot's radius [m] (the robot preset's ``radius_m``).
        margin_m: extra clearance the route keeps beyond the radius [m].
        merge_distance_m: checkpoints closer than this merge into one [m]; 0: never.
        checkpoint_margin_m: the clearance checkpoints keep beyond the route's [m]; 0: none.
        doorway_approach_m: the approach and exit checkpoints' distance from a doorway's
            centre [m]; 0: none.
        portal_points: where the route crosses a portal taller than ``merge_distance_m``:
            ``midpoint`` (the paper's plainest reading) or ``sample`` (where the A* route
            crossed it, so the plan is not drawn off the way by a room-high slab side).

    Raises:
        HybridNavError: a parameter is out of range (naming ``planner.<field>``).
    """

    def __init__(
        self,
        robot_radius_m: float = 0.025,
        margin_m: float = 0.01,
        merge_distance_m: float = 0.1,
        checkpoint_margin_m: float = 0.02,
        doorway_approach_m: float = 0.06,
        portal_points: str = "sample",
    ) -> None:
        self.robot_radius_m = check_number("planner.robot_radius_m", robot_radius_m, gt=0.0)
        self.margin_m = check_number("planner.margin_m", margin_m, ge=0.0)
        self.merge_distance_m = check_number("planner.merge_distance_m", merge_distance_m, ge=0.0)
        self.checkpoint_margin_m = check_number(
            "planner.checkpoint_margin_m", checkpoint_margin_m, ge=0.0
        )
        self.doorway_approach_m = check_number(
            "planner.doorway_approach_m", doorway_approach_m, ge=0.0
        )
        if portal_points not in ("midpoint", "sample"):
            raise HybridNavError(
                f"planner.portal_points: must be 'midpoint' or 'sample', got {portal_points!r}"
            )
        self.portal_points = portal_points

    def plan(self, world: World, start: Pose, goal_xy_m: FloatArray) -> Checkpoints:
        """Checkpoints ``(K, 2)`` [m] from ``start`` to ``goal_xy_m`` on the known ``world``.

        The last checkpoint is exactly ``goal_xy_m``.  An unreachable goal (inside a solid,
        closer than the robot's radius to one, or not connected to the start) gives an empty
        ``(0, 2)`` array rather than an exception: the runtime stops the robot.
        """
        goal = np.asarray(goal_xy_m, dtype=np.float64).reshape(2)
        unreachable = np.zeros((0, 2))
        ws = workspace(world, self.robot_radius_m, self.margin_m)
        if not ws.fits(goal):
            return unreachable
        dec = decomposition(ws)
        start_m = start.xy_m
        ends: list[tuple[FloatArray, list[int], bool]] = []
        for xy, is_goal in ((start_m, False), (goal, True)):
            cells = containing_cells(dec, xy) if contains_point(ws.free, xy) else []
            joined = (xy, cells) if cells else entry(dec, ws, xy, must_see=is_goal)
            if joined is None:
                return unreachable
            ends.append((*joined, bool(cells)))
        (start_q, start_cells, start_in_f), (goal_q, goal_cells, goal_in_f) = ends
        found = route(dec, start_cells, start_q, goal_cells, goal_q)
        if found is None:
            return unreachable
        samples = np.asarray(found, dtype=np.int64)
        portals = dec.sample_portal[samples]
        crossings = dec.portal_xy[portals]
        if self.portal_points == "sample":
            # a tall portal's midpoint can lie far off the way (a room-high slab side):
            # cross it where the shortest route does; a passage keeps its centre
            tall = dec.portal_length_m[portals] >= self.merge_distance_m
            crossings[tall] = dec.sample_xy[samples[tall]]
        points = np.vstack([start_m, start_q, crossings, goal_q, goal])
        in_free = np.ones(len(points), dtype=bool)
        in_free[0], in_free[-1] = start_in_f, goal_in_f
        if self.merge_distance_m > 0.0:
            # a doorway is a passage: consecutive short portals close together become its centre
            middle, merged = merge_close(
                points[2:-1],
                start_q,
                ws.free,
                self.merge_distance_m,
                np.append(dec.portal_length_m[portals] < self.merge_distance_m, False),
            )
            points = np.vstack([points[:2], middle, points[-1:]])
            in_free = np.concatenate([in_free[:2], ~merged, in_free[-1:]])
        # an end inside F is its own entry point: drop the repeat
        distinct = np.concatenate([[True], np.any(points[1:] != points[:-1], axis=1)])
        points, in_free = points[distinct], in_free[distinct]
        kept = line_of_sight(points, in_free, ws)
        checkpoints = points[kept[1:]] if len(kept) > 1 else goal.reshape(1, 2)
        if self.merge_distance_m > 0.0:
            checkpoints, _ = merge_close(checkpoints, start_m, ws.free, self.merge_distance_m)
        checkpoints[-1] = goal
        if self.doorway_approach_m > 0.0:
            checkpoints = through_doorways(checkpoints, start_m, world, ws, self.doorway_approach_m)
        if self.checkpoint_margin_m > 0.0:  # neither moves the goal
            growth_m = self.robot_radius_m + self.margin_m + self.checkpoint_margin_m
            checkpoints = keep_clear(checkpoints, start_m, ws, growth_m)
        return checkpoints
