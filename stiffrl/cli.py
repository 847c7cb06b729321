"""The ``stiffrl`` command line. It only wires: parse → load → call the library → print.

Errors a user can cause (a bad task file, a bad option value) exit with code 2 and one line on
stderr naming the file, the field and the reason — never a traceback.
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console

from stiffrl import __version__
from stiffrl.config import TaskError, load_task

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
            err_console.print(f"error: {exc}", markup=False, highlight=False, soft_wrap=True)
            raise typer.Exit(code=2) from None

    return wrapper  # type: ignore[return-value]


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
        f"  clearance {geo.clearance_m * 1e6:.1f} µm, actions {', '.join(t.stiffness.action_names)}, "
        f"controller {t.controller.period_ms:g} ms, admittance {t.admittance.period_ms:g} ms, "
        f"agent {t.agent.period_ms:g} ms ({t.ticks_per_action} ticks), max {t.termination.max_steps} steps"
    )


def _parse_periods(text: str) -> tuple[float, ...]:
    try:
        periods = tuple(float(p) for p in text.split(",") if p.strip())
    except ValueError:
        raise UsageError(f"--periods: {text!r} is not a comma-separated list of milliseconds") from None
    if not periods or any(p <= 0 for p in periods):
        raise UsageError(f"--periods: {text!r}: give positive periods in ms, e.g. 1,2,5,20")
    return tuple(p * 1e-3 for p in periods)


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


if __name__ == "__main__":  # pragma: no cover
    app()
