"""Planner speed on three_rooms: a cold plan (free space and decomposition or grid built) and a
warm replan (everything cached), before and after the lower doorway closes.

The runtime replans on a fresh ``World.known()`` at every planner event, which may come at
every 128 ms tick, so the warm figure is the one a run pays.  Prints one JSON object per
line: median and min over the repeats [ms].

    python benchmarks/bench_planner.py [--repeats 200]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from common import REPORT, parse_args

from hybridnav.plan import cells, grid, workspace
from hybridnav.plan.cells import CellsPlanner
from hybridnav.plan.grid import GridPlanner, shortest_path_length_m
from hybridnav.protocols import Planner
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.model import World, WorldChange


def emit(name: str, timings_s: list[float]) -> None:
    ms = [t * 1000.0 for t in timings_s]
    REPORT.row(
        {
            "name": name,
            "value": round(statistics.median(ms), 4),
            "unit": "ms",
            "median": round(statistics.median(ms), 4),
            "min": round(min(ms), 4),
            "repeats": len(ms),
        }
    )


def clear_caches() -> None:
    workspace.clear_cache()
    cells.clear_cache()
    grid.clear_cache()


def timings(call: Callable[[], object], repeats: int, cold: bool) -> list[float]:
    """Wall times of ``call``; with ``cold`` every cache is emptied first (off the clock)."""
    out = []
    for _ in range(repeats):
        if cold:
            clear_caches()
        start = time.perf_counter()
        call()
        out.append(time.perf_counter() - start)
    return out


def bench(label: str, planner: Planner, world: World, repeats: int) -> None:
    # a fresh known() per call, as the runtime does
    def plan() -> object:
        return planner.plan(world.known(), world.start, world.goal_m)

    # the first call pays numba's cache load (or compile) and shapely's warm-up, once a process
    emit(f"planner.{label}.first_call", timings(plan, 1, cold=True))
    emit(f"planner.{label}.cold", timings(plan, repeats, cold=True))
    plan()
    emit(f"planner.{label}.warm", timings(plan, repeats, cold=False))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=200, help="timed calls per figure")
    args = parse_args(parser)
    rooms = load_world(resolve_world("three_rooms"))
    closed = rooms.apply(WorldChange(0, "close", "lower"))
    t0 = time.perf_counter()
    grid._compiled()  # numba's import; numba compiles (or loads its cache) at the first plan
    emit("planner.grid.numba_import", [time.perf_counter() - t0])
    for label, planner in (("cells", CellsPlanner()), ("grid_1cm", GridPlanner())):
        bench(f"{label}.three_rooms", planner, rooms, args.repeats)
        bench(f"{label}.three_rooms_lower_closed", planner, closed, args.repeats)
    trap = load_world(resolve_world("three_rooms_u_trap"))

    def metric() -> object:
        return shortest_path_length_m(trap, trap.start.xy_m, trap.goal_m, 0.025)

    metric()
    emit("shortest_path_length.three_rooms_u_trap.5mm.cold", timings(metric, 20, cold=True))
    REPORT.close()


if __name__ == "__main__":
    main()
