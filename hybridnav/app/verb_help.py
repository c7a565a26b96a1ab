"""``hnav run|plan|train|eval --help``: what the verb does, examples, where outputs go, and the
config groups and settings it takes (read from ``conf/``, so the help never drifts from it).

Hydra's own ``--help`` dumps the whole composed config and every group of the search path;
this lists only the groups the verb composes (:data:`~hybridnav.app.overrides.VERB_GROUPS`).
Hydra's help stays one flag away: ``--hydra-help``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hybridnav.app.overrides import VERB_GROUPS, conf_folders
from hybridnav.resources import data_dir


@dataclass(frozen=True, slots=True)
class VerbHelp:
    """The hand-written part of a verb's help (its summary is the command's docstring; the
    rest is read from its conf file)."""

    examples: tuple[tuple[str, str], ...]
    outputs: str


VERBS = {
    "run": VerbHelp(
        (
            ("hnav run", "the default world (three_rooms) and plugins"),
            ("hnav run experiment=fig7_static_obstacle reacher=ekm model=NAME", "a §3.2 scenario"),
            ("hnav run start=[0.2,0.2,1.57] goal_m=[1.3,0.4] seed=3", "another start and goal"),
            ("hnav run world=my_world.yaml sim=pybullet", "a world file, the pybullet backend"),
            ("hnav run -m seed=0,1,2,3", "a sweep: the jobs run in parallel"),
        ),
        "results/run/<date>_<time>/ (a sweep: results/run/multirun/<date>_<time>/<job>/)",
    ),
    "plan": VerbHelp(
        (
            ("hnav plan", "the default world and planner"),
            ("hnav plan world=three_rooms_changing planner=grid", "another world and planner"),
            ("hnav plan start=[0.3,0.2] goal_m=[1.3,0.4] draw=plan.png", "and draw the plan"),
        ),
        "nothing but the image asked for with draw=",
    ),
    "train": VerbHelp(
        (
            ("hnav train", "the indirect mapping, the paper's protocol"),
            ("hnav train reacher=ekm_direct protocol=smoke", "the direct mapping, CI-sized"),
            ("hnav train name=ekm15", "also keep the model as models/ekm15.h5"),
            ("hnav train resume=results/train/<date>_<time>", "continue an interrupted run"),
            ("hnav train -m seed=0,1,2", "a sweep over seeds"),
        ),
        "results/train/<date>_<time>/ (a sweep: results/train/multirun/<date>_<time>/<job>/)",
    ),
    "eval": VerbHelp(
        (
            ("hnav eval model=results/train/<date>_<time>", "a run folder or its ekm.h5"),
            ("hnav eval model=ekm15 sim=pybullet", "a kept model, on pybullet"),
        ),
        "results/eval/<date>_<time>/",
    ),
}
"""Examples and outputs of each Hydra verb."""

_SETTING = re.compile(r"^([a-z_]+):\s*(.*?)\s*(?:#\s*(.*))?$")
_SKIPPED = {"defaults", "hydra", "task_name", "paths"}


def _options(group: str) -> list[str]:
    names = {p.stem for _, folder in conf_folders() for p in (folder / group).glob("*.yaml")}
    return sorted(names)


def _conf_text(verb: str) -> str:
    return Path(data_dir("conf"), f"{verb}.yaml").read_text(encoding="utf-8")


def _defaults_list(verb: str) -> list[Any]:
    return list(yaml.safe_load(_conf_text(verb)).get("defaults", []))


def _is_base(entry: Any) -> bool:
    """Whether a defaults entry is a conf file the verb builds on (``- base``, ``- trials``)."""
    return isinstance(entry, str) and Path(data_dir("conf"), f"{entry}.yaml").is_file()


def _defaults(verb: str) -> dict[str, str | None]:
    """The verb's default option per group, through the files it builds on (``- base``...)."""
    chosen: dict[str, str | None] = {}
    for entry in _defaults_list(verb):
        if _is_base(entry):
            chosen.update(_defaults(entry))
        elif isinstance(entry, dict):
            for key, value in entry.items():
                if not str(key).startswith("override "):
                    chosen[str(key)] = None if value is None else str(value)
    return chosen


def _settings(verb: str) -> list[tuple[str, str, str]]:
    """The top-level settings of ``conf/<verb>.yaml`` (and what it builds on), with comments."""
    rows: list[tuple[str, str, str]] = []
    for entry in _defaults_list(verb):
        if _is_base(entry):
            rows += _settings(entry)
    for line in _conf_text(verb).splitlines():
        match = _SETTING.match(line)
        if match and match[1] not in _SKIPPED and match[2]:
            rows.append((match[1], match[2], match[3] or ""))
    return rows


def _latest(rows: list[tuple[str, str, str]]) -> list[tuple[str, str, str]]:
    """One row per key: a later file's value wins; its comment, if it has one."""
    merged: dict[str, tuple[str, str, str]] = {}
    for key, value, comment in rows:
        merged[key] = (key, value, comment or merged.get(key, ("", "", ""))[2])
    return list(merged.values())


def verb_help(verb: str, summary: str) -> str:
    """The text ``hnav VERB --help`` prints, under the command's ``summary``."""
    about = VERBS[verb]
    defaults = _defaults(verb)
    lines = [
        f"Usage: hnav {verb} [KEY=VALUE | GROUP=OPTION ...] [-m] [--cfg job] [--hydra-help]",
        "",
        summary.strip(),
        "",
        "Examples:",
    ]
    width = max(len(cmd) for cmd, _ in about.examples)
    lines += [f"  {cmd:{width}s}  {why}" for cmd, why in about.examples]
    moved = "" if verb == "plan" else " Move them with hydra.run.dir=DIR."
    lines += ["", f"Outputs: {about.outputs}.{moved}", ""]
    lines.append("Config groups (GROUP=OPTION; * the default):")
    groups = [*VERB_GROUPS[verb], *(g for g in ("experiment", "debug") if g in defaults)]
    for group in groups:
        # a group set in the file itself (trials.yaml's runtime:) has no option file chosen
        marked = [f"{o}*" if defaults.get(group) == o else o for o in _options(group)]
        lines.append(f"  {group:11s} {', '.join(marked)}")
    lines += ["", "Settings (KEY=VALUE; a plugin's: GROUP.KEY=VALUE, see --cfg job):"]
    for key, value, comment in _latest(_settings(verb)):
        lines.append(f"  {f'{key}={value}':26s} {comment}".rstrip())
    lines += [
        "",
        f"The whole composed config: hnav {verb} --cfg job. Hydra's own help: hnav {verb} "
        "--hydra-help. More: docs/cli.md.",
    ]
    return "\n".join(lines)
