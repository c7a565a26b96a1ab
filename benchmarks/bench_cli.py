"""Start-up time of ``hnav --help`` (the CLI keeps Hydra, numba, h5py and matplotlib lazy).

    python benchmarks/bench_cli.py

Prints one JSON object per line: the median wall time of 15 runs of each command.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

from common import REPORT, emit, parse_args


def median_seconds(args: list[str], repeats: int = 15) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parse_args(parser)
    python = sys.executable
    for name, args in (
        ("cli.python_startup", [python, "-c", "pass"]),
        ("cli.hnav_help", [python, "-m", "hybridnav", "--help"]),
        ("cli.hnav_worlds_help", [python, "-m", "hybridnav", "worlds", "--help"]),
    ):
        emit(name, median_seconds(args), "s")
    REPORT.close()


if __name__ == "__main__":
    main()
