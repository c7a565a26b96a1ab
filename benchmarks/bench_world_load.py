"""World-file loading at the limits: the largest worlds of each kind a file may hold, and the
hostile files that must fail fast (issue 14: an alias bomb, a 10 MB file).

Every world is generated into a temporary folder; each figure is the median wall time of
``load_world`` on it [ms], with the file's size and what loading said (``ok`` or the start of
the one-line error).  Every figure should stay under a second.

    python benchmarks/bench_world_load.py [--repeats 5] [--only NAME]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from common import REPORT, parse_args

from hybridnav.errors import HybridNavError
from hybridnav.world.files import (
    MAX_CHECKPOINTS,
    MAX_POLYGON_POINTS,
    MAX_WORLD_BYTES,
    MAX_WORLD_VALUES,
    load_world,
    resolve_world,
)

HEADER = """\
schema: hybridnav.world
schema_version: 1
bounds_m: {x_min: 0.0, y_min: 0.0, x_max: 1000.0, y_max: 1000.0}
start: {xy_m: [0.05, 0.05], heading_rad: 0.0}
goal_m: [0.15, 0.05]
"""


def fill(
    head: str, items: Callable[[int], str], tail: str = "", limit: int = MAX_WORLD_BYTES
) -> str:
    """``head`` and as many ``items(i)`` lines as fit in ``limit`` bytes, then ``tail``."""
    lines, size, i = [head], len(head) + len(tail), 0
    while True:
        line = items(i)
        if size + len(line) + 1 > limit:
            return "\n".join(lines) + "\n" + tail
        lines.append(line)
        size += len(line) + 1
        i += 1


def grid(i: int, spacing: float = 2.0) -> tuple[float, float]:
    """The ``i``-th cell of a grid right of the start, for solids that do not overlap."""
    return 2.0 + (i % 400) * spacing, 2.0 + (i // 400) * spacing


def segment_walls() -> str:
    def wall(i: int) -> str:
        x, y = grid(i)
        return f"  - {{from_m: [{x}, {y}], to_m: [{x + 1.0}, {y}], thickness_m: 0.01}}"

    return fill(HEADER + "walls:", wall)


def box_walls() -> str:
    def wall(i: int) -> str:
        x, y = grid(i)
        return f"  - {{center_m: [{x:g}, {y:g}], size_m: [1, 1]}}"

    return fill(HEADER + "walls:", wall)


def tall_walls_and_checkpoints() -> str:
    """The most checkpoints, each left of every wall, each wall as tall as all of them: the
    most work for the free-space test (every point against every edge)."""

    def wall(i: int) -> str:
        x = 2 + i * 0.125
        return f"  - {{from_m: [{x}, 1], to_m: [{x}, 999], thickness_m: 0.01}}"

    points = "".join(f"  - [1, {1.5 + i * 0.01:.2f}]\n" for i in range(MAX_CHECKPOINTS))
    return fill(HEADER + "checkpoints_m:\n" + points + "walls:", wall)


def polygons() -> str:
    """Obstacles of MAX_POLYGON_POINTS points each: the most work for the self-crossing test."""
    import math

    def polygon(i: int) -> str:
        x, y = grid(i, spacing=25.0)
        x, y = x + 15.0, y + 15.0  # clear of the start and the goal
        n = MAX_POLYGON_POINTS
        points = ", ".join(
            f"[{x + 10 * math.cos(2 * math.pi * k / n):.3f}, {y + 10 * math.sin(2 * math.pi * k / n):.3f}]"
            for k in range(n)
        )
        return f"  - {{shape: polygon, points_m: [{points}]}}"

    return fill(HEADER + "obstacles:", polygon)


def circle_obstacles() -> str:
    def circle(i: int) -> str:
        x, y = grid(i)
        return f"  - {{shape: circle, center_m: [{x:g}, {y:g}], radius_m: 0.5}}"

    return fill(HEADER + "obstacles:", circle)


def doorways() -> str:
    def door(i: int) -> str:
        x, y = grid(i)
        return f"  - {{name: d{i}, from_m: [{x}, {y}], to_m: [{x}, {y + 1}], thickness_m: 0.01}}"

    return fill(HEADER + "doorways:", door)


def moving_obstacles() -> str:
    def moving(i: int) -> str:
        x, y = grid(i)
        return (
            f"  - {{radius_m: 0.1, path: {{shape: circle, center_m: [{x}, {y}], radius_m: 0.5,"
            " angular_speed_rad_s: 0.5}}"
        )

    return fill(HEADER + "moving_obstacles:", moving)


def changes() -> str:
    head = HEADER + "doorways:\n  - {name: d, from_m: [5, 5], to_m: [5, 6], thickness_m: 0.01}\n"
    return fill(head + "changes:", lambda i: f"  - {{t_ms: {i}, action: close, doorway: d}}")


def alias_walls() -> str:
    """As many walls as the value limit allows, each an alias of the first: a small file."""
    wall_values = 9  # a box wall: its mapping, 2 keys, 2 lists of 2 numbers
    count = MAX_WORLD_VALUES // wall_values - 10
    return (
        HEADER
        + "walls:\n  - &w {center_m: [500, 500], size_m: [1, 1]}\n"
        + "".join("  - *w\n" for _ in range(count))
    )


def last_wall_bad() -> str:
    """A file at the size limit whose very last wall is wrong: the whole file is read first."""
    text = segment_walls()
    return text.rstrip("\n").rsplit("thickness_m: 0.01", 1)[0] + "thickness_m: 0}\n"


def alias_bomb() -> str:
    """The 'billion laughs' of issue 14, in ``goal_m``: 9**9 strings once expanded."""
    parts = ["&a [x,x,x,x,x,x,x,x,x]"]
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):
        parts.append(f"&{name} [" + ",".join([f"*{prev}"] * 9) + "]")
    return HEADER.replace("goal_m: [0.15, 0.05]\n", "") + f"goal_m: [{', '.join(parts)}]\n"


def merge_bomb() -> str:
    """Merge keys that copy a mapping nine times at every step, in ``start``."""
    lines = ["start:", "  xy_m: [0.05, 0.05]", "  m0: &m0 {k0: 1}"]
    for i in range(1, 9):
        lines.append(f"  m{i}: &m{i} {{<<: [{', '.join([f'*m{i - 1}'] * 9)}], k{i}: 1}}")
    return HEADER.replace("start: {xy_m: [0.05, 0.05], heading_rad: 0.0}\n", "") + (
        "\n".join(lines) + "\n"
    )


def huge_goal() -> str:
    """A wrong ``goal_m`` of tens of thousands of numbers: the message shows 80 characters."""
    return fill(HEADER.replace("goal_m: [0.15, 0.05]\n", "") + "goal_m:", lambda i: f"  - {i}")


def oversize() -> str:
    """A valid world of 120,000 walls, 10 MB: refused from its size before it is read."""

    def wall(i: int) -> str:
        x, y = 2.0 + (i % 350) * 2.8, 2.0 + (i // 350) * 2.8
        return (
            f"  - {{from_m: [{x:.3f}, {y:.3f}], to_m: [{x + 1:.3f}, {y:.3f}], thickness_m: 0.01}}"
        )

    return fill(HEADER + "walls:", wall, limit=10_000_000)


CASES: dict[str, Callable[[], str]] = {
    "segment_walls": segment_walls,
    "box_walls": box_walls,
    "tall_walls_and_checkpoints": tall_walls_and_checkpoints,
    "polygons": polygons,
    "circle_obstacles": circle_obstacles,
    "doorways": doorways,
    "moving_obstacles": moving_obstacles,
    "changes": changes,
    "alias_walls": alias_walls,
    "last_wall_bad": last_wall_bad,
    "alias_bomb": alias_bomb,
    "merge_bomb": merge_bomb,
    "huge_goal": huge_goal,
    "oversize": oversize,
}


def load(path: Path) -> str:
    """``ok (<what it holds>)`` or the length and the start of the one-line error."""
    try:
        world = load_world(path)
    except HybridNavError as err:
        message = str(err).removeprefix(f"{path}: ")
        return f"error ({len(str(err))} chars): {message[:90]}"
    counts = {
        "walls": len(world.walls),
        "doorways": len(world.doorways),
        "obstacles": len(world.obstacles),
        "moving obstacles": len(world.moving_obstacles),
        "changes": len(world.changes),
        "checkpoints": len(world.checkpoints_m),
    }
    return "ok (" + ", ".join(f"{n} {what}" for what, n in counts.items() if n) + ")"


def bench(name: str, path: Path, repeats: int) -> None:
    outcome = load(path)  # the first load also pays the imports numpy and yaml defer
    ms = []
    for _ in range(repeats):
        start = time.perf_counter()
        load(path)
        ms.append((time.perf_counter() - start) * 1000.0)
    REPORT.row(
        {
            "name": f"world_load.{name}",
            "value": round(statistics.median(ms), 1),
            "unit": "ms",
            "max": round(max(ms), 1),
            "bytes": path.stat().st_size,
            "outcome": outcome,
        }
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5, help="timed loads per world")
    parser.add_argument("--only", choices=sorted(CASES), help="just this world")
    args = parse_args(parser)
    bench("three_rooms", resolve_world("three_rooms"), args.repeats)
    with tempfile.TemporaryDirectory() as folder:
        for name, make in CASES.items():
            if args.only and name != args.only:
                continue
            path = Path(folder) / f"{name}.yaml"
            path.write_text(make(), encoding="utf-8")
            bench(name, path, args.repeats)
    REPORT.close()


if __name__ == "__main__":
    main()
