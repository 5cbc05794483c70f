"""The ``kinesynth`` command.

Each subcommand is one ``add_<name>_command(subparsers)`` function that builds its parser and sets
``handler``: a function ``(args, console) -> exit code``. To add a subcommand, write such a function and
append it to ``COMMANDS``. Every ``KinesynthError`` raised by a handler is printed as one line
``kinesynth: error: <message>`` on stderr and gives exit code 2; argparse usage errors give 2 as well.

``run`` and ``check`` are the front ends of :mod:`kinesynth.scenario`. Handlers import what they need
(robot models, solvers, plots) when they run, so that ``kinesynth --help`` imports none of it; a malformed scenario prints one ``kinesynth: error: file:line: ...`` line per problem.

The table builders (``robots_table``, ``robot_summary_table``, ``joints_table``, ``pair_filter_table``)
are public so that scripts can print the same tables as ``kinesynth robots``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import kinesynth
from kinesynth.errors import InvalidInputError, KinesynthError
from kinesynth.scenario.executors import EXECUTORS, RAY_INSTALL, make_executor

if TYPE_CHECKING:  # rich and the robot models (Pinocchio) are imported where a handler needs them
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    from kinesynth.robots import Robot

PROG = "kinesynth"

ERROR_EXIT = 2
#: Console width when the output is not a terminal (a file, a pipe, a test): wide enough that tables
#: keep one line per row.
PIPE_WIDTH = 200

Handler = Callable[[argparse.Namespace, "Console"], int]


# ----------------------------------------------------------------------------------------------------
# Tables
# ----------------------------------------------------------------------------------------------------
def make_console() -> Console:
    """A rich console on stdout; off a terminal (and without ``COLUMNS``) PIPE_WIDTH columns wide."""
    from rich.console import Console

    console = Console()
    if not console.is_terminal and "COLUMNS" not in os.environ:
        console.width = PIPE_WIDTH
    return console


class LazyConsole:
    """The console of :func:`make_console`, made on first use: a handler that prints plain text (the
    robot list) does not import rich."""

    def __init__(self) -> None:
        self._console: Console | None = None

    def __getattr__(self, name: str) -> object:
        if self._console is None:
            self._console = make_console()
        return getattr(self._console, name)


def _text(value: object) -> Text:
    """A table cell shown literally (no rich markup in robot names or file paths)."""
    from rich.text import Text

    return Text(str(value))


def _number(value: float, digits: int = 3) -> Text:
    from rich.text import Text

    text = f"{value:.{digits}f}" if not math.isinf(value) else "inf" if value > 0 else "-inf"
    return Text(text)


def joint_type(robot: Robot, index: int) -> str:
    """``"revolute"`` or ``"prismatic"`` for actuated joint ``index`` of ``robot``."""
    short = robot.model.joints[int(robot.joint_ids[index])].shortname()
    return "prismatic" if "Prismatic" in short or short.startswith("JointModelP") else "revolute"


ROBOTS_COLUMNS = ("name", "kind", "DOF", "active collision pairs", "skin sensors", "source")


def robots_rows(names: Sequence[str] | None = None) -> list[tuple[str, ...]]:
    """One row per built-in robot (``ROBOTS_COLUMNS``), from the catalogue
    (:mod:`kinesynth.robots.catalog`): no model is loaded."""
    from kinesynth.robots.catalog import BUILTINS, list_robots

    rows = []
    for name in list_robots() if names is None else names:
        if name not in BUILTINS:
            raise InvalidInputError(
                f"unknown built-in robot {name!r}; the built-in robots are {', '.join(list_robots())}"
            )
        spec = BUILTINS[name]
        rows.append(
            tuple(
                map(
                    str,
                    (spec.name, spec.kind, spec.dof, spec.active_pairs, spec.skin_count, spec.description),
                )
            )
        )
    return rows


def robots_table(names: Sequence[str] | None = None) -> Table:
    """One row per built-in robot: name, kind, DOF, active collision pairs, skin sensors, source (a rich
    table of :func:`robots_rows`)."""
    from rich.table import Table

    table = Table(title="kinesynth built-in robots")
    for column in ROBOTS_COLUMNS:
        numeric = column in ("DOF", "active collision pairs", "skin sensors")
        table.add_column(column, justify="right" if numeric else "left", no_wrap=column == "name")
    for row in robots_rows(names):
        table.add_row(*map(_text, row))
    return table


def plain_table(title: str, columns: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A table as aligned plain text: a title, a header, a rule and the rows (columns two spaces apart)."""
    widths = [max(len(cell) for cell in column) for column in zip(columns, *rows, strict=False)]
    lines = [
        "  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip()
        for row in [tuple(columns), *rows]
    ]
    return "\n".join([title, lines[0], "  ".join("-" * width for width in widths), *lines[1:]])


def robot_summary_table(robot: Robot) -> Table:
    """Key facts of one robot: source files, DOF, floating base, named postures, pairs, skin."""
    from rich.table import Table

    info = robot.info
    table = Table(title=f"robot {robot.name}", show_header=False)
    table.add_column("property", style="bold", no_wrap=True)
    table.add_column("value")
    base = "no"
    if robot.base_pose is not None:
        x, y, z = robot.base_pose[:3]
        base = f"yes (held at base_pose: x={x:.3f} y={y:.3f} z={z:.3f} m)"
    rows = [
        ("kind", info.kind),
        ("source", info.source),
        ("URDF", info.urdf_path),
        ("SRDF", info.srdf_path or "none"),
        ("DOF (actuated joints)", robot.nq),
        ("floating base", base),
        ("named postures", ", ".join(robot.posture_names)),
        ("collision geometries", robot.collision_model.ngeoms),
        ("active collision pairs", len(robot.collision_pairs)),
        ("skin sensors", info.skin_count),
    ]
    for key, value in rows:
        table.add_row(_text(key), _text(value))
    return table


def joints_table(robot: Robot) -> Table:
    """One row per actuated joint: position limits, velocity, acceleration and effort limits."""
    from rich.table import Table

    table = Table(
        title=f"{robot.name} joints",
        caption="revolute: rad, rad/s, rad/s², N·m; prismatic: m, m/s, m/s², N",
    )
    table.add_column("joint", no_wrap=True)
    table.add_column("type")
    for header in ("lower", "upper", "velocity limit", "acceleration limit", "effort limit"):
        table.add_column(header, justify="right")
    for i, name in enumerate(robot.joint_names):
        table.add_row(
            _text(name),
            _text(joint_type(robot, i)),
            _number(robot.lower[i]),
            _number(robot.upper[i]),
            _number(robot.velocity_limit[i]),
            _number(robot.acceleration_limit[i], 2),
            _number(robot.effort_limit[i], 2),
        )
    return table


def pair_filter_table(robot: Robot) -> Table:
    """How the collision pairs were filtered: all pairs, each rule's removals, the active pairs."""
    from rich.table import Table
    from rich.text import Text

    report = robot.info.pair_filter
    table = Table(title=f"{robot.name} collision-pair filter")
    table.add_column("step")
    table.add_column("pairs", justify="right")
    table.add_column("remaining", justify="right")
    remaining = report.all_pairs
    table.add_row(_text("all pairs"), _text(report.all_pairs), _text(remaining))
    for label, removed in (
        ("adjacent links", report.adjacent),
        ("SRDF-disabled", report.srdf_disabled),
        ("touching in reference postures", report.touching_reference),
        ("always colliding", report.always_colliding),
    ):
        remaining -= removed
        table.add_row(_text(label), _text(f"-{removed}" if removed else "0"), _text(remaining))
    table.add_row(Text("active", style="bold"), _text(report.active), _text(report.active))
    return table


def print_robot(console: Console, robot: Robot) -> None:
    """Everything ``kinesynth robots show`` prints about ``robot``."""
    console.print(robot_summary_table(robot))
    console.print(joints_table(robot))
    console.print(pair_filter_table(robot))


# ----------------------------------------------------------------------------------------------------
# Subcommands
# ----------------------------------------------------------------------------------------------------
def add_robots_command(subparsers: argparse._SubParsersAction) -> None:
    robots = subparsers.add_parser(
        "robots",
        help="list the built-in robots, or show one robot's joints and collision pairs",
        description="Without an action: a table of every built-in robot. 'show NAME': one robot in detail.",
    )
    robots.set_defaults(handler=run_robots_list)
    actions = robots.add_subparsers(dest="robots_action", metavar="ACTION")
    show = actions.add_parser(
        "show",
        help="joints, limits, named postures, floating base and collision-pair filter of one robot",
        description="Joints, limits, named postures, floating base and collision-pair filter of one robot.",
    )
    show.add_argument(
        "name", metavar="NAME", help="a built-in robot (kinesynth robots lists them) or a .urdf path"
    )
    show.set_defaults(handler=run_robots_show)


def run_robots_list(args: argparse.Namespace, console: Console) -> int:
    """Plain text, so that listing imports neither the robot models nor rich (0.13 s of start-up)."""
    print(plain_table("kinesynth built-in robots", ROBOTS_COLUMNS, robots_rows()))
    return 0


def run_robots_show(args: argparse.Namespace, console: Console) -> int:
    from kinesynth.robots import load_robot

    print_robot(console, load_robot(args.name))
    return 0


def _jobs(value: str) -> int:
    try:
        jobs = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--jobs must be a whole number >= 1, got {value!r}") from None
    if jobs < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be a whole number >= 1, got {value!r}")
    return jobs


def error_console() -> Console:
    """A rich console on stderr (progress bars, warnings, errors), PIPE_WIDTH wide off a terminal."""
    from rich.console import Console

    console = Console(stderr=True)
    if not console.is_terminal and "COLUMNS" not in os.environ:
        console.width = PIPE_WIDTH
    return console


def scenario_errors(handler: Handler) -> Handler:
    """Print each problem of a ``ScenarioError`` on its own ``kinesynth: error:`` line (exit code 2)."""

    def wrapped(args: argparse.Namespace, console: Console) -> int:
        from kinesynth.scenario.yamlfile import ScenarioError  # not the solvers: Ray starts first

        try:
            return handler(args, console)
        except ScenarioError as error:
            for problem in error.problems:
                print(f"{PROG}: error: {one_line(problem)}", file=sys.stderr)
            return ERROR_EXIT

    return wrapped


def add_run_command(subparsers: argparse._SubParsersAction) -> None:
    run = subparsers.add_parser(
        "run",
        help="run a scenario (YAML pipeline): trajectories, metrics.json, plots, 3-D animation page",
        description=(
            "Run the steps of a scenario file and write its results folder: trajectories/*.csv, "
            "metrics.json, the plots (PNG) and animation pages (HTML) its steps ask for, and the files of "
            "its export steps. A folder of scenarios runs them all; a scenario with a sweep runs every "
            "point. An existing results folder is moved to DIR.previous; nothing is written when a "
            "scenario is malformed (exit code 2)."
        ),
    )
    run.add_argument(
        "scenario", metavar="SCENARIO|DIR", type=Path, help="a scenario .yaml file or a folder of them"
    )
    run.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        help="results folder (default results/NAME); for a folder of scenarios, the parent of one folder each",
    )
    add_executor_options(run)
    run.add_argument("--quiet", "-q", action="store_true", help="do not print the steps' warnings")
    run.set_defaults(handler=scenario_errors(run_scenarios))


def add_executor_options(parser: argparse.ArgumentParser) -> None:
    """``--jobs``, ``--executor local|ray`` and ``--address`` (a Ray cluster)."""
    parser.add_argument(
        "--jobs", "-j", metavar="N", type=_jobs, default=1, help="processes to run scenarios in (default 1)"
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help=(
            "where the runs go: 'local' (this process, or --jobs processes; the default) or 'ray' (one Ray "
            f"task per scenario and sweep point; needs {RAY_INSTALL})"
        ),
    )
    parser.add_argument(
        "--address",
        metavar="ADDRESS",
        help=(
            "with --executor ray: the Ray cluster, 'auto' (the one 'ray start --head' started here) or "
            "'ray://HOST:PORT'; default: a local Ray instance with this machine's cores (or --jobs CPUs)"
        ),
    )


def run_scenarios(args: argparse.Namespace, console: Console) -> int:
    # made before the solvers are imported: a Ray executor starts or joins Ray meanwhile
    executor = make_executor(args.executor, args.jobs, args.address)
    from kinesynth.scenario.batch import run_command

    return run_command(
        args.scenario,
        args.out,
        args.jobs,
        console,
        error_console(),
        quiet=args.quiet,
        executor=executor,
        address=args.address,
    )


def add_check_command(subparsers: argparse._SubParsersAction) -> None:
    check = subparsers.add_parser(
        "check",
        help="regenerate scenarios' trajectories and compare them with their golden trajectories",
        description=(
            "Regenerate the trajectories of a scenario (or of every scenario in a folder) and compare them "
            "with the golden trajectories stored beside it in golden/NAME/, within the scenario's tolerances. "
            "Prints the maximum and RMS deviation of each trajectory. Exit code 0 when all match, 1 on a "
            "regression, 2 when a scenario is malformed or fails. Only --update writes golden trajectories."
        ),
    )
    check.add_argument(
        "scenario", metavar="SCENARIO|DIR", type=Path, help="a scenario .yaml file or a folder of them"
    )
    check.add_argument("--update", action="store_true", help="rewrite the golden trajectories from this run")
    add_executor_options(check)
    check.set_defaults(handler=scenario_errors(check_scenarios))


def check_scenarios(args: argparse.Namespace, console: Console) -> int:
    # made before the solvers are imported: a Ray executor starts or joins Ray meanwhile
    executor = make_executor(args.executor, args.jobs, args.address)
    from kinesynth.scenario.batch import check_command

    return check_command(
        args.scenario,
        args.update,
        args.jobs,
        console,
        error_console(),
        executor=executor,
        address=args.address,
    )


RAY_DESCRIPTION = (
    "--executor ray without --address starts a local Ray instance on its first run and reuses it on later "
    "runs; it stops by itself when idle. 'stop' stops it now."
)


def add_ray_command(subparsers: argparse._SubParsersAction) -> None:
    help_ = "kinesynth's local Ray instance: 'stop' stops it"
    ray = subparsers.add_parser("ray", help=help_, description=RAY_DESCRIPTION)
    actions = ray.add_subparsers(dest="ray_action", metavar="ACTION", required=True)
    actions.add_parser("stop", help="stop kinesynth's local Ray instance").set_defaults(handler=run_ray_stop)


def run_ray_stop(args: argparse.Namespace, console: Console) -> int:
    from kinesynth.scenario.ray_instance import stop

    console.print(
        "stopped kinesynth's local Ray instance" if stop() else "no local Ray instance of kinesynth runs"
    )
    return 0


#: Subcommand builders, in the order ``kinesynth --help`` lists them.
COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    add_robots_command,
    add_run_command,
    add_check_command,
    add_ray_command,
]


# ----------------------------------------------------------------------------------------------------
# Entry point
# ----------------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="kinesynth: robot motion synthesis and editing by optimisation.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {kinesynth.__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add_command in COMMANDS:
        add_command(subparsers)
    return parser


def one_line(message: str) -> str:
    """``message`` on a single line (multi-line solver or parser messages joined with '; ')."""
    return "; ".join(line.strip() for line in str(message).splitlines() if line.strip())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``kinesynth`` command with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # --help, --version and usage errors
        code = exit_.code
        return 0 if code is None else code if isinstance(code, int) else ERROR_EXIT
    handler: Handler = args.handler
    try:
        return handler(args, LazyConsole())  # type: ignore[arg-type]
    except KinesynthError as error:
        print(f"{PROG}: error: {one_line(str(error)) or type(error).__name__}", file=sys.stderr)
        return ERROR_EXIT
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
