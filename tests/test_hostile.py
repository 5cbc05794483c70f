"""Hostile input: every public function and method, fed generated garbage, fails cleanly or works.

Issue 12. The table ``ENTRIES`` lists the public surface (README / DESIGN.md "Public surface", and the
command line). Each entry is a call with valid arguments and, per argument, a strategy of bad values for
it: wrong types, wrong shapes, NaN and inf, extreme magnitudes, empty inputs, strings, None, corrupt
files. One argument at a time is replaced by a drawn bad value. Whatever the call does, it must

- raise nothing but a ``KinesynthError`` subclass (or succeed: an extreme but valid value may work),
- print nothing (file descriptors 1 and 2), warn only with ``KinesynthWarning``,
- leave no file behind in its working folder when it fails,
- not run away: a call still running after ``HARD_LIMIT_S`` is stopped and fails the test (a guard against
  unbounded work, not a timing assertion: an absurd but valid request, such as a velocity scale of 1e-9 that
  makes a 20,000 s motion sampled at 100 Hz, may take seconds on a loaded machine).

The command line (``kinesynth.cli.main``) may print, but on failure only ``kinesynth: error:`` lines (or
argparse's usage message), and never a traceback. A new public function is one more entry.
"""

from __future__ import annotations

import os
import resource
import signal
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import kinesynth as ks
from kinesynth.cli import main as cli_main
from kinesynth.errors import KinesynthError, KinesynthWarning

#: A call still running after this long is stopped (the deadline is only checked once a call returns).
HARD_LIMIT_S = 30
#: Memory a call may allocate beyond what the process holds: more raises MemoryError (and fails the test),
#: so that an unchecked size cannot exhaust the machine's memory.
MEMORY_HEADROOM = 3 * 2**30
#: Examples per (function, argument): the table has about 130 such pairs.
EXAMPLES = 6
SPECIAL_NUMBERS = [
    float("nan"),
    float("inf"),
    -float("inf"),
    1e308,
    -1e308,
    1e300,
    5e-324,
    1e-300,
    1e-9,
    -1e-9,
    0.0,
    -0.0,
    -1.0,
    1e7,
    1e9,
    10**7,
    10**12,
    2**63,
    -(2**63),
    0,
    -1,
]
BAD_TOKENS = ["nan", "inf", "-inf", "1e400", "-1e308", "abc", "", "0", "-1", "1e300", "1 2", "0x10", "1,5"]


# ------------------------------------------------------------------------------------------ garbage
def generic_garbage() -> st.SearchStrategy:
    """Values of the wrong type, or numbers that are not finite or absurdly large or small."""
    return st.one_of(
        st.none(),
        st.booleans(),
        st.text(max_size=4),
        st.binary(max_size=4),
        st.sampled_from(SPECIAL_NUMBERS),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(10**30), max_value=10**30),
        st.complex_numbers(max_magnitude=1e3),
        st.sampled_from(
            [[], {}, (), "[]", "None", object(), np.array([]), np.zeros((0, 3)), np.array(["a"])]
        ),
        st.lists(st.sampled_from(SPECIAL_NUMBERS), max_size=4),
        st.just([[1.0], [1.0, 2.0]]),
        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    )


def bad_array(shape: tuple[int, ...], valid: np.ndarray | None = None) -> st.SearchStrategy:
    """Arrays like the ``shape`` one expected, but with a bad entry, a wrong shape or a wrong dtype."""
    base = np.zeros(shape) if valid is None else np.asarray(valid, dtype=float)

    def with_bad_entry(draw_value: tuple[int, float]) -> np.ndarray:
        index, value = draw_value
        out = base.copy().ravel()
        if out.size:
            out[index % out.size] = value
        return out.reshape(base.shape)

    entries = st.tuples(st.integers(0, 10**6), st.sampled_from(SPECIAL_NUMBERS[:12]))
    wrong_shapes = st.sampled_from(
        [
            base.ravel()[:-1],
            np.append(base.ravel(), 0.0),
            base[None],
            base.T if base.ndim > 1 else base[:, None],
            base.ravel().tolist()[:1],
            np.zeros(0),
            np.float64(0.0),
        ]
    )
    wrong_dtypes = st.sampled_from(
        [
            base.astype(str),
            base.astype(object),
            base.astype(bool),
            base.astype(complex),
            base.tolist() and [str(v) for v in base.ravel().tolist()],
            [None] * max(base.size, 1),
        ]
    )
    return st.one_of(entries.map(with_bad_entry), wrong_shapes, wrong_dtypes, generic_garbage())


def bad_scalar() -> st.SearchStrategy:
    """A bad real number: wrong type, not finite, negative, zero, absurd."""
    return generic_garbage()


def bad_names(valid: list[str]) -> st.SearchStrategy:
    """Name lists with unknown, empty, duplicated or non-string entries."""
    first = valid[0] if valid else "x"
    return st.one_of(
        generic_garbage(),
        st.sampled_from(
            [
                [],
                [""],
                [" "],
                [first, first],
                ["no_such_name"],
                [1, 2],
                [None],
                [*valid, "extra"],
                valid[:-1],
                [" " + first],
            ]
        ),
        st.lists(st.text(max_size=3), max_size=3),
    )


def corrupt_bytes(valid: bytes) -> st.SearchStrategy:
    """A valid file's bytes truncated, with a byte changed, or replaced by garbage."""
    truncated = st.integers(0, max(len(valid) - 1, 0)).map(lambda n: valid[:n])
    flipped = st.tuples(st.integers(0, max(len(valid) - 1, 0)), st.integers(0, 255)).map(
        lambda p: valid[: p[0]] + bytes([p[1]]) + valid[p[0] + 1 :]
    )
    return st.one_of(
        truncated,
        flipped,
        st.binary(max_size=64),
        st.sampled_from([b"", b"PK\x03\x04garbage", b"\x00" * 16, b"\xff\xfe", b"{}", b"[]", b"null"]),
    )


# ------------------------------------------------------------------------------------------ context
@dataclass(repr=False)
class Context:
    """Robots, postures, trajectories, a verb and valid files, built once for the whole module."""

    arm: ks.Robot
    humanoid: ks.Robot
    rest: np.ndarray
    reach: np.ndarray
    standing: np.ndarray
    traj: ks.Trajectory
    humanoid_traj: ks.Trajectory
    keyframes: ks.KeyframeMotion
    examples: list[ks.Trajectory]
    adverbs: np.ndarray
    verb: ks.Verb
    files: dict[str, bytes] = field(default_factory=dict)

    def __repr__(self) -> str:  # hypothesis prints the arguments of a failing example
        return "Context(isac_arm, talos, ...)"


URDF_TEMPLATE = """<?xml version="1.0"?>
<robot name="hostile">
  <link name="base"><collision><geometry><box size="{box} 0.1 0.1"/></geometry></collision></link>
  <link name="tip">
    <inertial><mass value="{mass}"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <collision><origin xyz="0 0 0.3"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <joint name="hinge" type="{kind}">
    <origin xyz="0 0 {offset}"/><parent link="base"/><child link="tip"/><axis xyz="0 1 0"/>
    <limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="{velocity}"/>
  </joint>
</robot>
"""
URDF_FIELDS = {
    "box": "0.1",
    "mass": "1",
    "kind": "revolute",
    "offset": "0.1",
    "lower": "-1",
    "upper": "1",
    "effort": "1",
    "velocity": "1",
}
SCENARIO = """robot: isac_arm
steps:
  - keyframes:
      name: k
      rate_hz: {rate}
      interpolation: {interpolation}
      keyframes: [{{time: 0, posture: rest}}, {{time: {end}, posture: rest, set: {{right_elbow: {elbow}}}}}]
  - time: {{name: t, input: k, rate_hz: {rate}}}
"""
SCENARIO_FIELDS = {"rate": "20", "interpolation": "linear", "end": "1", "elbow": "0.5"}


def build_context() -> Context:
    arm, humanoid = ks.load_robot("isac_arm"), ks.load_robot("talos")
    rest = arm.posture("rest")
    reach = rest.copy()
    reach[arm.joint_index("right_shoulder_pitch")] = 0.8
    reach[arm.joint_index("right_elbow")] = 0.5
    times = np.linspace(0.0, 1.0, 11)
    s = (times / times[-1])[:, None]
    traj = ks.Trajectory(times, (1 - s) * rest + s * reach, arm.joint_names)
    standing = humanoid.posture("standing")
    wave = standing.copy()
    wave[humanoid.joint_index("arm_left_4_joint")] -= 0.3
    humanoid_traj = ks.Trajectory(times, (1 - s) * standing + s * wave, humanoid.joint_names)
    keyframes = ks.KeyframeMotion([0.0, 1.0], [rest, reach], arm.joint_names, "minimum_jerk")
    adverbs = np.array([[0.0], [0.5], [1.0]])
    examples = [
        ks.KeyframeMotion(
            [0.0, 1.0 + a], [rest, rest + a * (reach - rest)], arm.joint_names, "minimum_jerk"
        ).sample(20.0)
        for a in adverbs[:, 0]
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KinesynthWarning)
        verb = ks.Verb.fit(
            examples,
            adverbs,
            robot=arm,
            num_points=40,
            keytimes=[[0.0, e.duration] for e in examples],
        )
    context = Context(
        arm, humanoid, rest, reach, standing, traj, humanoid_traj, keyframes, examples, adverbs, verb
    )
    with tempfile.TemporaryDirectory() as folder:
        for suffix in ("csv", "json", "npz"):
            traj.save(Path(folder) / f"t.{suffix}")
            context.files[suffix] = (Path(folder) / f"t.{suffix}").read_bytes()
        verb.save(Path(folder) / "v.verb")
        context.files["verb"] = (Path(folder) / "v.verb").read_bytes()
    # Lazy, cached parts are built here, not inside a timed call.
    for robot in (arm, humanoid):
        _ = robot.skin, robot.pair_sweep, robot.clearest_posture, robot.reference_clearance
    return context


@pytest.fixture(scope="module")
def context() -> Context:
    return build_context()


# ------------------------------------------------------------------------------------------- entries
Call = Callable[..., object]
Strategies = dict[str, Callable[[Context], st.SearchStrategy]]


@dataclass(frozen=True)
class Entry:
    """One public function: ``call(ctx, folder, **arguments)``, its valid arguments and bad values."""

    name: str
    call: Call
    valid: Callable[[Context], dict[str, Any]]
    bad: Strategies
    cli: bool = False
    #: Input files the call writes itself before calling the library (not "left behind").
    inputs: frozenset[str] = frozenset()


def garbage(_: Context) -> st.SearchStrategy:
    return generic_garbage()


def arm_posture(ctx: Context) -> st.SearchStrategy:
    return bad_array((ctx.arm.nq,), ctx.rest)


def humanoid_posture(ctx: Context) -> st.SearchStrategy:
    return bad_array((ctx.humanoid.nq,), ctx.standing)


def base_pose(ctx: Context) -> st.SearchStrategy:
    valid = ctx.humanoid.base_pose
    return st.one_of(
        bad_array((7,), valid),
        st.sampled_from([np.zeros(7), np.r_[valid[:3], 0, 0, 0, 5], np.r_[valid[:3], 0.5, 0.5, 0.5, 0.6]]),
    )


def robot_garbage(ctx: Context) -> st.SearchStrategy:
    return st.one_of(generic_garbage(), st.sampled_from(["isac_arm", ctx.arm.model, ctx.traj]))


def frame_names(ctx: Context) -> st.SearchStrategy:
    return st.one_of(generic_garbage(), st.sampled_from(["", "no_such_frame", " right_hand", "universe "]))


def trajectory_garbage(ctx: Context) -> st.SearchStrategy:
    other = ks.Trajectory([0.0, 1.0], np.zeros((2, 2)), ["a", "b"])
    single = ks.Trajectory([0.0], ctx.rest[None], ctx.arm.joint_names)
    return st.one_of(generic_garbage(), st.sampled_from([other, single, ctx.keyframes, ctx.rest, "traj.csv"]))


def times_garbage(ctx: Context) -> st.SearchStrategy:
    n = ctx.traj.n_samples
    return st.one_of(
        bad_array((n,), ctx.traj.times),
        st.sampled_from(
            [ctx.traj.times[::-1], np.zeros(n), np.r_[ctx.traj.times[:-1], 1e300], np.full(n, 1e300)]
        ),
    )


def rate_garbage(_: Context) -> st.SearchStrategy:
    return st.one_of(generic_garbage(), st.sampled_from([1e7, 1e9, 1e-9, 1e300, 10**7, 5e-324]))


def count_garbage(_: Context) -> st.SearchStrategy:
    return st.one_of(generic_garbage(), st.sampled_from([0, -5, 10**7, 10**9, 2.5, 1e12, float(10**7)]))


def kind_garbage(_: Context) -> st.SearchStrategy:
    return st.one_of(generic_garbage(), st.sampled_from(["", "Linear", "cubic ", "nearest", "quintic"]))


def file_garbage(suffix: str, key: str) -> Callable[[Context], st.SearchStrategy]:
    def strategy(ctx: Context) -> st.SearchStrategy:
        return corrupt_bytes(ctx.files[key]).map(lambda data: (suffix, data))

    return strategy


def urdf_garbage(_: Context) -> st.SearchStrategy:
    fields = st.fixed_dictionaries(
        {key: st.one_of(st.just(value), st.sampled_from(BAD_TOKENS)) for key, value in URDF_FIELDS.items()}
    )
    kinds = st.sampled_from(["revolute", "prismatic", "continuous", "fixed", "floating", "planar", "bogus"])
    template = st.tuples(fields, kinds).map(lambda p: URDF_TEMPLATE.format(**{**p[0], "kind": p[1]}).encode())
    whole = URDF_TEMPLATE.format(**URDF_FIELDS).encode()
    return st.one_of(template, template, corrupt_bytes(whole))


def scenario_garbage(_: Context) -> st.SearchStrategy:
    fields = st.fixed_dictionaries(
        {
            key: st.one_of(st.just(value), st.sampled_from([*BAD_TOKENS, "[1, 2]", "{a: 1}", "null"]))
            for key, value in SCENARIO_FIELDS.items()
        }
    )
    whole = SCENARIO.format(**SCENARIO_FIELDS).encode()
    return st.one_of(fields.map(lambda f: SCENARIO.format(**f).encode()), corrupt_bytes(whole))


def write(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


def options_of(kwargs: dict[str, Any], *names: str) -> dict[str, Any]:
    return {k: v for k, v in kwargs.items() if k not in names}


def arm_entry(
    name: str,
    method: Callable[..., object],
    extra: dict[str, Any] | None = None,
    bad: Strategies | None = None,
) -> Entry:
    """A Robot method on the arm taking a posture ``q`` (and the given extra arguments)."""
    extra = extra or {}
    return Entry(
        f"Robot.{name}",
        lambda ctx, folder, **kw: method(ctx.arm, **kw),
        lambda ctx: {"q": ctx.rest, **extra},
        {"q": arm_posture, **(bad or {})},
    )


def humanoid_entry(name: str, method: Callable[..., object], extra: dict[str, Any] | None = None) -> Entry:
    """A Robot method on the humanoid taking ``q`` and ``base_pose``."""
    extra = extra or {}
    return Entry(
        f"Robot.{name}[talos]",
        lambda ctx, folder, **kw: method(ctx.humanoid, **kw),
        lambda ctx: {"q": ctx.standing, "base_pose": ctx.humanoid.base_pose, **extra},
        {"q": humanoid_posture, "base_pose": base_pose},
    )


def project_posture_call(ctx: Context, folder: Path, robot: Any, **kw: Any) -> object:
    return ks.project_posture(robot, **kw)


def run_cli(
    ctx: Context, folder: Path, argv: list[str], scenario: bytes | None = None, urdf: bytes | None = None
) -> int:
    if scenario is not None:
        write(folder, "scenario.yaml", scenario)
    if urdf is not None:
        write(folder, "robot.urdf", urdf)
    return cli_main(argv)


CLI_WORDS = [
    "robots",
    "show",
    "run",
    "check",
    "--out",
    "--jobs",
    "-j",
    "--update",
    "--quiet",
    "--help",
    "--version",
    "talos",
    "no_such_robot",
    "scenario.yaml",
    "robot.urdf",
    "missing.yaml",
    ".",
    "",
    "-",
    "0",
    "-1",
    "x" * 300,
    "nan",
    "out",
    "scenarios",
]


ENTRIES: list[Entry] = [
    # ---------------------------------------------------------------------------------- registry
    Entry("list_robots", lambda ctx, folder: ks.list_robots(), lambda ctx: {}, {}),
    Entry(
        "load_robot",
        lambda ctx, folder, name_or_path, **kw: ks.load_robot(name_or_path, **kw),
        lambda ctx: {"name_or_path": "isac_arm"},
        {
            "name_or_path": lambda ctx: st.one_of(
                generic_garbage(), st.sampled_from(["", " ", ".", "/", "..", "a.urdf", "\x00"])
            ),
            "floating_base": garbage,
            "srdf": garbage,
        },
    ),
    Entry(
        "load_robot[corrupt URDF]",
        lambda ctx, folder, urdf, floating_base: ks.load_robot(
            write(folder, "robot.urdf", urdf), floating_base=floating_base
        ),
        lambda ctx: {"urdf": URDF_TEMPLATE.format(**URDF_FIELDS).encode(), "floating_base": False},
        {"urdf": urdf_garbage, "floating_base": lambda ctx: st.booleans()},
        inputs=frozenset({"robot.urdf"}),
    ),
    # ------------------------------------------------------------------------------ Robot methods
    Entry(
        "Robot.joint_index",
        lambda ctx, folder, name: ctx.arm.joint_index(name),
        lambda ctx: {"name": "right_elbow"},
        {"name": frame_names},
    ),
    Entry(
        "Robot.posture",
        lambda ctx, folder, name: ctx.arm.posture(name),
        lambda ctx: {"name": "rest"},
        {"name": frame_names},
    ),
    Entry(
        "Robot.frame_id",
        lambda ctx, folder, frame: ctx.arm.frame_id(frame),
        lambda ctx: {"frame": "right_hand"},
        {"frame": frame_names},
    ),
    arm_entry("check_posture", ks.Robot.check_posture),
    arm_entry("within_limits", ks.Robot.within_limits, {"tolerance": 0.0}, {"tolerance": garbage}),
    arm_entry("to_configuration", ks.Robot.to_configuration, {"base_pose": None}, {"base_pose": garbage}),
    arm_entry("update_kinematics", ks.Robot.update_kinematics),
    arm_entry("frame_placement", ks.Robot.frame_placement, {"frame": "right_hand"}, {"frame": frame_names}),
    arm_entry("frame_position", ks.Robot.frame_position, {"frame": "right_hand"}, {"frame": frame_names}),
    arm_entry(
        "frame_jacobian",
        ks.Robot.frame_jacobian,
        {"frame": "right_hand", "include_base": False},
        {"frame": frame_names, "include_base": garbage, "reference": garbage},
    ),
    arm_entry("center_of_mass", ks.Robot.center_of_mass),
    arm_entry(
        "collision_distances",
        ks.Robot.collision_distances,
        {"max_distance": 0.05, "known_bounds": None},
        {
            "max_distance": garbage,
            "known_bounds": lambda ctx: bad_array((len(ctx.arm.collision_pairs),)),
            "reference": garbage,
        },
    ),
    arm_entry("skin_world", ks.Robot.skin_world),
    Entry(
        "Robot.pair_margins",
        lambda ctx, folder, margin: ctx.arm.pair_margins(margin),
        lambda ctx: {"margin": 0.01},
        {"margin": garbage},
    ),
    humanoid_entry("to_configuration", ks.Robot.to_configuration),
    humanoid_entry("collision_distances", ks.Robot.collision_distances),
    humanoid_entry("center_of_mass", ks.Robot.center_of_mass),
    humanoid_entry("frame_position", ks.Robot.frame_position, {"frame": "left_sole_link"}),
    # ----------------------------------------------------------------------------------- solvers
    Entry(
        "project_posture",
        project_posture_call,
        lambda ctx: {"robot": ctx.arm, "q_desired": ctx.reach, "margin": 0.01, "backend": "daqp"},
        {
            "robot": robot_garbage,
            "q_desired": arm_posture,
            "margin": garbage,
            "fixed_frames": frame_names,
            "balance": garbage,
            "start": arm_posture,
            "weights": arm_posture,
            "base_pose": garbage,
            "backend": kind_garbage,
            "max_iterations": count_garbage,
            "balance_margin": garbage,
        },
    ),
    Entry(
        "project_posture[talos feet balance]",
        project_posture_call,
        lambda ctx: {
            "robot": ctx.humanoid,
            "q_desired": ctx.standing,
            "fixed_frames": "feet",
            "balance": True,
            "backend": "daqp",
        },
        {
            "q_desired": humanoid_posture,
            "fixed_frames": frame_names,
            "start": humanoid_posture,
            "base_pose": base_pose,
            "balance_margin": garbage,
            "margin": garbage,
        },
    ),
    Entry(
        "project_postures",
        lambda ctx, folder, robot, postures, **kw: ks.project_postures(robot, postures, **kw),
        lambda ctx: {"robot": ctx.arm, "postures": np.stack([ctx.rest, ctx.reach]), "backend": "daqp"},
        {
            "robot": robot_garbage,
            "postures": lambda ctx: bad_array((2, ctx.arm.nq), np.stack([ctx.rest, ctx.reach])),
            "margin": garbage,
            "backend": kind_garbage,
        },
    ),
    Entry(
        "apply_edit[talos feet balance]",
        lambda ctx, folder, robot, q, delta, **kw: ks.apply_edit(robot, q, delta, **kw),
        lambda ctx: {
            "robot": ctx.humanoid,
            "q": ctx.standing,
            "delta": np.eye(ctx.humanoid.nq)[ctx.humanoid.joint_index("arm_left_4_joint")] * -0.3,
            "fixed_frames": "feet",
            "balance": True,
            "backend": "daqp",
        },
        {
            "robot": robot_garbage,
            "q": humanoid_posture,
            "delta": humanoid_posture,
            "fixed_frames": frame_names,
            "balance": garbage,
            "balance_margin": garbage,
            "margin": garbage,
            "max_iterations": count_garbage,
        },
    ),
    Entry(
        "project_trajectory",
        lambda ctx, folder, robot, traj, **kw: ks.project_trajectory(robot, traj, **kw),
        lambda ctx: {"robot": ctx.arm, "traj": ctx.traj, "margin": 0.01},
        {
            "robot": robot_garbage,
            "traj": trajectory_garbage,
            "margin": garbage,
            "smoothness": garbage,
            "weights": arm_posture,
            "base_pose": garbage,
            "max_iterations": count_garbage,
        },
    ),
    Entry(
        "project_trajectory[talos]",
        lambda ctx, folder, robot, traj, **kw: ks.project_trajectory(robot, traj, **kw),
        lambda ctx: {"robot": ctx.humanoid, "traj": ctx.humanoid_traj},
        {"base_pose": base_pose, "margin": garbage},
    ),
    Entry(
        "time_parameterize",
        lambda ctx, folder, robot, motion, **kw: ks.time_parameterize(robot, motion, **kw),
        lambda ctx: {"robot": ctx.arm, "motion": ctx.traj, "rate_hz": 50.0},
        {
            "robot": robot_garbage,
            "motion": trajectory_garbage,
            "velocity_scale": rate_garbage,
            "acceleration_scale": rate_garbage,
            "torque": garbage,
            "effort_scale": rate_garbage,
            "rate_hz": rate_garbage,
            "mode": kind_garbage,
            "fallback": kind_garbage,
            "grid_points": count_garbage,
            "max_jerk": lambda ctx: st.one_of(rate_garbage(ctx), arm_posture(ctx)),
        },
    ),
    # -------------------------------------------------------------------------------- Trajectory
    Entry(
        "Trajectory",
        lambda ctx, folder, **kw: ks.Trajectory(**kw),
        lambda ctx: {
            "times": ctx.traj.times,
            "positions": ctx.traj.positions,
            "joint_names": ctx.arm.joint_names,
        },
        {
            "times": times_garbage,
            "positions": lambda ctx: bad_array(ctx.traj.positions.shape, ctx.traj.positions),
            "joint_names": lambda ctx: bad_names(ctx.arm.joint_names),
        },
    ),
    Entry(
        "Trajectory.sample",
        lambda ctx, folder, **kw: ctx.traj.sample(**kw),
        lambda ctx: {"rate_hz": 20.0, "kind": "cubic"},
        {"rate_hz": rate_garbage, "kind": kind_garbage},
    ),
    Entry(
        "Trajectory.resample",
        lambda ctx, folder, **kw: ctx.traj.resample(**kw),
        lambda ctx: {"times": np.linspace(0, 1, 5), "kind": "linear"},
        {"times": times_garbage, "kind": kind_garbage},
    ),
    Entry(
        "Trajectory.at",
        lambda ctx, folder, **kw: ctx.traj.at(**kw),
        lambda ctx: {"t": 0.5, "kind": "linear"},
        {
            "t": lambda ctx: st.one_of(generic_garbage(), bad_array((3,), np.array([0.1, 0.2, 0.3]))),
            "kind": kind_garbage,
        },
    ),
    Entry(
        "Trajectory.select",
        lambda ctx, folder, joint_names: ctx.traj.select(joint_names),
        lambda ctx: {"joint_names": ctx.arm.joint_names[:2]},
        {"joint_names": lambda ctx: bad_names(ctx.arm.joint_names)},
    ),
    Entry(
        "Trajectory.rms",
        lambda ctx, folder, other: ctx.traj.rms(other),
        lambda ctx: {"other": ctx.traj},
        {"other": trajectory_garbage},
    ),
    Entry(
        "Trajectory.save",
        lambda ctx, folder, path, **kw: ctx.traj.save(folder / path if isinstance(path, str) else path, **kw),
        lambda ctx: {"path": "out.csv", "format": None},
        {
            "path": lambda ctx: st.one_of(
                generic_garbage(), st.sampled_from(["out.txt", "out", "missing/out.csv", ".", "", "out.csv/"])
            ),
            "format": kind_garbage,
        },
    ),
    Entry(
        "Trajectory.load[corrupt]",
        lambda ctx, folder, data, format=None: ks.Trajectory.load(
            write(folder, f"in.{data[0]}", data[1]), format=format
        ),
        lambda ctx: {"data": ("csv", ctx.files["csv"])},
        {
            "data": lambda ctx: st.one_of(*(file_garbage(s, s)(ctx) for s in ("csv", "json", "npz"))),
            "format": kind_garbage,
        },
        inputs=frozenset({"in.csv", "in.json", "in.npz"}),
    ),
    # ---------------------------------------------------------------------------- KeyframeMotion
    Entry(
        "KeyframeMotion",
        lambda ctx, folder, **kw: ks.KeyframeMotion(**kw),
        lambda ctx: {
            "times": [0.0, 1.0],
            "postures": np.stack([ctx.rest, ctx.reach]),
            "joint_names": ctx.arm.joint_names,
            "interpolation": "cubic",
        },
        {
            "times": lambda ctx: bad_array((2,), np.array([0.0, 1.0])),
            "postures": lambda ctx: bad_array((2, ctx.arm.nq), np.stack([ctx.rest, ctx.reach])),
            "joint_names": lambda ctx: bad_names(ctx.arm.joint_names),
            "interpolation": kind_garbage,
        },
    ),
    Entry(
        "KeyframeMotion.sample",
        lambda ctx, folder, rate_hz: ctx.keyframes.sample(rate_hz),
        lambda ctx: {"rate_hz": 20.0},
        {"rate_hz": rate_garbage},
    ),
    Entry(
        "KeyframeMotion.at",
        lambda ctx, folder, t: ctx.keyframes.at(t),
        lambda ctx: {"t": 0.5},
        {"t": lambda ctx: st.one_of(generic_garbage(), bad_array((3,), np.array([0.1, 0.2, 0.3])))},
    ),
    Entry(
        "KeyframeMotion.from_trajectory",
        lambda ctx, folder, **kw: ks.KeyframeMotion.from_trajectory(**kw),
        lambda ctx: {"trajectory": ctx.traj, "interpolation": "linear"},
        {"trajectory": trajectory_garbage, "interpolation": kind_garbage},
    ),
    # ------------------------------------------------------------------------------------ Verb
    Entry(
        "Verb.fit",
        lambda ctx, folder, **kw: ks.Verb.fit(**kw),
        lambda ctx: {
            "examples": ctx.examples,
            "adverbs": ctx.adverbs,
            "robot": ctx.arm,
            "num_points": 40,
            "keytimes": [[0.0, e.duration] for e in ctx.examples],
        },
        {
            "examples": lambda ctx: st.one_of(
                generic_garbage(),
                st.sampled_from(
                    [[], ctx.examples[:1], ctx.examples[::-1] + ctx.examples[:1], [ctx.traj, "x", None]]
                ),
            ),
            "adverbs": lambda ctx: bad_array((3, 1), ctx.adverbs),
            "robot": robot_garbage,
            "mode": kind_garbage,
            "kernel": kind_garbage,
            "num_points": count_garbage,
            "width": garbage,
            "smoothing": garbage,
            "scale": lambda ctx: st.one_of(kind_garbage(ctx), bad_array((1,), np.ones(1))),
            "keytimes": garbage,
            "chain": lambda ctx: bad_names(["right_hand"]),
            "name": garbage,
        },
    ),
    Entry(
        "Verb.generate",
        lambda ctx, folder, **kw: ctx.verb.generate(**kw),
        lambda ctx: {"adverbs": [0.25], "rate_hz": 20.0, "project": False},
        {
            "adverbs": lambda ctx: st.one_of(
                bad_array((1,), np.array([0.25])), st.sampled_from([[1e9] * 3, [1e9], [-1e300]])
            ),
            "rate_hz": rate_garbage,
            "duration": rate_garbage,
            "project": garbage,
        },
    ),
    Entry(
        "Verb.generate_many",
        lambda ctx, folder, **kw: ctx.verb.generate_many(**kw),
        lambda ctx: {"adverbs": [[0.25], [0.75]], "rate_hz": 20.0, "project": False},
        {"adverbs": lambda ctx: bad_array((2, 1), np.array([[0.25], [0.75]])), "rate_hz": rate_garbage},
    ),
    Entry(
        "Verb.evaluate",
        lambda ctx, folder, adverbs: ctx.verb.evaluate(adverbs),
        lambda ctx: {"adverbs": [0.25]},
        {"adverbs": lambda ctx: bad_array((1,), np.array([0.25]))},
    ),
    Entry(
        "Verb.save",
        lambda ctx, folder, path: ctx.verb.save(folder / path if isinstance(path, str) else path),
        lambda ctx: {"path": "out.verb"},
        {
            "path": lambda ctx: st.one_of(
                generic_garbage(), st.sampled_from(["missing/out.verb", ".", "", "out.verb/"])
            )
        },
    ),
    Entry(
        "Verb.load[corrupt]",
        lambda ctx, folder, data, robot=None: ks.Verb.load(write(folder, "in.verb", data[1]), robot=robot),
        lambda ctx: {"data": ("verb", ctx.files["verb"])},
        {"data": file_garbage("verb", "verb"), "robot": robot_garbage},
        inputs=frozenset({"in.verb"}),
    ),
    # --------------------------------------------------------------------------- command line
    Entry(
        "cli.main[argv]",
        lambda ctx, folder, argv: run_cli(ctx, folder, argv),
        lambda ctx: {"argv": ["robots", "show", "isac_arm"]},
        {"argv": lambda ctx: st.lists(st.sampled_from(CLI_WORDS), max_size=5)},
        cli=True,
    ),
    Entry(
        "cli.main[robots show URDF]",
        lambda ctx, folder, urdf: run_cli(ctx, folder, ["robots", "show", "robot.urdf"], urdf=urdf),
        lambda ctx: {"urdf": URDF_TEMPLATE.format(**URDF_FIELDS).encode()},
        {"urdf": urdf_garbage},
        cli=True,
        inputs=frozenset({"robot.urdf"}),
    ),
    Entry(
        "cli.main[run scenario]",
        lambda ctx, folder, scenario, command: run_cli(
            ctx,
            folder,
            [command, "scenario.yaml", *(["--out", "out"] if command == "run" else [])],
            scenario=scenario,
        ),
        lambda ctx: {"scenario": SCENARIO.format(**SCENARIO_FIELDS).encode(), "command": "run"},
        {"scenario": scenario_garbage, "command": lambda ctx: st.sampled_from(["run", "check"])},
        cli=True,
        inputs=frozenset({"scenario.yaml"}),
    ),
]


# ------------------------------------------------------------------------------------------- the test
@contextmanager
def working_folder() -> Iterator[Path]:
    """A fresh empty folder, made the working folder for the block."""
    previous = os.getcwd()
    with tempfile.TemporaryDirectory() as folder:
        os.chdir(folder)
        try:
            yield Path(folder)
        finally:
            os.chdir(previous)


class CallTooSlowError(Exception):
    """A call ran past HARD_LIMIT_S (not a KinesynthError: the test fails)."""


def virtual_memory_size() -> int:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    raise OSError("no VmSize")


@contextmanager
def bounded_call() -> Iterator[None]:
    """Stop the call after HARD_LIMIT_S and cap its address space at MEMORY_HEADROOM above the present."""

    def too_slow(signum: int, frame: object) -> None:
        raise CallTooSlowError(f"still running after {HARD_LIMIT_S} s")

    previous_handler = signal.signal(signal.SIGALRM, too_slow)
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (virtual_memory_size() + MEMORY_HEADROOM, hard))
    signal.alarm(HARD_LIMIT_S)
    try:
        yield
    finally:
        signal.alarm(0)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
        signal.signal(signal.SIGALRM, previous_handler)


def files_in(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def check_cli_output(code: object, out: str, err: str) -> None:
    """The command line prints what it likes on success; on failure only one-line errors or usage."""
    assert isinstance(code, int) and code in (0, 1, 2), code
    assert "Traceback" not in out + err
    if code == 2 and err and not err.startswith("usage:"):
        lines = err.splitlines()
        assert all(line.startswith("kinesynth: error: ") for line in lines), err


def run_entry(entry: Entry, ctx: Context, arguments: dict[str, Any], capfd: pytest.CaptureFixture) -> None:
    capfd.readouterr()
    with working_folder() as folder, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        before = files_in(folder)
        try:
            with bounded_call():
                result = entry.call(ctx, folder, **arguments)
        except KinesynthError:
            failed = True
            result = None
        else:
            failed = entry.cli and result != 0
        out, err = capfd.readouterr()
        if failed:
            left = files_in(folder) - before - entry.inputs
            assert not left, f"files left behind: {left}"
    if entry.cli:
        check_cli_output(result, out, err)
    else:
        assert out == "" and err == "", f"printed: {out!r} {err!r}"
    foreign = [w for w in caught if not issubclass(w.category, KinesynthWarning)]
    assert not foreign, [f"{w.category.__name__}: {w.message}" for w in foreign]


@pytest.mark.parametrize("entry", ENTRIES, ids=[e.name for e in ENTRIES])
def test_valid_arguments_work(entry: Entry, context: Context, capfd: pytest.CaptureFixture) -> None:
    """The valid arguments of every entry succeed: a bad value, not the rest of the call, is what fails."""
    capfd.readouterr()
    with working_folder() as folder, warnings.catch_warnings():
        warnings.simplefilter("ignore", KinesynthWarning)
        result = entry.call(context, folder, **entry.valid(context))
    if entry.cli:
        assert result == 0
    capfd.readouterr()


CASES = [(entry, argument) for entry in ENTRIES for argument in sorted(entry.bad)]


@pytest.mark.parametrize(("entry", "argument"), CASES, ids=[f"{e.name}:{a}" for e, a in CASES])
@settings(
    max_examples=EXAMPLES,
    deadline=None,  # no timed assertion: HARD_LIMIT_S guards against a runaway call
    derandomize=True,
    database=None,
    phases=[Phase.explicit, Phase.generate],  # no shrinking: a failure is reported as first found, fast
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
    ],
)
@given(data=st.data())
def test_bad_arguments_fail_cleanly(
    entry: Entry, argument: str, context: Context, capfd: pytest.CaptureFixture, data: st.DataObject
) -> None:
    """One argument replaced by garbage: a KinesynthError or a result; no print, no file, no foreign warning."""
    value = data.draw(entry.bad[argument](context), label=argument)
    run_entry(entry, context, {**entry.valid(context), argument: value}, capfd)
