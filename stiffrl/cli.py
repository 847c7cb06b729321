"""The ``stiffrl`` command line. It only wires: parse → load → call the library → print.

Errors a user can cause (a bad task file, a bad option value) exit with code 2 and one line on
stderr naming the file, the field and the reason — never a traceback.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import json
import math
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, TypeVar

import numpy as np
import typer
from rich.console import Console

from stiffrl import __version__
from stiffrl import console as view
from stiffrl.config import Task, TaskError, load_task
from stiffrl.experiments.backends import Backend, BackendError, WorkerLost, make_backend
from stiffrl.reproducible import kernel_report

app = typer.Typer(
    name="stiffrl",
    help="Learn which non-diagonal stiffness an admittance-controlled arm should apply, in pybullet.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)

F = TypeVar("F", bound=Callable[..., Any])


class UsageError(ValueError):
    """A bad option value; ``str()`` is the one line shown to the user."""


def user_errors(fn: F) -> F:
    """Turn the errors a user can cause into one line on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (TaskError, UsageError) as exc:
            _error_line(exc)
            raise typer.Exit(code=2) from None
        except BackendError as exc:  # Ray missing or unreachable (2); a worker that kept dying (1)
            _error_line(exc)
            raise typer.Exit(code=1 if isinstance(exc, WorkerLost) else 2) from None

    return wrapper  # type: ignore[return-value]


def _error_line(exc: Exception) -> None:
    err_console.print(f"error: {exc}", markup=False, emoji=False, highlight=False, soft_wrap=True)


# ------------------------------------------------------------------------------ where jobs run
BackendOpt = Annotated[
    str,
    typer.Option(
        "--backend",
        help="Where the jobs run: local (a process pool of --workers) or ray (a Ray cluster; "
        'pip install "stiffrl\\[ray]"). Results are identical.',
    ),
]
RayAddressOpt = Annotated[
    str | None,
    typer.Option(
        "--ray-address",
        help="With --backend ray: join this running cluster (auto, or HOST:PORT); default: start a "
        "local Ray instance with --workers CPUs.",
        show_default=False,
    ),
]


@dataclass(frozen=True)
class BackendChoice:
    """What --backend and --ray-address asked for; :meth:`make` builds the backend."""

    name: str = "local"
    address: str | None = None

    def make(self, workers: int | None) -> Backend:
        """The backend with ``workers`` (None: the CPUs this process may use).

        Raises:
            UsageError: an unknown backend, or --ray-address without --backend ray.
            BackendError: ray without Ray installed.
        """
        try:
            return make_backend(self.name, workers, self.address)
        except ValueError as exc:
            raise UsageError(str(exc)) from None


def backend_options(fn: F) -> F:
    """Give a command ``--backend`` and ``--ray-address``; it gets them as ``backend: BackendChoice``.

    One line attaches them (``@backend_options`` below ``@user_errors``); the command then runs its
    jobs on ``backend.make(workers)``.
    """
    sig = inspect.signature(fn, eval_str=True)  # the annotations as objects, as typer reads them
    params = [p for name, p in sig.parameters.items() if name != "backend"]
    kw = inspect.Parameter.KEYWORD_ONLY
    params += [
        inspect.Parameter("backend", kw, default="local", annotation=BackendOpt),
        inspect.Parameter("ray_address", kw, default=None, annotation=RayAddressOpt),
    ]

    @functools.wraps(fn)
    def wrapper(*args: Any, backend: str = "local", ray_address: str | None = None, **kwargs: Any) -> Any:
        return fn(*args, backend=BackendChoice(backend, ray_address), **kwargs)

    wrapper.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
    wrapper.__annotations__ = {
        **{k: v for k, v in fn.__annotations__.items() if k != "backend"},
        "backend": BackendOpt,
        "ray_address": RayAddressOpt,
    }
    return wrapper  # type: ignore[return-value]


def _note_lost_workers(engine: Backend) -> None:
    if engine.lost_workers:
        err_console.print(
            f"note: a worker process died {engine.lost_workers} time(s); its jobs were run again",
            markup=False,
        )


# ------------------------------------------------------------------- a run's metadata, Ctrl-C
def run_metadata(
    task: Task, task_path: Path, policy: str, seed: int, engine: Backend, **extra: Any
) -> dict[str, Any]:
    """The attributes every results, sweep and study file carries: the stiffrl version, the task
    (name, file, YAML), the policy, the seed and where the episodes ran; ``extra`` adds to them."""
    return {
        "stiffrl_version": __version__,
        "task_name": task.name,
        "task_file": str(task_path),
        "task_yaml": task.to_yaml(),
        "seed": seed,
        "policy": policy,
        "workers": engine.workers,
        "backend": engine.name,
        "cpu_kernels": kernel_report(),
        **extra,
    }


@contextlib.contextmanager
def _exit_130_on_ctrl_c(save: Callable[[KeyboardInterrupt], str | None]) -> Iterator[None]:
    """Ctrl-C inside the block: ``save(exc)`` keeps what finished (the library attaches it to the
    exception as ``partial`` where there is any) and returns the line to print; then exit 130
    (128 + SIGINT) without a traceback."""
    try:
        yield
    except KeyboardInterrupt as exc:
        line = save(exc)
        if line:
            err_console.print(line)
        raise typer.Exit(code=130) from None


def _version(value: bool) -> None:
    if value:
        console.print(f"stiffrl {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """stiffrl: admittance control with RL-chosen stiffness for micrometre-clearance insertion."""


TaskArg = Annotated[Path, typer.Argument(help="Task file (YAML).", show_default=False)]


@app.command()
@user_errors
def validate(
    task: TaskArg,
    as_json: Annotated[bool, typer.Option("--json", help="Print the resolved task as JSON.")] = False,
) -> None:
    """Check a task file; print a summary of what it defines."""
    t = load_task(task)
    if as_json:
        sys.stdout.write(json.dumps(t.model_dump(mode="json", by_alias=True), indent=1) + "\n")
        return
    geo = t.geometry
    console.print(f"[green]ok[/green] {task}: task [bold]{t.name}[/bold] ({geo.kind})")
    console.print(
        f"  clearance {geo.clearance_m * 1e6:.1f} µm, actions {', '.join(t.action_names)}, "
        f"controller {t.controller.period_ms:g} ms, admittance {t.admittance.period_ms:g} ms, "
        f"agent {t.agent.period_ms:g} ms ({t.ticks_per_action} ticks), max {t.termination.max_steps} steps"
    )


def _parse_periods(text: str) -> tuple[float, ...]:
    """``--periods`` in ms → seconds (the parsing is the sampling study's)."""
    from stiffrl.experiments.study import parse_periods_ms

    try:
        return tuple(p * 1e-3 for p in parse_periods_ms(text))
    except ValueError as exc:
        raise UsageError(str(exc)) from None


@app.command("design-stiffness")
@user_errors
def design_stiffness_cmd(
    task: Annotated[
        Path | None, typer.Argument(help="Task file: analyse its action set (and its M, D).")
    ] = None,
    spec: Annotated[
        Path | None, typer.Option("--spec", help="Design a matrix from a deformation spec (YAML).")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="With --spec: write the designed matrix in task-file format (a variant task that "
            "extends TASK when one is given, else a stiffness.matrices fragment).",
        ),
    ] = None,
    matrix: Annotated[
        list[str] | None, typer.Option("--matrix", help="Analyse only this matrix (repeatable).")
    ] = None,
    periods: Annotated[
        str, typer.Option("--periods", help="Admittance update periods to test, ms.")
    ] = "1,2,5,20",
    discretisation: Annotated[
        str | None, typer.Option(help="exact or euler (default: the task's, else exact).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the analysis as JSON.")] = False,
) -> None:
    """Design stiffness matrices from desired deformations and analyse an action set."""
    from stiffrl.experiments import design as design_lib

    if task is None and spec is None:
        raise UsageError("give a TASK file to analyse, or --spec FILE to design a matrix")
    if out is not None and spec is None:
        raise UsageError("--out writes a designed matrix: it needs --spec")
    if discretisation not in (None, "exact", "euler"):
        raise UsageError(f"--discretisation: {discretisation!r} is not one of exact, euler")
    result = design_lib.design_and_analyse(
        task_path=task,
        spec_path=spec,
        only=matrix or None,
        periods_s=_parse_periods(periods),
        discretisation=discretisation,  # type: ignore[arg-type]
    )
    if out is not None:
        design_lib.write_designed(result, out, task_path=task)
    if as_json:
        sys.stdout.write(json.dumps(result.to_json(), indent=1) + "\n")
        return
    design_lib.print_report(result, console)
    if out is not None:
        console.print(f"wrote {out}")


def _policy_arg(task: Any, spec: str) -> str:
    from stiffrl.experiments.rollout import make_policy

    try:
        make_policy(task, spec)
    except ValueError as exc:
        raise UsageError(f"--policy: {exc}") from None
    return spec


def _run_and_save(
    task: Any,
    task_path: Path,
    policy: str,
    jobs: list[Any],
    engine: Backend,
    out: Path | None,
    record: bool,
    kind: str,
    seed: int,
    extra_attrs: dict[str, Any] | None = None,
) -> list[Any]:
    """Run episodes with a progress bar; write the results file (also on Ctrl-C: what finished)."""
    from stiffrl.experiments import rollout as ro
    from stiffrl.io.results import Results, write_results

    attrs = run_metadata(task, task_path, policy, seed, engine, kind=kind, **(extra_attrs or {}))
    successes = 0
    with view.progress_bar(err_console) as bar:
        tid = bar.add_task(kind, total=len(jobs), status="")

        def on_result(rec: Any) -> None:
            nonlocal successes
            successes += bool(rec.summary.get("success"))
            bar.update(tid, advance=1, status=f"{successes} ok")

        def save_partial(exc: KeyboardInterrupt) -> str | None:
            partial = getattr(exc, "partial", [])
            if out is None:
                return None
            write_results(out, Results({**attrs, "interrupted": True}, partial), traces=record)
            return f"interrupted: {len(partial)} finished episodes saved to {out}"

        with _exit_130_on_ctrl_c(save_partial):
            records = ro.run_episodes(task, policy, jobs, workers=engine, record=record, on_result=on_result)
    _note_lost_workers(engine)
    if out is not None:
        write_results(out, Results(attrs, records), traces=record)
    return records


OffsetOpt = Annotated[
    tuple[float, float] | None,
    typer.Option("--offset-mm", help="Start offset x y from the nominal hole (mm); default: the task's."),
]
TiltOpt = Annotated[float | None, typer.Option("--tilt-deg", help="Initial tilt (deg); default: the task's.")]
HoleErrorOpt = Annotated[
    tuple[float, float] | None,
    typer.Option(
        "--hole-error-mm",
        help="Hole position error x y (mm): the true hole minus the believed (nominal) one, never observed; "
        "default: drawn from the task's initial.hole_error.",
    ),
]
AuditOpt = Annotated[
    bool,
    typer.Option(
        "--penetration-audit",
        help="Compute the geometric part-hole overlap at every tick (the task's "
        "diagnostics.penetration_check = every_tick): the true worst per episode, ≈1–2 ms a contact tick.",
    ),
]


def _audited(task: Task, audit: bool) -> Task:
    """The task with diagnostics.penetration_check = every_tick when ``audit``."""
    if not audit:
        return task
    diag = task.diagnostics.model_copy(update={"penetration_check": "every_tick"})
    return task.model_copy(update={"diagnostics": diag})


def _check_xy(values: tuple[float, float], option: str, task: Task | None) -> tuple[float, float]:
    """Finite, and (with a task) within its lateral limit: beyond it the tip could never reach the hole."""
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{option} {values[0]:g} {values[1]:g}: values must be finite")
    if task is not None:
        limit = task.termination.lateral_limit_mm
        if max(abs(v) for v in values) >= limit:
            raise UsageError(
                f"{option} {values[0]:g} {values[1]:g}: must be within ±{limit:g} mm "
                "(the task's termination.lateral_limit_mm)"
            )
    return (float(values[0]), float(values[1]))


def _reset_options(
    offset_mm: tuple[float, float] | None,
    tilt_deg: float | None,
    hole_error_mm: tuple[float, float] | None = None,
    task: Task | None = None,
) -> dict[str, Any]:
    opts: dict[str, Any] = {}
    if offset_mm is not None:
        opts["offset_mm"] = _check_xy(offset_mm, "--offset-mm", None)
    if hole_error_mm is not None:
        opts["hole_error_mm"] = _check_xy(hole_error_mm, "--hole-error-mm", task)
    if tilt_deg is not None:
        if not -30.0 <= tilt_deg <= 30.0:
            raise UsageError(f"--tilt-deg {tilt_deg}: must be within ±30°")
        opts["tilt_deg"] = tilt_deg
    return opts


@app.command()
@user_errors
def rollout(
    task: TaskArg,
    policy: Annotated[
        str, typer.Option(help="oracle, random, spiral, fixed:NAME, or a policy file (RUN_DIR/best.pt).")
    ] = "oracle",
    episodes: Annotated[int, typer.Option(min=1, help="Number of episodes.")] = 1,
    seed: Annotated[int, typer.Option(help="Run seed; episode i is seeded from (seed, i).")] = 0,
    out: Annotated[Path | None, typer.Option(help="Results file (HDF5), written atomically.")] = None,
    offset_mm: OffsetOpt = None,
    tilt_deg: TiltOpt = None,
    hole_error_mm: HoleErrorOpt = None,
    workers: Annotated[int, typer.Option(min=1, help="Parallel processes.")] = 1,
    traces: Annotated[bool, typer.Option(help="Store the 1 kHz traces in --out.")] = True,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    penetration_audit: AuditOpt = False,
    video: Annotated[
        Path | None,
        typer.Option(
            help="Also film episode 0 (run again in this process, rendered once per agent step) to "
            "this .mp4 or .gif (needs the video extra).",
            dir_okay=False,
        ),
    ] = None,
) -> None:
    """Run a policy for some episodes; write traces and summaries to HDF5."""
    from stiffrl.experiments import rollout as ro

    t = _audited(load_task(task), penetration_audit)
    _policy_arg(t, policy)
    if video is not None:
        from stiffrl.io.video import VideoError, check_video_path

        try:
            check_video_path(video)
        except VideoError as exc:
            raise UsageError(f"--video: {exc}") from None
    jobs = ro.make_jobs(seed, episodes, _reset_options(offset_mm, tilt_deg, hole_error_mm, t))
    engine = make_backend("local", workers)
    records = _run_and_save(t, task, policy, jobs, engine, out, traces, "rollout", seed)
    summary = ro.summarise(records)
    if video is not None:
        from stiffrl.experiments.video import film_episode

        _, frames = film_episode(t, policy, jobs[0], video)
        err_console.print(f"filmed episode 0: {frames} frames to {video}")
    if as_json:
        sys.stdout.write(json.dumps(summary, indent=1) + "\n")
    else:
        console.print(view.rollout_table(summary, f"{t.name}: {policy}, {episodes} episodes, seed {seed}"))
        if out is not None:
            console.print(f"wrote {out}")


@app.command("bench")
@user_errors
def bench_cmd(
    task: TaskArg,
    seeds: Annotated[int, typer.Option(min=1, help="Oracle episodes to time.")] = 5,
    seed: Annotated[int, typer.Option(help="First episode seed.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print the figures as JSON.")] = False,
) -> None:
    """Time the 1 kHz loop: real-time factor per phase and over whole oracle episodes."""
    from rich.table import Table

    from stiffrl.experiments.bench import bench

    res = bench(load_task(task), seeds=seeds, seed=seed)
    if as_json:
        sys.stdout.write(json.dumps(res, indent=1) + "\n")
        return
    t = Table(
        title=f"{res['task']}: one core, {seeds} oracle episodes, {res['kernels']} kernels",
        caption=res["cpu_kernels"],
    )
    t.add_column("phase")
    t.add_column("real-time factor", justify="right")
    t.add_column("physics steps / s", justify="right")
    t.add_column("share in stepSimulation", justify="right")
    for ph in ("free", "sliding", "transition", "insertion"):
        if f"rtf_{ph}" in res:
            t.add_row(
                ph,
                f"{res[f'rtf_{ph}']:.2f}×",
                f"{res[f'steps_per_s_{ph}']:.0f}",
                f"{100 * res[f'physics_share_{ph}']:.0f} %",
            )
    t.add_row(
        "whole episode (median)", f"{res['rtf_episode']:.2f}×", "", f"{100 * res['physics_share']:.0f} %"
    )
    t.add_row("whole episode, training loop (median)", f"{res['rtf_episode_training']:.2f}×", "", "")
    console.print(t)
    console.print(
        f"{res['us_per_tick']:.0f} µs per 1 ms tick, of which {res['us_physics_per_tick']:.0f} µs in "
        f"stepSimulation (loop / step = {res['loop_over_step']:.2f}); bare stepSimulation in free "
        f"space {res['us_bare_step_free']:.1f} µs"
    )


def _parse_seeds(text: str) -> list[int]:
    try:
        seeds = [int(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise UsageError(f"--seeds {text!r}: give comma-separated integers, e.g. --seeds 1,2,3") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise UsageError(f"--seeds {text!r}: give distinct seeds ≥ 0, e.g. --seeds 1,2,3")
    return seeds


@app.command()
@user_errors
@backend_options
def train(
    task: Annotated[Path | None, typer.Argument(help="Task file (YAML); omit with --resume.")] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Total training episodes of the run.")] = 300,
    seed: Annotated[int | None, typer.Option(help="Run seed (default: the task's seed).")] = None,
    seeds: Annotated[
        str | None,
        typer.Option(
            help="Several runs, one per seed (e.g. 1,2,3), each a job of --backend, --workers at once; "
            "each run folder is the one `--seed S` makes.",
            show_default=False,
        ),
    ] = None,
    out: Annotated[Path, typer.Option(help="Folder that receives the run folder.")] = Path("runs"),
    resume: Annotated[
        Path | None, typer.Option(help="Continue this run folder (same result as uninterrupted).")
    ] = None,
    device: Annotated[str, typer.Option(help="torch device: cpu (default, reproducible) or cuda.")] = "cpu",
    record_steps: Annotated[bool, typer.Option(help="Log every step's action and reward too.")] = False,
    workers: Annotated[
        int | None,
        typer.Option(
            min=1,
            help="Processes for the actors' episodes (a round of the task's dqn.actors) and the greedy "
            "held-out evaluations (default: the CPUs this process may use); "
            "with --seeds, runs trained at once. The runs are identical for any number.",
            show_default=False,
        ),
    ] = None,
    backend: BackendChoice = BackendChoice(),
) -> None:
    """Train the DQN on a task; checkpoints, best greedy policy and an HDF5 log in a run folder."""
    import torch

    from stiffrl.agents.dqn import PolicyFileError
    from stiffrl.config import task_from_yaml_text
    from stiffrl.experiments import train as tr
    from stiffrl.io.trainlog import TrainLogError

    torch.set_num_threads(1)  # one core per process: small nets are slower with more threads
    if device not in ("cpu", "cuda") and not device.startswith("cuda:"):
        raise UsageError(f"--device {device!r}: use cpu or cuda")
    if device != "cpu" and not torch.cuda.is_available():
        raise UsageError(f"--device {device}: no CUDA device is available")
    if seeds is not None:
        if seed is not None or resume is not None:
            raise UsageError("--seeds: give it without --seed and --resume")
        if task is None:
            raise UsageError("give a TASK file")
        t = load_task(task)
        with backend.make(workers) as engine:
            _train_seeds(t, _parse_seeds(seeds), out, episodes, engine, record_steps, device)
        return
    try:
        if resume is not None:
            if not (resume / "latest.pt").exists():
                raise UsageError(f"--resume {resume}: no latest.pt there (not a run folder)")
            info = tr.run_info(resume)
            t = task_from_yaml_text(info["meta"]["task_yaml"], str(resume / "task.yaml"))
            run_seed, run_dir, total = int(info["seed"]), resume, int(info["episodes_target"])
            if episodes != 300:
                total = episodes
        else:
            if task is None:
                raise UsageError("give a TASK file, or --resume RUN_DIR")
            t = load_task(task)
            run_seed = t.seed if seed is None else seed
            run_dir = tr.new_run_dir(t, run_seed, out)
            total = episodes

        engine = backend.make(workers)
        with engine, view.progress_bar(err_console) as bar:
            tid = bar.add_task("train", total=total, status="")

            def on_row(row: dict[str, Any]) -> None:
                best = row.get("best")
                best_s = f", best greedy {best['success_rate']:.0%}" if best else ""
                bar.update(
                    tid,
                    completed=row["episode"],
                    status=f"ε {row['epsilon']:.3f}, success(20) {row['rolling_success']:.0%}, "
                    f"return(20) {row['rolling_return']:+.2f}{best_s}",
                )

            interrupted = (
                f"interrupted: checkpoint and log saved in {run_dir}; continue with --resume {run_dir}"
            )
            from stiffrl.experiments.actors import parallel_collector

            spread = engine.workers > 1 or engine.name != "local"  # evaluations and actors on the workers
            # the evaluations as greedy actor episodes on the actors' workers: one pool for the run
            on_workers = parallel_collector(t, engine) if spread else None
            evaluator = tr.collector_evaluator(on_workers) if on_workers is not None else None
            actors = on_workers if t.dqn.actors > 1 else None
            with _exit_130_on_ctrl_c(lambda exc: interrupted):  # train_task saved on its way out
                result = tr.train_task(
                    t,
                    run_seed,
                    run_dir,
                    total,
                    resume=resume is not None,
                    progress=on_row,
                    record_steps=record_steps,
                    device=device,
                    evaluator=evaluator,
                    collector=actors,
                )
    except (tr.TrainError, PolicyFileError, TrainLogError) as exc:
        raise UsageError(str(exc)) from None
    _note_lost_workers(engine)
    console.print(f"run folder {result.run_dir}")
    for line in view.training_lines(result, result.run_dir):
        console.print(line)


def _train_seeds(
    t: Any, seeds: list[int], out: Path, episodes: int, engine: Backend, record_steps: bool, device: str
) -> None:
    """``train --seeds``: one job per seed; a run folder per seed, written as each run finishes."""
    from stiffrl.experiments import train as tr

    with view.progress_bar(err_console) as bar:
        tid = bar.add_task("train", total=len(seeds), status=f"{len(seeds)} seeds on {engine.describe()}")

        def on_run(run: Any, run_dir: Path) -> None:
            best = run.result.best_eval
            best_s = f", best greedy {best.success_rate:.0%}" if best else ""
            bar.update(tid, advance=1, status=f"seed {run.seed} done{best_s}")

        def finished(exc: KeyboardInterrupt) -> str:
            seeds_done = [r.seed for r, _ in getattr(exc, "partial", [])]
            return (
                f"interrupted: seeds {seeds_done or 'none'} finished (their run folders are in {out}); "
                "the others were stopped and their folders removed"
            )

        try:
            with _exit_130_on_ctrl_c(finished):
                runs = tr.train_seeds(t, seeds, out, episodes, engine, record_steps, device, on_run=on_run)
        except tr.TrainError as exc:
            raise UsageError(str(exc)) from None
    _note_lost_workers(engine)
    for run, run_dir in runs:
        console.print(f"seed {run.seed}: run folder {run_dir}")
        for line in view.training_lines(run.result, run_dir):
            console.print(line)


plot_app = typer.Typer(help="Draw figures from results and training logs (PNG).", no_args_is_help=True)
app.add_typer(plot_app, name="plot")


@plot_app.command("learning-curve")
@user_errors
def plot_learning_curve(
    run_dir: Annotated[Path, typer.Argument(help="A run folder from stiffrl train.")],
    out: Annotated[
        Path | None, typer.Option(help="PNG to write (default RUN_DIR/learning-curve.png).")
    ] = None,
    window: Annotated[int, typer.Option(min=2, help="Moving-window length, episodes.")] = 20,
) -> None:
    """The paper's reward figure: mean return over a moving window with a 90 % confidence band."""
    from stiffrl import plots
    from stiffrl.io.trainlog import TrainLogError

    path = run_dir / "train.h5" if run_dir.is_dir() else run_dir
    target = out or (run_dir / "learning-curve.png" if run_dir.is_dir() else path.with_suffix(".png"))
    try:
        plots.learning_curve(path, target, window=window)
    except TrainLogError as exc:
        raise UsageError(str(exc)) from None
    console.print(f"wrote {target}")


# ------------------------------------------------------------------------------ evaluation suite
@contextlib.contextmanager
def _results_errors(option: str = "") -> Iterator[None]:
    """Turn a bad results file (missing, not stiffrl's, wrong kind …) into a :class:`UsageError`."""
    from stiffrl.io.results import ResultsFileError

    try:
        yield
    except ResultsFileError as exc:
        raise UsageError(f"{option}: {exc}" if option else str(exc)) from None


def _required(value: Any, option: str, what: str) -> Any:
    if value is None:
        raise UsageError(f"{option}: required ({what})")
    return value


PolicyOpt = Annotated[
    str | None,
    typer.Option(
        "--policy",
        help="Required: oracle, random, spiral, fixed:NAME, a policy file (RUN_DIR/best.pt) or "
        "tcp://HOST:PORT (a stiffrl serve server).",
    ),
]
WorkersOpt = Annotated[
    int | None, typer.Option(min=1, help="Parallel processes (default: the CPUs this process may use).")
]


@app.command()
@user_errors
@backend_options
def evaluate(
    task: TaskArg,
    policy: PolicyOpt = None,
    episodes: Annotated[int, typer.Option(min=1, help="Number of episodes.")] = 10,
    seed: Annotated[int, typer.Option(help="Run seed; episode i is seeded from (seed, i).")] = 0,
    out: Annotated[
        Path | None, typer.Option(help="Required: results file (HDF5), written atomically.")
    ] = None,
    offset_mm: OffsetOpt = None,
    tilt_deg: TiltOpt = None,
    hole_error_mm: HoleErrorOpt = None,
    workers: WorkersOpt = None,
    traces: Annotated[bool, typer.Option(help="Store the 1 kHz traces in --out.")] = True,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON (as rollout).")] = False,
    penetration_audit: AuditOpt = False,
    backend: BackendChoice = BackendChoice(),
) -> None:
    """Evaluate a policy: run episodes in parallel, write results (with traces) and a summary table.

    Ctrl-C writes the finished episodes to --out and exits 130.
    """
    from stiffrl.experiments import rollout as ro

    policy = _required(policy, "--policy", "oracle, random, spiral, fixed:NAME or RUN_DIR/best.pt")
    out = _required(out, "--out", "the results file to write")
    t = _audited(load_task(task), penetration_audit)
    _policy_arg(t, policy)
    jobs = ro.make_jobs(seed, episodes, _reset_options(offset_mm, tilt_deg, hole_error_mm, t))
    with backend.make(workers) as engine:
        records = _run_and_save(t, task, policy, jobs, engine, out, traces, "evaluate", seed)
    summary = ro.summarise(records)
    if as_json:
        sys.stdout.write(json.dumps(summary, indent=1) + "\n")
        return
    title = f"{t.name}: {policy}, {episodes} episodes, seed {seed}, {engine.describe()}"
    console.print(view.evaluation_table(summary, records, title))
    console.print(f"wrote {out}")


def _grid_json(grid: np.ndarray) -> list[list[float | None]]:
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in np.asarray(grid, dtype=float)]


@app.command("sweep-offsets")
@user_errors
@backend_options
def sweep_offsets(
    task: TaskArg,
    policy: PolicyOpt = None,
    vary: Annotated[
        str,
        typer.Option(
            help="What the grid sets: start = the start offset from the believed hole (the hole error "
            "drawn from the task, or --hole-error-mm); hole = the hole error, the paper's x-y stage (the "
            "start from the task, or --offset-mm).",
        ),
    ] = "start",
    x_mm: Annotated[
        str | None,
        typer.Option("--x-mm", help="Required: x of each cell, START:STOP:STEP (mm, STOP included)."),
    ] = None,
    y_mm: Annotated[
        str | None,
        typer.Option("--y-mm", help="Required: y of each cell, START:STOP:STEP (mm, STOP included)."),
    ] = None,
    episodes_per_cell: Annotated[int, typer.Option(min=1, help="Episodes in each cell.")] = 1,
    seed: Annotated[int, typer.Option(help="Run seed; episode i is seeded from (seed, i).")] = 0,
    tilt_deg: TiltOpt = None,
    offset_mm: Annotated[
        tuple[float, float] | None,
        typer.Option("--offset-mm", help="With --vary hole: the start offset x y (mm); default: the task's."),
    ] = None,
    hole_error_mm: Annotated[
        tuple[float, float] | None,
        typer.Option("--hole-error-mm", help="With --vary start: one hole error x y (mm) for every cell."),
    ] = None,
    cell_jitter_mm: Annotated[
        float,
        typer.Option(
            "--cell-jitter-mm",
            help="Each episode's start offset or hole error is drawn uniformly within ±this (mm) of "
            "its cell's centre on each axis, and within the grid's span, from the episode's seed; 0 "
            "(default) runs every episode at the centre. The simulator is deterministic, so with a "
            "deterministic policy this is what makes a cell's episodes differ.",
        ),
    ] = 0.0,
    workers: WorkersOpt = None,
    out: Annotated[Path | None, typer.Option(help="Required: sweep file (HDF5), written atomically.")] = None,
    png: Annotated[Path | None, typer.Option(help="Heatmap PNG (default: --out with .png).")] = None,
    resume: Annotated[
        bool, typer.Option(help="Run only the cells --out lacks (same task, policy, seed and grid).")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the grid as JSON.")] = False,
    backend: BackendChoice = BackendChoice(),
) -> None:
    """Success rate over a grid of start offsets (--vary start) or hole errors (--vary hole).

    Writes a sweep file (its ``vary`` attribute says which) and a heatmap PNG.

    The file is saved after each completed cell: Ctrl-C keeps the finished cells, and --resume
    runs only the rest (the result equals an uninterrupted sweep).
    """
    from stiffrl import plots
    from stiffrl.experiments import evaluate as ev
    from stiffrl.experiments import rollout as ro
    from stiffrl.io.results import Sweep, read_sweep, write_sweep

    policy = _required(policy, "--policy", "oracle, random, spiral, fixed:NAME or RUN_DIR/best.pt")
    x_text = _required(x_mm, "--x-mm", "START:STOP:STEP in mm")
    y_text = _required(y_mm, "--y-mm", "START:STOP:STEP in mm")
    out = _required(out, "--out", "the sweep file to write")
    try:
        xs, ys = ev.parse_range(x_text, "--x-mm"), ev.parse_range(y_text, "--y-mm")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if vary not in ev.VARY:
        raise UsageError(f"--vary {vary!r}: use one of {', '.join(ev.VARY)}")
    if vary == "hole" and hole_error_mm is not None:
        raise UsageError("--hole-error-mm: the grid sets the hole error with --vary hole; drop one")
    if vary == "start" and offset_mm is not None:
        raise UsageError("--offset-mm: the grid sets the start offset with --vary start; drop one")
    t = load_task(task)
    _policy_arg(t, policy)
    if vary == "hole":
        for value, option in ((xs, "--x-mm"), (ys, "--y-mm")):  # the jitter stays within the grid's span
            _check_xy((min(value), max(value)), option, t)
    options = _reset_options(offset_mm, tilt_deg, hole_error_mm, t)
    try:  # the plan checks the jitter (finite, ≥ 0)
        plan = ev.SweepPlan(xs, ys, episodes_per_cell, seed, options, vary=vary, jitter_mm=cell_jitter_mm)
    except ValueError as exc:
        raise UsageError(f"--cell-jitter-mm: {exc}") from None
    with backend.make(workers) as engine:
        attrs = run_metadata(
            t,
            task,
            policy,
            seed,
            engine,
            reset_options=json.dumps(options, sort_keys=True),
            vary=vary,
            cell_jitter_mm=cell_jitter_mm,
        )
        done: list[Any] = []
        if resume and out.exists():
            with _results_errors("--resume"):
                existing = read_sweep(out)
            why = ev.resume_mismatch(existing, attrs, plan)
            if why is not None:
                raise UsageError(f"--resume: {out}: {why}; give another --out or drop --resume")
            done = existing.episodes

        def save(records: list[Any]) -> None:
            write_sweep(out, Sweep(attrs, np.array(xs), np.array(ys), episodes_per_cell, records))

        n_cells = len(plan.cells)
        todo = n_cells - len(plan.complete_cells(done))
        with view.progress_bar(err_console) as bar:
            tid = bar.add_task("sweep", total=todo * episodes_per_cell, status="")
            successes = 0

            def on_result(rec: Any) -> None:
                nonlocal successes
                successes += bool(rec.summary.get("success"))
                bar.update(tid, advance=1, status=f"{successes} ok")

            def save_partial(exc: KeyboardInterrupt) -> str:
                partial = getattr(exc, "partial", None)
                if partial is not None:
                    save(partial)  # the finished cells, written atomically (also if Ctrl-C hit a save)
                cells = len(plan.complete_cells(partial or []))
                return f"interrupted: {cells} of {n_cells} cells saved to {out}; continue with --resume"

            with _exit_130_on_ctrl_c(save_partial):
                records = ev.run_sweep(t, policy, plan, engine, done=done, save=save, on_result=on_result)
    _note_lost_workers(engine)
    save(records)
    sweep = Sweep(attrs, np.array(xs), np.array(ys), episodes_per_cell, records)
    png_path = png or out.with_suffix(".png")
    plots.sweep_heatmap(sweep, png_path)
    grids = sweep.grids()
    if as_json:
        overall = {k: v for k, v in ro.summarise(records).items() if k != "results"}
        data = {
            "vary": vary,
            "x_mm": list(xs),
            "y_mm": list(ys),
            "episodes_per_cell": episodes_per_cell,
            "cell_jitter_mm": cell_jitter_mm,
            "success_rate": _grid_json(grids["success_rate"]),
            "episodes": grids["episodes"].tolist(),
            "mean_time_s": _grid_json(grids["mean_time_s"]),
            "overall": overall,
        }
        sys.stdout.write(json.dumps(data, indent=1) + "\n")
        return
    from rich.table import Table

    what = "hole error" if vary == "hole" else "start offset"
    table = Table(
        title=f"{t.name}: {policy}, success rate (%) per {what}, {episodes_per_cell} episodes per cell"
        + (f", each ±{cell_jitter_mm:g} mm about its centre" if cell_jitter_mm else "")
    )
    table.add_column("e_y \\ e_x (mm)" if vary == "hole" else "Δy \\ Δx (mm)")
    for x in xs:
        table.add_column(f"{x:g}", justify="right")
    for iy in reversed(range(len(ys))):
        rate = grids["success_rate"][iy]
        table.add_row(f"{ys[iy]:g}", *("—" if np.isnan(r) else f"{100 * r:.0f}" for r in rate))
    console.print(table)
    if todo < n_cells:
        console.print(f"resumed: {n_cells - todo} cells from {out}, {todo} run now")
    console.print(f"wrote {out} and {png_path}")


@app.command()
@user_errors
def histogram(
    files: Annotated[list[Path], typer.Argument(help="Results files (evaluate, rollout or sweep).")],
    out: Annotated[Path | None, typer.Option(help="PNG to write (default: FILE-hist.png).")] = None,
    labels: Annotated[
        str | None, typer.Option(help="Comma-separated labels, one per file (default: file names).")
    ] = None,
    overlay: Annotated[bool, typer.Option(help="All files in one panel instead of side by side.")] = False,
    bins: Annotated[int | None, typer.Option(min=1, help="Number of bins (default: automatic).")] = None,
) -> None:
    """Execution-time histograms of the successful episodes: total and per phase, mean and median."""
    from stiffrl import plots

    names = None
    if labels is not None:
        names = [s.strip() for s in labels.split(",")]
        if len(names) != len(files) or not all(names):
            raise UsageError(f"--labels {labels!r}: give {len(files)} non-empty labels, one per file")
    target = out or files[0].with_name(f"{files[0].stem}-hist.png")
    with _results_errors():
        datasets = plots.time_histograms(files, target, labels=names, overlay=overlay, bins=bins)
    for label, times, n in datasets:
        total = times.get("total", [])
        phases = ", ".join(f"{k} {np.mean(v):.3f} s" for k, v in times.items() if k != "total" and v)
        stats = (
            f"mean {np.mean(total):.3f} s, median {np.median(total):.3f} s ({phases})"
            if total
            else "no successes"
        )
        console.print(f"{label}: {len(total)}/{n} successful; {stats}")
    console.print(f"wrote {target}")


@plot_app.command("response")
@user_errors
def plot_response(
    results: Annotated[Path, typer.Argument(help="A results file with traces (evaluate, rollout).")],
    episode: Annotated[int, typer.Option(help="Episode index in the file (0-based).")] = 0,
    out: Annotated[Path | None, typer.Option(help="PNG to write (default: FILE-response-I.png).")] = None,
) -> None:
    """The paper's eight-panel response of one episode, the chosen stiffness as background."""
    from stiffrl import plots

    target = out or results.with_name(f"{results.stem}-response-{episode}.png")
    with _results_errors():
        plots.response(results, episode, target)
    console.print(f"wrote {target}")


@plot_app.command("actions")
@user_errors
def plot_actions(
    results: Annotated[Path, typer.Argument(help="A results file with traces (evaluate, rollout).")],
    out: Annotated[Path | None, typer.Option(help="PNG to write (default: FILE-actions.png).")] = None,
    capture_radius_mm: Annotated[
        float, typer.Option("--capture-radius-mm", min=0.0, help="Region half-width r about the hole axis.")
    ] = 0.5,
    frame: Annotated[
        str,
        typer.Option(help="nominal: tip from FK, from the nominal hole; true: part tip from the true hole."),
    ] = "nominal",
    as_json: Annotated[bool, typer.Option("--json", help="Print the region counts as JSON.")] = False,
) -> None:
    """The paper's action map: every agent step's stiffness at the tip's (x, y); counts per region."""
    from rich.table import Table

    from stiffrl import plots
    from stiffrl.analysis import FRAMES, REGIONS

    if frame not in FRAMES:
        raise UsageError(f"--frame {frame!r}: use one of {', '.join(FRAMES)}")
    target = out or results.with_name(f"{results.stem}-actions.png")
    with _results_errors():
        amap = plots.action_map_plot(results, target, radius_mm=capture_radius_mm, frame=frame)
    if as_json:
        sys.stdout.write(json.dumps(amap.to_json(), indent=1) + "\n")
        return
    table = Table(
        title=f"agent steps per region (r = {capture_radius_mm:g} mm, {frame} hole), {amap.episodes} episodes"
    )
    table.add_column("region")
    for name in amap.names:
        table.add_column(name, justify="right")
    table.add_column("all", justify="right")
    for region in REGIONS:
        counts = amap.counts[region]
        table.add_row(region, *(str(counts[n]) for n in amap.names), str(sum(counts.values())))
    console.print(table)
    if amap.skipped:
        console.print(f"{amap.skipped} episodes without traces skipped")
    console.print(f"wrote {target}")


# ------------------------------------------------------------------------------ studies
study_app = typer.Typer(
    help="Studies: the same episodes with one setting varied.", no_args_is_help=True, add_completion=False
)
app.add_typer(study_app, name="study")


@study_app.command("sampling")
@user_errors
@backend_options
def study_sampling(
    task: TaskArg,
    periods: Annotated[
        str, typer.Option("--periods", help="Admittance-model periods to compare, ms (comma-separated).")
    ] = "1,2,5,20",
    episodes: Annotated[int, typer.Option(min=1, help="Episodes per period (the same seeds at each).")] = 10,
    policy: Annotated[
        str, typer.Option(help="oracle (default), random, fixed:NAME, or a policy file (RUN_DIR/best.pt).")
    ] = "oracle",
    seed: Annotated[
        int, typer.Option(help="Run seed; episode i is seeded from (seed, i) at every period.")
    ] = 0,
    out: Annotated[
        Path | None, typer.Option(help="Study file (HDF5), written atomically after each period.")
    ] = None,
    offset_mm: OffsetOpt = None,
    tilt_deg: TiltOpt = None,
    workers: WorkersOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the study as JSON.")] = False,
    backend: BackendChoice = BackendChoice(),
) -> None:
    """The paper's Table II: recognition time and force deviation during contact per admittance period.

    Every period runs the same episodes (paired seeds). Ctrl-C keeps the periods already written to --out.
    """
    from stiffrl.experiments import study as study_lib
    from stiffrl.io.study import write_study

    try:
        period_list = study_lib.parse_periods_ms(periods)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    t = load_task(task)
    _policy_arg(t, policy)
    for p in period_list:  # every period must fit before anything runs
        try:
            study_lib.period_task(t, p)
        except TaskError as exc:
            raise UsageError(f"--periods: {exc}") from None
    engine = backend.make(workers)
    attrs = run_metadata(
        t, task, policy, seed, engine,
        kind="sampling", episodes=episodes, metric_definitions=study_lib.METRIC_DEFINITIONS,
    )  # fmt: skip

    def save(study: Any) -> None:
        if out is not None:
            write_study(
                out,
                attrs,
                [(p.period_ms, p.task.to_yaml(), p.summary(), p.records, p.metrics) for p in study.periods],
                study_lib.METRIC_UNITS,
            )

    with engine, view.progress_bar(err_console) as bar:
        tid = bar.add_task("study", total=episodes * len(period_list), status="")

        def on_result(period: float, rec: Any) -> None:
            bar.update(tid, advance=1, status=f"{period:g} ms")

        interrupted = "interrupted" + (f": the finished periods are in {out}" if out else "")
        with _exit_130_on_ctrl_c(lambda exc: interrupted):  # on_period saved each finished period
            study = study_lib.run_sampling_study(
                t,
                period_list,
                policy,
                episodes,
                seed,
                engine,
                _reset_options(offset_mm, tilt_deg),
                on_result=on_result,
                on_period=save,
            )
    if as_json:
        sys.stdout.write(json.dumps(study_lib.study_json(study), indent=1) + "\n")
        return
    console.print(
        view.study_table(
            study, f"{t.name}: sampling study, {policy}, {episodes} episodes per period, seed {seed}"
        )
    )
    console.print(view.STUDY_NOTE, markup=False)
    if out is not None:
        console.print(f"wrote {out}")


# ------------------------------------------------------------------------------ deployment (docs/bundle.md)
@contextlib.contextmanager
def _deploy_errors() -> Iterator[None]:
    """A bad bundle, token file or address (stiffrl.deploy's one-line errors) → exit 2."""
    from stiffrl.deploy.bundle import BundleError
    from stiffrl.deploy.server import ServeError

    try:
        yield
    except (BundleError, ServeError) as exc:
        raise UsageError(str(exc)) from None


@app.command("export")
@user_errors
def export_cmd(
    policy: Annotated[Path, typer.Argument(help="A policy file (RUN_DIR/best.pt).", show_default=False)],
    out: Annotated[Path, typer.Option(help="Bundle folder to write (atomically).")] = Path("policy-bundle"),
    task: Annotated[
        Path | None, typer.Option(help="Task file (default: the one stored in the policy file).")
    ] = None,
    force: Annotated[bool, typer.Option(help="Replace an existing --out.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
) -> None:
    """Export a policy as a bundle a controller runs without stiffrl: ONNX network + manifest.

    The ONNX network is checked against torch at export (≥ 10,000 states: identical greedy actions,
    Q within 1e-5); nothing is written if it fails.
    """
    from dataclasses import asdict

    from stiffrl.experiments.export import export_bundle

    t = load_task(task) if task is not None else None
    with _deploy_errors():
        rep = export_bundle(policy, out, task=t, force=force)
    if as_json:
        sys.stdout.write(json.dumps({**asdict(rep), "out": str(rep.out)}, indent=1) + "\n")
        return
    console.print(
        f"check: {rep.states_checked} states ({rep.states_recorded} recorded in training, "
        f"{rep.states_drawn} drawn about them; {rep.single_state_checked} also one at a time): "
        f"greedy actions {'identical' if rep.actions_equal else 'DIFFER'}, max |ΔQ| "
        f"{rep.max_abs_q_diff:.2g} (onnxruntime {rep.onnxruntime_version} vs torch)",
        markup=False,
    )
    console.print(f"wrote {rep.out} (task {rep.task_name}, {rep.n_actions} actions)", markup=False)


@app.command("ensemble")
@user_errors
def ensemble_cmd(
    sources: Annotated[
        list[Path],
        typer.Argument(
            help="Policy files (RUN_DIR/best.pt) and run folders trained with dqn.keep_snapshots: true.",
            show_default=False,
        ),
    ],
    out: Annotated[Path, typer.Option(help="Policy file to write (atomically).")] = Path("ensemble.pt"),
    top: Annotated[
        int, typer.Option(help="From each run folder, its networks of the N best evaluations.")
    ] = 3,
    force: Annotated[bool, typer.Option(help="Replace an existing --out.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
) -> None:
    """Combine networks into one policy file that acts on their mean Q (evaluate, sweep, export it).

    A run folder gives the networks of its --top best greedy evaluations on its training run's
    held-out episodes (the first is best.pt's); a policy file gives its network(s).
    """
    from stiffrl.experiments.ensemble import EnsembleError, write_ensemble

    try:
        rep = write_ensemble(sources, out, top=top, force=force)
    except EnsembleError as exc:
        raise UsageError(str(exc)) from None
    if as_json:
        sys.stdout.write(
            json.dumps({"out": str(rep.out), "task_name": rep.task_name, "members": rep.members}) + "\n"
        )
        return
    for m in rep.members:
        ev = m["eval"] or {}
        score = f"{100 * ev['success_rate']:.0f} % after episode {ev['episode']}" if ev else "no evaluation"
        console.print(f"  {m['source']}  ({score})", markup=False, soft_wrap=True)
    n = len(rep.members)
    console.print(
        f"wrote {rep.out}: {n} network{'s' if n != 1 else ''}, mean Q (task {rep.task_name})",
        markup=False,
        soft_wrap=True,
    )


@app.command("serve")
@user_errors
def serve_cmd(
    bundle: Annotated[
        Path, typer.Argument(help="A policy bundle folder (stiffrl export).", show_default=False)
    ],
    host: Annotated[
        str, typer.Option(help="Address to listen on; other than loopback it needs --token-file.")
    ] = "127.0.0.1",
    port: Annotated[int, typer.Option(min=0, max=65535, help="TCP port (0: any free one).")] = 7000,
    token_file: Annotated[
        Path | None, typer.Option("--token-file", help="File holding the shared token clients must send.")
    ] = None,
    max_connections: Annotated[int, typer.Option(min=1, help="Connections served at once.")] = 128,
    frame_timeout_s: Annotated[
        float, typer.Option(min=0.001, help="A frame must complete this long after its first byte, s.")
    ] = 2.0,
    idle_timeout_s: Annotated[
        float, typer.Option(min=0.001, help="Close a connection idle this long, s.")
    ] = 300.0,
) -> None:
    """Serve a bundle's policy over TCP (docs/protocol.md); one log line per connection. Ctrl-C stops."""
    import time

    from stiffrl.deploy import bundle as bl
    from stiffrl.deploy import server as sv

    def log(line: str) -> None:
        stamp = time.strftime("%H:%M:%S")
        err_console.print(f"{stamp} {line}", markup=False, highlight=False, soft_wrap=True)

    with _deploy_errors():
        b = bl.load_bundle(bundle)
        engine = bl.OnnxPolicy(b)
        check = bl.check_against_recorded(b, engine)
        token = sv.read_token_file(token_file) if token_file is not None else None
        cfg = sv.ServerConfig(host, port, token, max_connections, frame_timeout_s, 5.0, idle_timeout_s)
        server = sv.PolicyServer(b, engine, cfg, log=log)
    # SIGTERM stops it as Ctrl-C does from before the port opens: a supervisor's stop right after
    # the first connection is no kill (exit 0, the last lines logged)
    with sv.sigterm_as_interrupt():
        try:
            with _deploy_errors():
                bound = server.start()
            log(
                f"serving {bundle} (task {b.manifest['task']['name']}, {len(b.actions)} actions; "
                f"onnxruntime re-check on {check['states']} states: max |ΔQ| "
                f"{check['max_abs_q_diff']:.2g}) on {bound[0]}:{bound[1]}"
                + (" with a token" if token else "")
            )
            server.wait()
        except KeyboardInterrupt:
            log("stopping")
        finally:
            server.stop()


if __name__ == "__main__":  # pragma: no cover
    app()


# ------------------------------------------------------------------------------ the entry point
#: click's base of every usage error (typer vendors click; reach it through a public typer class).
_CLICK_EXCEPTION: type[Exception] = next(
    c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException"
)


def run(argv: list[str] | None = None) -> int:
    """The ``stiffrl`` console command: :data:`app`, with a bad option or argument reported as one
    line (``error: …``) and exit code 2 instead of click's usage panel. ``stiffrl`` alone and
    ``--help`` still print the help."""
    try:
        rc = app(args=argv, prog_name="stiffrl", standalone_mode=False)
    except _CLICK_EXCEPTION as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":
            exc.show()  # type: ignore[attr-defined]
            return 0
        message = exc.format_message()  # type: ignore[attr-defined]
        ctx = getattr(exc, "ctx", None)
        where = f"{ctx.command_path}: " if ctx is not None else ""
        err_console.print(
            f"error: {where}{message}", markup=False, emoji=False, highlight=False, soft_wrap=True
        )
        return 2
    except typer.Abort:
        err_console.print("aborted", markup=False)
        return 1
    return rc if isinstance(rc, int) else 0


def main_entry() -> None:
    """``python -m stiffrl`` and the console script."""
    sys.exit(run())
