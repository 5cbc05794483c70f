"""Row families: the constraints every feasibility QP stacks (DESIGN.md, "Feasibility by QP").

Each function returns a :class:`~kinesynth.solvers.qp.RowBlock` (or, for the smoothness, a cost term)
in a step ``dv`` of the QP's variables, linearised at one configuration:

- joint limits        lower ≤ q + dq ≤ upper, |dq| ≤ radius;
- collision distance  d + nᵀ(J_p2 − J_p1) dq ≥ margin (soft), for the pairs within the activation distance;
- fixed frames        Jlog6(M_f*⁻¹ M_f) J_f dq = −log(M_f*⁻¹ M_f);
- balance             A_s J_com,xy dq ≤ b_s − A_s c_xy (soft), the support polygon's edges;
- step bounds         |x_{t+1} − x_t| ≤ bound between samples of a trajectory;
- smoothness cost     ½ λ ‖Δ²(x − x^in)‖² over a trajectory's samples.
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import scipy.sparse as sp

from kinesynth.robots.collision import CollisionDistances
from kinesynth.robots.model import Robot
from kinesynth.robots.support import SupportPolygon
from kinesynth.solvers.qp import RowBlock, frozen_pattern


# ------------------------------------------------------------------------------------ joint limits
def joint_limits(
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    names: Sequence[str],
    *,
    radius: float,
    width: int,
    first_column: int = 0,
    inset: float = 0.0,
    held: np.ndarray | None = None,
    sparse: bool = False,
) -> RowBlock:
    """lower ≤ q + dq ≤ upper and |dq| ≤ ``radius`` for the variables ``first_column``, ... of a step of
    ``width`` variables (``q``, ``lower``, ``upper`` flat, one entry a variable).

    The limits are imposed ``inset`` inside (so that the solver's tolerance never crosses them), except
    that a joint already at or beyond a limit may stay where it is; ``held`` entries do not move.
    """
    k = len(q)
    low = np.maximum(np.minimum(lower + inset - q, np.maximum(lower - q, 0.0)), -radius)
    up = np.minimum(np.maximum(upper - inset - q, np.minimum(upper - q, 0.0)), radius)
    if held is not None:
        low[held], up[held] = 0.0, 0.0
    up = np.maximum(up, low)
    if sparse:
        A = sp.eye(k, width, k=first_column, format="csr")
        return RowBlock(A, low, up, names)
    A, pattern = selection_rows(k, width, first_column)
    return RowBlock(A, low, up, names, pattern=pattern)


@functools.lru_cache(maxsize=64)
def selection_rows(k: int, width: int, first_column: int) -> tuple[np.ndarray, np.ndarray]:
    """The rows [0 I 0] that pick variables ``first_column``, ... of ``width``, and their pattern
    (made once per layout, read-only: every block of that layout shares them)."""
    A = np.zeros((k, width))
    A[np.arange(k), first_column + np.arange(k)] = 1.0
    A.flags.writeable = False
    return A, frozen_pattern(A != 0)


# ------------------------------------------------------------------------------ collision distance
@dataclass(frozen=True)
class ChainKinematics:
    """Per robot: the joint each collision geometry hangs on, and which velocity columns move each joint."""

    geometry_joint: np.ndarray
    support: np.ndarray  # (njoints, nv), 1.0 where the velocity column is a joint on the path to the root
    #: Velocity columns that move every collision geometry alike (a floating base): no distance changes.
    common: np.ndarray
    #: :class:`ColumnTables` by the QP's velocity columns (bytes of the index array).
    tables: dict[bytes, ColumnTables] = field(default_factory=dict, compare=False, repr=False)

    def columns(self, columns: np.ndarray) -> ColumnTables:
        """The tables of a QP over the velocity ``columns`` (made once per set of columns)."""
        key = columns.tobytes()
        found = self.tables.get(key)
        if found is None:
            support = self.support[:, columns]
            row_pattern = ~self.common[columns]
            support.flags.writeable = row_pattern.flags.writeable = False
            found = self.tables[key] = ColumnTables(support, row_pattern, {})
        return found


@dataclass(frozen=True)
class ColumnTables:
    """For one set of QP columns: ``support`` restricted to them, and where a collision row may be
    nonzero (``row_pattern``; its (rows, columns) broadcasts by row count in ``patterns``)."""

    support: np.ndarray
    row_pattern: np.ndarray
    patterns: dict[int, np.ndarray]

    def pattern(self, rows: int) -> np.ndarray:
        if rows not in self.patterns:
            view = np.broadcast_to(self.row_pattern, (rows, len(self.row_pattern)))
            self.patterns[rows] = frozen_pattern(view)
        return self.patterns[rows]


#: Row names "collision:link_a|link_b" of every pair, by the robot's pair-name tuple (kept alive here).
_PAIR_ROW_NAMES: dict[int, tuple[tuple[tuple[str, str], ...], tuple[str, ...]]] = {}


def pair_row_names(pair_names: tuple[tuple[str, str], ...]) -> tuple[str, ...]:
    """ "collision:a|b" for each pair of ``pair_names`` (made once per pair-name tuple)."""
    found = _PAIR_ROW_NAMES.get(id(pair_names))
    if found is None or found[0] is not pair_names:
        if len(_PAIR_ROW_NAMES) >= 64:
            _PAIR_ROW_NAMES.clear()
        found = (pair_names, tuple(f"collision:{'|'.join(pair)}" for pair in pair_names))
        _PAIR_ROW_NAMES[id(pair_names)] = found
    return found[1]


_CHAINS: weakref.WeakKeyDictionary[Robot, ChainKinematics] = weakref.WeakKeyDictionary()


def chain_kinematics(robot: Robot) -> ChainKinematics:
    """The robot's :class:`ChainKinematics` (computed once per robot)."""
    if robot not in _CHAINS:
        model = robot.model
        support = np.zeros((model.njoints, model.nv))
        for joint in range(1, model.njoints):
            for ancestor in model.supports[joint]:
                if ancestor > 0:
                    start = model.joints[ancestor].idx_v
                    support[joint, start : start + model.joints[ancestor].nv] = 1.0
        geometry_joint = np.array([g.parentJoint for g in robot.collision_model.geometryObjects], dtype=int)
        common = (
            support[geometry_joint].min(axis=0) > 0 if len(geometry_joint) else np.zeros(model.nv, dtype=bool)
        )
        _CHAINS[robot] = ChainKinematics(geometry_joint, support, common)
    return _CHAINS[robot]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of two (K, 3) arrays."""
    return np.column_stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ]
    )


def distance_jacobian(
    robot: Robot,
    configuration: np.ndarray,
    distances: CollisionDistances,
    pairs: np.ndarray,
    columns: np.ndarray,
) -> np.ndarray:
    """Rows nᵀ(J_p2 − J_p1) (K, len(columns)): the rate of change of each pair's distance.

    With the world-frame joint Jacobians [v_O; ω] (velocity of the point at the world origin), a point
    p of a body moves at v_O + ω × p, so nᵀJ_p = nᵀJ_v + (p × n)ᵀJ_ω over the joints that carry the body.
    """
    pin.computeJointJacobians(robot.model, robot.data, configuration)
    robot.invalidate_kinematics()
    jacobian = robot.data.J[:, columns]
    kinematics = chain_kinematics(robot)
    joints = kinematics.geometry_joint[distances.pairs[pairs]]
    support = kinematics.columns(columns).support
    point1, point2, normal = distances.witnesses(pairs)
    linear = normal @ jacobian[:3]
    rows = (linear + cross(point2, normal) @ jacobian[3:]) * support[joints[:, 1]]
    rows -= (linear + cross(point1, normal) @ jacobian[3:]) * support[joints[:, 0]]
    return rows


def collision_distance(
    robot: Robot,
    configuration: np.ndarray,
    distances: CollisionDistances,
    pair_margins: np.ndarray,
    columns: np.ndarray,
    *,
    activation: float,
    radius: float,
    buffer: float,
    max_push: float,
    slots: int = 0,
) -> RowBlock:
    """Soft rows d + nᵀ(J_p2 − J_p1) dq ≥ margin + ``buffer`` for the pairs closer than ``activation``.

    A pair is asked to gain at most ``max_push`` and at most what the trust region ``radius`` allows,
    so that a deep penetration is resolved over several steps. The block is padded with unused rows up
    to ``slots`` (so that its shape, and the solver workspace, change less often); its pattern leaves out
    the columns that move every body alike.
    """
    near = np.flatnonzero(distances.distance < activation)
    size = max(slots, len(near))
    A, lower = np.zeros((size, len(columns))), np.full(size, -np.inf)
    if len(near):
        rows = distance_jacobian(robot, configuration, distances, near, columns)
        reach = np.abs(rows).sum(axis=1) * radius
        A[: len(near)] = rows
        lower[: len(near)] = np.minimum(
            pair_margins[near] + buffer - distances.distance[near], np.minimum(max_push, reach)
        )
    pair_names = pair_row_names(distances.pair_names)
    names = tuple([pair_names[k] for k in near.tolist()] + ["unused"] * (size - len(near)))
    pattern = chain_kinematics(robot).columns(columns).pattern(size)
    return RowBlock(A, lower, np.inf, names, soft=True, pattern=pattern)


# ----------------------------------------------------------------------------------- fixed frames
def fixed_frames(
    robot: Robot,
    configuration: np.ndarray,
    frame_ids: Sequence[int],
    targets: Sequence[pin.SE3],
    errors: Sequence[np.ndarray],
    columns: np.ndarray,
) -> RowBlock:
    """Equality rows Jlog6(M_f*⁻¹ M_f) J_f dq = −log(M_f*⁻¹ M_f) (6 a frame): each frame back to its
    target placement M_f* to first order; ``errors`` are log(M_f*⁻¹ M_f) at ``configuration``."""
    if not len(frame_ids):
        return RowBlock(np.zeros((0, len(columns))), np.zeros(0), np.zeros(0), ())
    pin.computeJointJacobians(robot.model, robot.data, configuration)
    rows, names = [], []
    for f, target in zip(frame_ids, targets, strict=True):
        jacobian = pin.getFrameJacobian(robot.model, robot.data, f, pin.LOCAL)
        rows.append(pin.Jlog6(target.actInv(robot.data.oMf[f])) @ jacobian[:, columns])
        names += [f"fixed_frame:{robot.model.frames[f].name}"] * 6
    robot.invalidate_kinematics()
    target_steps = -np.concatenate(errors)
    return RowBlock(np.vstack(rows), target_steps, target_steps, names)


# ---------------------------------------------------------------------------------------- balance
def balance(
    robot: Robot, configuration: np.ndarray, support: SupportPolygon, com_xy: np.ndarray, columns: np.ndarray
) -> RowBlock:
    """Soft rows A_s J_com,xy dq ≤ b_s − A_s c_xy: the centre of mass stays over the support polygon's
    edges (A_s, b_s: its half-planes, already shrunk by the balance margin)."""
    jacobian = pin.jacobianCenterOfMass(robot.model, robot.data, configuration)[:2, columns]
    robot.invalidate_kinematics()
    names = [f"balance:edge{i}" for i in range(len(support.offsets))]
    return RowBlock(support.normals @ jacobian, -np.inf, support.slack(com_xy), names, soft=True)


# ----------------------------------------------------------------------- trajectories over samples
def difference_matrix(samples: int, order: int) -> sp.csc_matrix:
    """Finite differences over time (``order`` 1 or 2) of a (samples,) signal."""
    return (
        sp.diags([1.0, -1.0], [0, 1], shape=(samples - 1, samples))
        if order == 1
        else sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(samples - 2, samples))
    )


def sample_selection(extended: int, free: int, shift: int, joints: int) -> sp.csc_matrix:
    """(extended·joints, free·joints): places the free samples' variables among the ``extended`` samples
    (free sample i is extended sample i − ``shift``, with ``shift`` ≤ 0)."""
    return sp.kron(sp.eye(extended, free, k=shift), sp.identity(joints), format="csc")


def step_bounds(
    window: np.ndarray, bound: np.ndarray, selection: sp.csc_matrix, names: Sequence[str]
) -> RowBlock:
    """|x_{t+1} − x_t| ≤ ``bound`` between consecutive samples of ``window`` + ``selection`` · δ.

    ``window`` (E, n): the positions of the samples (the fixed ones at either end included); ``bound``
    (E − 1, n): the largest step allowed between each sample and the next.
    """
    E, n = window.shape
    first = sp.kron(difference_matrix(E, 1), sp.identity(n), format="csc")
    velocity = first @ window.ravel()
    flat = bound.ravel()
    return RowBlock((first @ selection).tocsr(), -flat - velocity, flat - velocity, names)


def smoothness_cost(
    offset: np.ndarray, selection: sp.csc_matrix, samples: int, joints: int, weight: float
) -> tuple[sp.csc_matrix, np.ndarray]:
    """The Hessian and gradient in δ of ½ ``weight`` ‖Δ²(o + S δ)‖²: second differences over the
    ``samples`` of the correction ``o + S δ`` (``offset`` o, flat over samples × ``joints``)."""
    if samples <= 2:
        return sp.csc_matrix((selection.shape[1], selection.shape[1])), np.zeros(selection.shape[1])
    second = sp.kron(difference_matrix(samples, 2), sp.identity(joints))
    smooth = weight * (selection.T @ second.T @ second)
    return (smooth @ selection).tocsc(), smooth @ offset
