"""``hnav``: the command line (typer owns the verbs; Hydra owns composition and sweeps).

Heavy libraries (Hydra, numba, h5py, matplotlib) are imported inside the verbs, so
``hnav --help`` starts fast.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path
from typing import Annotated

import typer

from hybridnav.errors import (
    EXIT_USER_ERROR,
    HybridNavError,
    interrupts,
    redeliver_lost_interrupts,
    user_errors,
)
from hybridnav.resources import data_dir

app = typer.Typer(
    name="hnav",
    help="hybridnav: checkpoint planning, EKM target reaching and obstacle avoidance "
    "(Low, Leow & Ang, 2002).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        from hybridnav import __version__
        from hybridnav.io.provenance import git_commit

        typer.echo(f"hnav {__version__} (commit {git_commit()})")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print version and commit; exit."
        ),
    ] = False,
) -> None:
    """The options before the verb (the app's help is the Typer's)."""


worlds_app = typer.Typer(help="List, validate and draw world files.", no_args_is_help=True)
app.add_typer(worlds_app, name="worlds")

_HYDRA = {"allow_extra_args": True, "ignore_unknown_options": True, "help_option_names": []}


# The Hydra verbs' docstrings are their summaries; `hnav VERB --help` adds examples, outputs
# and the config groups and settings from conf/ (hybridnav.app.verb_help).


@app.command(context_settings=_HYDRA)
def run(ctx: typer.Context) -> None:
    """Drive the robot through a world and write trajectory.h5 and metrics.json."""
    _forward("run", ctx)


@app.command(context_settings=_HYDRA)
def plan(ctx: typer.Context) -> None:
    """Print the planner's checkpoints from the start to the goal; exit 3 if there is no way."""
    _forward("plan", ctx)


@app.command(context_settings=_HYDRA)
def train(ctx: typer.Context) -> None:
    """Train EKM target reachers with the paper's §3.1 protocol; write ekm.h5 and metrics.json."""
    _forward("train", ctx)


@app.command("eval", context_settings=_HYDRA)
def eval_(ctx: typer.Context) -> None:
    """Test a trained model with the §3.1 protocol (and the oracle); write metrics.json."""
    _forward("eval", ctx)


@app.command()
def figures(
    run_dirs: Annotated[
        list[Path], typer.Argument(help="Run folders (or ekm.h5 files) of hnav train, or a sweep.")
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Folder for the figures; default: RUN_DIR/figures."),
    ] = None,
) -> None:
    """Draw the paper's Figs. 4-6 (PNG and PDF) from stored training results."""
    with user_errors():
        from hybridnav.app.figures import draw_figures

        first = run_dirs[0]
        target = out or (first.parent if first.is_file() else first) / "figures"
        written = draw_figures(run_dirs, target)
    for path in written:
        typer.echo(f"wrote {path}")


@app.command()
def replay(
    trajectory: Annotated[Path, typer.Argument(help="A trajectory.h5 written by hnav run.")],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Folder for the figures; default: the trajectory's folder."
        ),
    ] = None,
    animate: Annotated[
        bool, typer.Option("--animate", help="Also write an animation of the run (a GIF).")
    ] = False,
    video: Annotated[
        str | None,
        typer.Option(
            help="Write the animation in this format: gif, or mp4 (needs ffmpeg); implies "
            "--animate."
        ),
    ] = None,
    fps: Annotated[int, typer.Option(help="Animation frames per second.", min=1)] = 20,
) -> None:
    """Draw a run like the paper's Figs. 7-9 (PNG and PDF), and optionally animate it."""
    with user_errors():
        from hybridnav.io.trajectory import read_trajectory
        from hybridnav.plots.animation import animate_run
        from hybridnav.plots.run import save_run_figure

        if video is not None and video not in ("gif", "mp4"):
            raise HybridNavError(f"--video: must be gif or mp4, got {video!r}")
        record = read_trajectory(trajectory)
        target = out or trajectory.parent
        stem = trajectory.stem.replace("trajectory", "replay") or "replay"
        written = save_run_figure(record, target / stem)
        if animate or video is not None:
            suffix = video or "gif"
            written.append(animate_run(record, target / f"{stem}.{suffix}", fps=fps))
    for path in written:
        typer.echo(f"wrote {path}")


_SCENARIOS = "plain_three_rooms,fig7_static_obstacle,fig8_moving_obstacle,fig9_changed_environment"


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def robustness(
    ctx: typer.Context,
    seeds: Annotated[int, typer.Option(help="Seeds per scenario and variant.", min=1)] = 20,
    scenarios: Annotated[
        str | None,
        typer.Option(
            help="Comma-separated experiment names (conf/experiment); default: Figs. 7-9 and "
            "the plain rooms, unless --worlds or --suite is given."
        ),
    ] = None,
    worlds: Annotated[
        str,
        typer.Option(help="Comma-separated world names or files; a row each, by world name."),
    ] = "",
    suite: Annotated[
        str,
        typer.Option(
            help="Generated floor plans: a conf/suite name (floorplans, floorplans_ci) or file; "
            "one row over all its worlds."
        ),
    ] = "",
    variants: Annotated[
        str, typer.Option(help="nominal (the world as shipped), randomised, or both.")
    ] = "nominal,randomised",
    workers: Annotated[int, typer.Option(help="Processes; 0: one per core.", min=0)] = 0,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Folder; default results/robustness/<time>.")
    ] = None,
) -> None:
    """Run each scenario, world or generated suite over many seeds (and randomised worlds);
    write a table of outcomes.

    Extra arguments are overrides applied to every run, e.g. model=PATH reacher=classic
    sim=pybullet navigation=paper.
    """
    import os
    import time

    with interrupts("no table was written; hnav robustness starts over"), user_errors():
        from hybridnav.app.config import fresh_folder
        from hybridnav.app.robustness import run_sweep, scenario_configs

        def items(text: str) -> list[str]:
            return [n.strip() for n in text.split(",") if n.strip()]

        default = "" if worlds or suite else _SCENARIOS
        configs = scenario_configs(
            items(default if scenarios is None else scenarios),
            list(ctx.args),
            items(worlds),
            items(suite),
        )
        stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
        target = out or fresh_folder(Path("results/robustness") / stamp)
        n_workers = workers if workers > 0 else os.cpu_count() or 1
        kinds = [v.strip() for v in variants.split(",") if v.strip()]
        written = run_sweep(configs, seeds, kinds, n_workers, target)
    for path in written:
        typer.echo(f"wrote {path}")


_REPRODUCE_KEPT = (
    "the report, metrics and figures there before are as they were (each file is replaced only "
    "by a whole new one); hnav reproduce starts over"
)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def reproduce(ctx: typer.Context) -> None:
    """Reproduce the paper's Section 3: train both mappings, run Figs. 7-9, write a report.

    Writes results/paper/REPORT.md, metrics.json and Figs. 4-9 (PNG and PDF). Extra arguments
    are overrides of conf/reproduce.yaml, e.g. seed=1 scale=smoke out_dir=results/smoke
    scenario_sim=pybullet robustness_seeds=0.
    """
    import time

    started = time.perf_counter()
    with interrupts(_REPRODUCE_KEPT), user_errors():
        from hybridnav.app.config import compose
        from hybridnav.app.reproduce import reproduce as reproduce_paper

        cfg = compose("reproduce", list(ctx.args))  # a typo is one line (compose checks it)
        written = reproduce_paper(cfg, started)
    report = next(p for p in written if p.name == "REPORT.md")
    typer.echo(f"wrote {len(written)} files into {report.parent}; the report: {report}")


_COMPARE_KEPT = (
    "the models and policies trained so far stay in out_dir/models and are reused; the report "
    "and results there before are as they were; hnav compare picks up from the models"
)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def compare(ctx: typer.Context) -> None:
    """The leaderboard: the EKMs, classic, oracle, DWA and RL controllers on the same tasks.

    Trains what out_dir/models does not keep (the EKMs; PPO and SAC need the rl extra), runs
    the §3.1 reaching test, the paper's scenarios and the floor-plan suite, and writes
    results/compare/REPORT.md, results.json, runs.jsonl and compare.png. Extra arguments are
    overrides of conf/compare.yaml, e.g. leaderboard=smoke out_dir=board retrain=true; run=
    and tasks= take lists of controllers and tasks.
    """
    with interrupts(_COMPARE_KEPT), user_errors():
        from hybridnav.app.config import compose
        from hybridnav.leaderboard.compare import compare as run_compare

        cfg = compose("compare", list(ctx.args))
        written = run_compare(cfg)
    report = next(p for p in written if p.name == "REPORT.md")
    typer.echo(f"wrote {len(written)} files into {report.parent}; the report: {report}")


@app.command()
def models(
    models_dir: Annotated[
        Path | None,
        typer.Option("--dir", help="The models folder; default $HNAV_MODELS_DIR, else ./models."),
    ] = None,
) -> None:
    """List the models kept by hnav train name=NAME, with their key figures and provenance."""
    with user_errors():
        from hybridnav.io.models import default_models_dir, list_models

        where = models_dir or default_models_dir()
        entries = list_models(where)
    if not entries:
        typer.echo(f"no models in {where}/ yet: hnav train name=NAME keeps one there")
        return
    typer.echo(
        f"{'name':16s} {'mapping':8s} {'E [mm]':>7s} {'P(5mm)':>6s} {'T(25mm)':>7s} "
        f"{'trials x steps':>15s} {'sim':10s} {'seed':>4s} {'commit':9s} created"
    )
    for e in entries:
        m = e.metrics
        error = "-" if m is None else f"{m.E_mm:.2f}"
        p5 = "-" if m is None or m.P_5mm is None else f"{m.P_5mm:.3f}"
        t25 = "-" if m is None or m.T_25mm is None else f"{m.T_25mm:.2f}"
        sim = "-" if m is None else m.sim
        typer.echo(
            f"{e.name:16s} {e.mapping:8s} {error:>7s} {p5:>6s} {t25:>7s} "
            f"{f'{e.n_trials} x {e.training_steps:,}':>15s} {sim:10s} "
            f"{'-' if e.seed is None else e.seed:>4} {e.git_commit[:8]:9s} {e.created_utc}"
        )
    typer.echo(f"({len(entries)} model(s) in {where}/; use one with model=NAME)")


@app.command()
def report(
    sweep_dir: Annotated[
        Path, typer.Argument(help="A sweep folder of hnav train/eval/run -m (.../multirun/<time>).")
    ],
    metric: Annotated[
        str | None,
        typer.Option(help="Metric to plot; default: E_mm (train, eval) or duration_s (run)."),
    ] = None,
    param: Annotated[
        str | None,
        typer.Option(help="Swept parameter for the x axis; default: the first one but seed."),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Folder for the report; default: SWEEP_DIR.")
    ] = None,
) -> None:
    """Tabulate a sweep (Markdown, CSV): every job, means and stds over seeds; plot a metric."""
    with user_errors():
        from hybridnav.app.sweep_report import groups_markdown, write_report

        result, written = write_report(sweep_dir, out, metric=metric, param=param)
    typer.echo(groups_markdown(result))
    if not any(p.suffix == ".png" for p in written):
        typer.echo("no plot: no job of the sweep finished")
    for path in written:
        typer.echo(f"wrote {path}")


def _forward(verb: str, ctx: typer.Context) -> None:
    args = list(ctx.args)
    if "--help" in args or "-h" in args:
        from hybridnav.app.verb_help import verb_help

        typer.echo(verb_help(verb, ctx.command.help or ""))
        return
    import hydra

    from hybridnav.app import jobs
    from hybridnav.app.config import claim_output_folder
    from hybridnav.app.overrides import check_overrides, use_plugin_confs

    use_plugin_confs()  # the hybridnav.conf entry points' conf/ folders join the search path
    with user_errors():
        composed = check_overrides(verb, args)
        args = claim_output_folder(verb, args, composed)  # two runs in one second: a folder each

    from hybridnav.app.sweeps import supervise

    main = hydra.main(version_base="1.3", config_path=str(data_dir("conf")), config_name=verb)
    saved, sys.argv = sys.argv, [f"hnav {verb}", *args]  # hydra reads sys.argv (hydra#1964)
    try:
        # a sweep: progress, every job's failure, one summary, exit 4, 2 or 1; Ctrl-C: one line
        with interrupts(_nothing_final(args)), supervise():
            main(jobs.JOBS[verb])()
    finally:
        sys.argv = saved


def _nothing_final(args: list[str]) -> str:
    """What Ctrl-C before a job has begun leaves: nothing final, in the folder if known."""
    folders = [
        a.split("=", 1)[1] for a in args if a.startswith(("hydra.run.dir=", "hydra.sweep.dir="))
    ]
    where = f" in {folders[-1]}" if folders else ""
    return f"nothing final was written{where} (the job had not begun)"


@worlds_app.command("list")
def worlds_list() -> None:
    """List the shipped worlds."""
    from hybridnav.world.files import list_worlds, load_world

    with user_errors():
        for path in list_worlds():
            world = load_world(path)
            typer.echo(f"{path.stem:30s} {textwrap.shorten(world.description, 110)}")


@worlds_app.command("validate")
def worlds_validate(
    files: Annotated[list[str], typer.Argument(help="World files or shipped world names.")],
) -> None:
    """Check world files; one line per file, exit code 2 if any is bad."""
    from hybridnav.world.files import load_world, resolve_world

    failed = False
    for name in files:
        try:
            path = resolve_world(name)
            world = load_world(path)
        except HybridNavError as err:
            failed = True
            typer.echo(f"hnav: error: {' '.join(str(err).split())}", err=True)
            continue
        typer.echo(f"ok: {path} ({world.name})")
    if failed:
        raise typer.Exit(EXIT_USER_ERROR)


@worlds_app.command("show")
def worlds_show(
    file: Annotated[str, typer.Argument(help="A world file or a shipped world name.")],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Image to write (.png, .pdf, .svg).")
    ] = Path("world.png"),
) -> None:
    """Draw a world to scale."""
    with user_errors():
        from hybridnav.plots.world import save_world_figure
        from hybridnav.world.files import load_world, resolve_world

        written = save_world_figure(load_world(resolve_world(file)), out)
    typer.echo(f"wrote {written}")


@worlds_app.command("generate")
def worlds_generate(
    suite: Annotated[
        str, typer.Option("--suite", "-s", help="A suite config (conf/suite/) or its file.")
    ] = "floorplans",
    index: Annotated[
        list[int] | None,
        typer.Option("--index", "-i", help="A world of the suite (repeatable); else a range."),
    ] = None,
    first: Annotated[int, typer.Option("--first", help="The range's first world.")] = 0,
    count: Annotated[
        int | None, typer.Option("--count", "-n", help="How many worlds (default: to the end).")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Folder to write (default: worlds_generated/<suite name>)."
        ),
    ] = None,
) -> None:
    """Write a seeded suite's floor plans as world files, one line per file."""
    with user_errors():
        from hybridnav.io.files import atomic_write_text
        from hybridnav.world.files import world_from_text
        from hybridnav.world.floorplans import floor_plan_text, load_suite, world_name

        spec = load_suite(suite)
        if index and (first or count is not None):
            raise HybridNavError("--index: give either --index or --first/--count, not both")
        if count is not None and count < 0:
            raise HybridNavError(f"--count: expected an integer >= 0, got {count}")
        chosen = index or range(first, spec.count if count is None else first + count)
        folder = Path("worlds_generated", spec.name) if out is None else out
        for i in chosen:
            path = folder / f"{world_name(spec, i)}.yaml"
            text = floor_plan_text(spec, i)  # an index outside the suite is refused here
            world_from_text(text, str(path))  # the file's own text, checked before writing
            typer.echo(f"wrote {atomic_write_text(path, text, 'world file')}")


def main() -> None:
    """Entry point of the ``hnav`` console script."""
    import signal

    if hasattr(signal, "SIGPIPE"):
        # `hnav ... | head -1`: end quietly when the reader goes, as cat and grep do (exit 141)
        # instead of a BrokenPipeError traceback; result files are whole before any is named
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    redeliver_lost_interrupts()
    app()
