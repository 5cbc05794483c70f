"""The public functions: ``time_parameterize`` and ``time_parameterize_detailed`` (the method is in
:mod:`kinesynth.solvers.timing`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinesynth.errors import InfeasibleError, InvalidInputError
from kinesynth.robots.model import Robot, check_robot
from kinesynth.solvers.jerk import acceleration_spread, box_smooth, box_window, finite_difference_jerk
from kinesynth.solvers.timing.jerk_limited import joint_jerk, solve_jerk_limited
from kinesynth.solvers.timing.laws import BlendLaw, Motion, Stretched
from kinesynth.solvers.timing.path import GRID_MAX_POINTS, make_grid
from kinesynth.solvers.timing.problem import TimingProblem, build_problem, jerk_limits, warn
from kinesynth.solvers.timing.refinement import REFINE_RTOL, Refined, limit_ratios, refine
from kinesynth.solvers.timing.verification import (
    LimitCheck,
    check_law,
    check_sample_count,
    check_stretched,
    kinematic_stretch,
    limit_check,
    measure,
    measure_law,
    require_within,
    torque_stretch,
    verify,
    verify_checked,
    where,
)
from kinesynth.trajectory import Trajectory

FloatArray = NDArray[np.float64]

FALLBACKS = (None, "scale")
#: Warn when removing TOPP-RA's between-grid-point excess needs a slowdown larger than this (the grid is
#: refined where it would).
REPAIR_WARNING = REFINE_RTOL
#: Mode "jerk_limited": warn when the slowdown that removes the excess between the NLP's constraint points
#: (the jerk jumps where the path's third derivative does, at waypoints crossed between them) is larger.
JERK_REPAIR_WARNING = 0.01
_SMOOTHING_ROUNDS = 6
_REPAIR_ROUNDS = 6


@dataclass(frozen=True)
class TimingResult:
    """What ``time_parameterize_detailed`` did.

    ``method``: ``"toppra"`` (time-optimal), ``"keep_timing"`` or ``"scale"`` (the uniform-slowdown
    fallback). ``velocity``/``acceleration``/``torque``: the worst verified ratios (``torque`` is None
    unless torque limits were on). ``jerk_before``/``jerk_after``: the largest |jerk| (finite differences
    of the output samples, any joint) before and after smoothing (``jerk_after`` is None without
    ``max_jerk``). ``stretch``: the uniform slowdown applied after the solve (removal of between-grid
    excess, torque re-verification after smoothing, rounding to whole periods). ``toppra_duration``: the
    duration TOPP-RA computed (None for the fallback). ``fallback_reason``: the error the fallback replaced.
    ``grid``: the final (refined) TOPP-RA grid; ``path_speed``: TOPP-RA's ṡ at its points, before the
    stretch (None for the fallback). ``path_positions``: the path parameter s of every output sample
    (None after jerk smoothing, which leaves the path). ``refinement_rounds``: grid refinement rounds.
    ``jerk``: the worst verified jerk ratio (mode ``"jerk_limited"``; None otherwise). ``inner_rows``: the
    collocation rows between grid points of the last TOPP-RA solve (:mod:`.collocation`; 0 for the fallback). For that mode
    ``toppra_duration``, ``grid`` and ``path_speed`` are those of the TOPP-RA warm start.
    """

    trajectory: Trajectory
    method: str
    duration: float
    grid_size: int
    velocity: LimitCheck
    acceleration: LimitCheck
    torque: LimitCheck | None
    jerk_before: float
    jerk_after: float | None
    smoothing_window: float | None
    smoothing_deviation: float | None
    stretch: float
    toppra_duration: float | None
    fallback_reason: str | None
    grid: FloatArray
    path_speed: FloatArray | None
    path_positions: FloatArray | None
    refinement_rounds: int
    jerk: LimitCheck | None = None
    inner_rows: int = 0

    @property
    def worst_ratio(self) -> float:
        """The largest verified ratio of any limit (<= 1 + VERIFY_RTOL)."""
        checks = [self.velocity, self.acceleration] + ([self.torque] if self.torque else [])
        return max(check.ratio for check in checks)


def _round_to_period(law: Any, factor: float, period: float, joints: int) -> Any:
    """``law`` stretched by at least ``factor`` so that its duration is a whole number of periods."""
    check_sample_count(law.duration * factor, period, joints)
    steps = max(1, math.ceil(law.duration * factor / period - 1e-9))
    return Stretched(law, steps * period / law.duration)


def _repair_warning(problem: TimingProblem, refined: Refined, needed: float) -> str:
    """The warning for a slowdown that grid refinement could not avoid, with advice that helps."""
    ratio = limit_ratios(problem, refined.checked)
    s = float(refined.checked.s[int(np.argmax(ratio))])
    advice = {
        "rounds": f"a finer starting grid would: pass grid_points={min(2 * refined.grid.size, GRID_MAX_POINTS)}",
        "size": f"the grid reached its cap of {GRID_MAX_POINTS} points; smooth or resample the path there",
        "solve": "TOPP-RA failed on the refined grid; smooth or resample the path there",
    }.get(refined.stopped, "")
    return (
        f"TOPP-RA's timing exceeds the limits between grid points (by a slowdown of up to {float(ratio.max()):.4g}×) at "
        f"s={s:.6g} ({where(problem, s)}) after {refined.rounds} rounds of grid refinement "
        f"({refined.grid.size} points); slowed down uniformly by {needed:.4g}"
        + (f"; {advice}" if advice else "")
    )


def _jerk_limited(problem: TimingProblem, start: float, grid: FloatArray, jerk: FloatArray) -> TimingResult:
    """Mode ``"jerk_limited"``: TOPP-RA (refined) as the warm start, the casadi NLP, verification of v, a
    and jerk at the check points, rounding to whole output periods (a uniform slowdown, >= 1)."""
    refined = refine(problem, grid)
    law: Any = solve_jerk_limited(problem, jerk, refined.law)
    factor, needed = 1.0, 1.0
    for _ in range(_REPAIR_ROUNDS):
        measured = measure_law(problem, law)
        q3 = joint_jerk(problem.path, law.base if isinstance(law, Stretched) else law, measured.times, factor)
        k = max(kinematic_stretch(problem, measured), float(np.max(np.abs(q3) / jerk)) ** (1.0 / 3.0))
        if factor > 1.0 and k <= 1.0 + 1e-9:
            break
        needed *= max(k, 1.0)
        law = _round_to_period(law, max(k, 1.0), problem.period, len(problem.names))
        factor = law.factor
    if needed > 1.0 + JERK_REPAIR_WARNING:
        warn(
            f"the jerk-limited timing exceeds the limits between its nodes; slowed down uniformly by {needed:.4g}"
        )
    velocity, acceleration, _ = verify(problem, measured, start)
    jerk_check = limit_check("jerk", q3, jerk, measured.times, problem.names, start)
    require_within([jerk_check])
    sample_times = np.arange(round(law.duration / problem.period) + 1) * problem.period
    at = np.minimum(np.searchsorted(measured.times, sample_times), measured.times.size - 1)
    positions, velocities, accelerations = measured.q[at], measured.qd[at], measured.qdd[at]
    positions[0], positions[-1] = problem.path.points[0], problem.path.points[-1]
    velocities[[0, -1]] = accelerations[[0, -1]] = 0.0  # exactly at rest (the NLP's end conditions)
    trajectory = Trajectory(start + sample_times, positions, problem.names, velocities, accelerations)
    return TimingResult(
        trajectory=trajectory,
        method="jerk_limited",
        duration=trajectory.duration,
        grid_size=int(refined.grid.size),
        velocity=velocity,
        acceleration=acceleration,
        torque=None,
        jerk_before=float(np.max(np.abs(finite_difference_jerk(problem.period, positions)))),
        jerk_after=None,
        smoothing_window=None,
        smoothing_deviation=None,
        stretch=float(factor),
        toppra_duration=refined.law.duration,
        fallback_reason=None,
        grid=refined.grid,
        path_speed=refined.law.sd,
        path_positions=measured.s[at],
        refinement_rounds=refined.rounds,
        jerk=jerk_check,
        inner_rows=refined.inner_rows,
    )


def time_parameterize_detailed(
    robot: Robot,
    motion: object,
    *,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    torque: bool = False,
    effort_scale: float = 1.0,
    rate_hz: float = 100.0,
    mode: str = "time_optimal",
    fallback: str | None = None,
    grid_points: int | None = None,
    max_jerk: float | ArrayLike | None = None,
) -> TimingResult:
    """Time ``motion`` along its path within the robot's limits; see the module docstring for the method.

    ``motion``: a Trajectory (its samples are the waypoints; its joints may be a subset of the robot's,
    in any order), a KeyframeMotion (its keyframes are the waypoints; its interpolation kind is not used:
    sample it first to follow its interpolated path) or an array (K, robot.nq). The output has the
    input's joints, starts at the input's start time (0 for an array), at rest, and is sampled every
    1 / ``rate_hz`` s up to its end, also at rest. ``torque``: also limit joint torques (RNEA,
    fixed-base robots only). ``mode``: ``"time_optimal"``, ``"keep_timing"`` or ``"jerk_limited"`` (the path
    followed exactly, time-optimal under velocity, acceleration and jerk limits: a casadi NLP solved with
    IPOPT, warm-started from TOPP-RA; :mod:`kinesynth.solvers.timing.jerk_limited`). ``fallback``: None
    (raise ``InfeasibleError`` when TOPP-RA fails) or ``"scale"``. ``grid_points``: starting TOPP-RA grid
    size (None: from the path's geometry). ``max_jerk`` (rad/s³; scalar or per joint): in
    ``"jerk_limited"`` mode the jerk limit (default ``robot.jerk_limit``), otherwise the bound of the
    smoothing pass (None: no pass).

    The trajectory carries its timing law's exact velocities and accelerations; at the first and last
    sample both are zero (at rest; TOPP-RA's acceleration jumps there from zero, the jerk-limited law's
    is continuous).
    """
    robot = check_robot(robot)
    problem, start = build_problem(
        robot, motion, velocity_scale, acceleration_scale, torque, effort_scale, rate_hz, mode
    )
    jerk_limit = jerk_limits(max_jerk, len(problem.names))
    if fallback not in FALLBACKS:
        raise InvalidInputError(f"fallback must be None or 'scale', got {fallback!r}")
    grid = make_grid(problem.path, grid_points)  # type: ignore[arg-type]
    period = problem.period
    if mode == "jerk_limited":
        if fallback is not None:
            raise InvalidInputError(
                "fallback='scale' does not apply to mode='jerk_limited'; pass fallback=None"
            )
        columns = [problem.robot.joint_names.index(name) for name in problem.names]
        jerk = jerk_limit if jerk_limit is not None else np.asarray(problem.robot.jerk_limit)[columns]
        return _jerk_limited(problem, start, grid, jerk)

    reason = None
    toppra_duration: float | None = None
    refined: Refined | None = None
    try:
        refined = refine(problem, grid)
        law: Any = refined.law
        grid = refined.grid
        method = "keep_timing" if problem.demo is not None else "toppra"
        toppra_duration = law.duration
        minimum = 1.0
    except InfeasibleError as err:
        if fallback is None:
            raise
        reason = str(err)
        warn(f"TOPP-RA failed, slowing down uniformly instead (fallback='scale'): {err}")
        method = "scale"
        law = problem.demo if problem.demo is not None else BlendLaw(problem.path.length, problem.path.knots)
        minimum = 1.0 if problem.demo is not None else 0.0

    # Remove any excess between grid points by a uniform slowdown, rounded to whole periods; the output
    # samples move with it, so measure again until nothing exceeds (one or two rounds in practice).
    needed = 1.0
    checked = refined.checked if refined is not None else check_law(problem, law)
    samples = None
    for round_index in range(_REPAIR_ROUNDS):
        try:
            k = torque_stretch(problem, checked, checked.kinematic_stretch())
        except InfeasibleError as err:
            if reason is None:
                raise
            raise InfeasibleError(
                f"{reason}; and fallback='scale' cannot help: {err}", err.conflicts
            ) from err
        if round_index == 0:
            k = max(k, minimum)
        elif k <= 1.0 + 1e-9:
            break
        needed *= max(k, 1.0)
        slower = _round_to_period(law, k, period, len(problem.names))
        checked, samples = check_stretched(problem, checked, slower, slower.duration / law.duration)
        law = slower
    if refined is not None and needed > 1.0 + REPAIR_WARNING:
        warn(_repair_warning(problem, refined, needed))
    velocity, acceleration, torque_check = verify_checked(problem, checked, start)
    if samples is None:  # no round ran (rounding to whole periods always runs one)
        raise InvalidInputError("the timing law was never sampled: no repair round ran")
    # The output samples are among the check points: evaluated in full by the last stretch.
    sample_times = samples.times
    positions, velocities, accelerations = samples.q, samples.qd, samples.qdd
    path_positions: FloatArray | None = samples.s
    positions[0], positions[-1] = problem.path.points[0], problem.path.points[-1]
    # At rest before the start and after the end: the velocity is zero there, and so is the acceleration
    # on the outer side of its jump (TOPP-RA's bang-bang start and stop).
    velocities[[0, -1]] = 0.0
    accelerations[[0, -1]] = 0.0
    jerk_before = float(np.max(np.abs(finite_difference_jerk(period, positions))))

    jerk_after = window = deviation = None
    if jerk_limit is not None:
        for _ in range(_SMOOTHING_ROUNDS):
            m = measure_law(problem, law)
            periods = box_window(acceleration_spread(m.qdd), jerk_limit, period)
            smooth = box_smooth(Motion(problem.path, law), period, periods)
            steps = smooth.positions.shape[0] - 1
            sample_times = np.arange(steps + 1) * period
            centre, _, _ = law.evaluate(np.clip(sample_times - 0.5 * smooth.window, 0.0, law.duration))
            sm = measure(
                problem, sample_times, smooth.positions, smooth.velocities, smooth.accelerations, centre
            )
            # velocity and acceleration cannot grow by averaging; torques can
            k = torque_stretch(problem, sm, 1.0)
            if k <= 1.0 + 1e-9:
                break
            law = _round_to_period(law, k, period, len(problem.names))
        else:
            raise InfeasibleError(
                f"the jerk smoothing pass could not keep the torques within limits in {_SMOOTHING_ROUNDS} rounds",
                conflicts=("torque",),
            )
        velocity, acceleration, torque_check = verify(problem, sm, start)
        positions, velocities, accelerations = smooth.positions, smooth.velocities, smooth.accelerations
        path_positions = None
        window, deviation = smooth.window, smooth.deviation
        jerk_after = float(np.max(np.abs(finite_difference_jerk(period, positions))))

    trajectory = Trajectory(start + sample_times, positions, problem.names, velocities, accelerations)
    stretch = law.factor if isinstance(law, Stretched) else 1.0
    return TimingResult(
        trajectory=trajectory,
        method=method,
        duration=trajectory.duration,
        grid_size=int(grid.size),
        velocity=velocity,
        acceleration=acceleration,
        torque=torque_check,
        jerk_before=jerk_before,
        jerk_after=jerk_after,
        smoothing_window=window,
        smoothing_deviation=deviation,
        stretch=float(stretch),
        toppra_duration=toppra_duration,
        fallback_reason=reason,
        grid=grid,
        path_speed=None if refined is None else refined.law.sd,
        path_positions=path_positions,
        refinement_rounds=0 if refined is None else refined.rounds,
        inner_rows=0 if refined is None else refined.inner_rows,
    )


def time_parameterize(
    robot: Robot,
    motion: object,
    *,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    torque: bool = False,
    effort_scale: float = 1.0,
    rate_hz: float = 100.0,
    mode: str = "time_optimal",
    fallback: str | None = None,
    grid_points: int | None = None,
    max_jerk: float | ArrayLike | None = None,
) -> Trajectory:
    """The timed trajectory of :func:`time_parameterize_detailed` (same arguments)."""
    return time_parameterize_detailed(
        robot,
        motion,
        velocity_scale=velocity_scale,
        acceleration_scale=acceleration_scale,
        torque=torque,
        effort_scale=effort_scale,
        rate_hz=rate_hz,
        mode=mode,
        fallback=fallback,
        grid_points=grid_points,
        max_jerk=max_jerk,
    ).trajectory
