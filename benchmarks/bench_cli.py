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

from common import Report, add_out_option


def median_seconds(args: list[str], repeats: int = 15) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_out_option(parser)
    report = Report(parser.parse_args().out)
    python = sys.executable
    for name, args in (
        ("cli.python_startup", [python, "-c", "pass"]),
        ("cli.hnav_help", [python, "-m", "hybridnav", "--help"]),
        ("cli.hnav_worlds_help", [python, "-m", "hybridnav", "worlds", "--help"]),
    ):
        report.emit(name, median_seconds(args), "s")
    report.close()


if __name__ == "__main__":
    main()
