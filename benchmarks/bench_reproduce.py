"""Wall time of the README's main job, ``hnav reproduce``, cold (numba compiles) and warm.

    python benchmarks/bench_reproduce.py [--out FILE]

Runs ``hnav reproduce`` (full scale, into a temporary folder) twice in fresh processes: first
with an empty numba cache (``NUMBA_CACHE_DIR``), as on a fresh clone, then with that cache
filled. The load average before each run says how idle the machine was: on a 2-core machine
a load near 2 means the run shared its cores.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import REPORT, emit, parse_args


def timed_reproduce(out: Path, cache: Path) -> tuple[float, float]:
    """(wall seconds, the 1-minute load average just before)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "HNAV_PLAIN": "1"}
    load = os.getloadavg()[0]
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "hybridnav", "reproduce", f"out_dir={out}"],
        check=True,
        capture_output=True,
        env=env,
    )
    return time.perf_counter() - start, load


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parse_args(parser)
    with tempfile.TemporaryDirectory(prefix="hnav-bench-reproduce-") as scratch:
        cache = Path(scratch) / "numba"
        cache.mkdir()
        for name in ("reproduce.cold_cache", "reproduce.warm_cache"):
            wall_s, load = timed_reproduce(Path(scratch) / name, cache)
            emit(name, wall_s, "s", load_average_1min=round(load, 2))
    REPORT.close()


if __name__ == "__main__":
    main()
