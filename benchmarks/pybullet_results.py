"""The pybullet backend's measured results, made by ``hnav`` itself into ``results/pybullet/``.

Each part is one ``hnav`` command, run in a fresh process as a user would, writing its own
files (``metrics.json`` with its provenance) into a folder of ``results/pybullet/``:

========================  ===========================================================
folder                    command
========================  ===========================================================
``model/``                ``hnav train`` (kinematic, seed 0, the §3.1 protocol in full)
``eval_<sim>/``           ``hnav eval sim=<sim> model=model/ekm.h5`` (the transfer)
``finetune_pybullet/``    ``hnav train sim=pybullet init_model=... protocol.train_steps=5000``
``eval_weak_motors/``     ``hnav eval sim=pybullet_fast sim.max_wheel_torque_nm=0.0001 ...``
``finetune_weak_motors/`` the same fine-tuning with the weak motors
``robustness/``           ``hnav robustness sim=pybullet model=...`` (20 seeds a scenario)
========================  ===========================================================

The documentation renders its pybullet tables from these files.  It takes about half an
hour on 2 cores; ``--only`` runs some parts (the model is trained when missing).

    python benchmarks/pybullet_results.py [--out results/pybullet] [--only eval robustness]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

WEAK = "sim.max_wheel_torque_nm=0.0001"
FINE_TUNE = ("protocol.train_steps=5000", "protocol.test_interval_steps=1000")


def parts(out: Path) -> dict[str, list[str]]:
    """Each part's ``hnav`` arguments, by folder name."""
    model = str(out / "model" / "ekm.h5")
    return {
        "model": ["train", "seed=0"],
        "eval_kinematic": ["eval", f"model={model}"],
        "eval_pybullet": ["eval", "sim=pybullet", f"model={model}"],
        "eval_pybullet_fast": ["eval", "sim=pybullet_fast", f"model={model}"],
        "finetune_pybullet": ["train", "sim=pybullet", f"init_model={model}", *FINE_TUNE],
        "eval_weak_motors": ["eval", "sim=pybullet_fast", WEAK, f"model={model}"],
        "finetune_weak_motors": [
            "train",
            "sim=pybullet_fast",
            WEAK,
            f"init_model={model}",
            *FINE_TUNE,
        ],
        "robustness": [
            "robustness",
            "--out",
            str(out / "robustness"),
            "sim=pybullet",
            f"model={model}",
        ],
    }


def run(name: str, args: list[str], out: Path) -> None:
    """One part: ``hnav <args>`` with its outputs in ``out/name``."""
    where = [] if args[0] == "robustness" else [f"hydra.run.dir={out / name}"]
    command = [sys.executable, "-m", "hybridnav", *args, *where]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode:
        sys.exit(f"{name}: {' '.join(command)}\nexit {done.returncode}: {done.stderr[-2000:]}")
    print(f"{name}: {time.perf_counter() - start:.0f} s", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/pybullet", help="the folder")
    parser.add_argument("--only", nargs="*", help="parts whose name starts with any of these")
    args = parser.parse_args()
    out = Path(args.out)
    for name, argv in parts(out).items():
        wanted = not args.only or any(name.startswith(o) for o in args.only)
        if name == "model" and not (out / "model" / "ekm.h5").is_file():
            wanted = True
        if wanted:
            run(name, argv, out)
    lines = ["# results/pybullet", "", "Made by `python benchmarks/pybullet_results.py`:", "",
             "| folder | command |", "| --- | --- |"]  # fmt: skip
    lines += [f"| `{name}/` | `hnav {' '.join(argv)}` |" for name, argv in parts(out).items()]
    (out / "README.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
