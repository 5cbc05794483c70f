"""The built-in robots' catalogue: how to build each one, and what ``kinesynth robots`` lists about it.

Plain data (no Pinocchio), so that listing the robots loads no model; :mod:`kinesynth.robots.registry`
builds them.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class RobotSpec:
    """How to build one built-in robot."""

    name: str
    kind: str
    urdf: str
    srdf: str | None
    description: str
    floating_base: bool = False
    skin_count: int = 90
    standing: str | None = None
    acceleration_limit: dict[str, float] = field(default_factory=dict)
    velocity_limit: dict[str, float] = field(default_factory=dict)
    jerk_limit: dict[str, float] = field(default_factory=dict)
    in_project: bool = False
    feet: tuple[str, ...] = ()
    #: What ``kinesynth robots`` lists without loading the model (None for a URDF loaded by path): the
    #: number of actuated joints and of active collision pairs after filtering. A test loads every
    #: built-in robot and checks these against the model.
    dof: int | None = None
    active_pairs: int | None = None


# Panda acceleration limits: Franka Emika's published joint limits (rad/s^2).
PANDA_ACCELERATION = {
    f"panda_joint{i + 1}": a for i, a in enumerate([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
}
# Panda jerk limits: Franka Emika's published joint limits, 7,500 rad/s^3 for each arm joint (the
# fingers keep the default rule).
PANDA_JERK = {f"panda_joint{i + 1}": 7500.0 for i in range(7)}
# iCub's URDF carries a placeholder of 100 rad/s; its motors reach about 10 rad/s at the joints.
ICUB_VELOCITY = 10.0

BUILTINS: dict[str, RobotSpec] = {
    spec.name: spec
    for spec in [
        RobotSpec(
            "talos",
            "humanoid",
            "talos_data/robots/talos_reduced.urdf",
            "talos_data/srdf/talos.srdf",
            "PAL Robotics TALOS humanoid (example-robot-data, reduced)",
            True,
            90,
            "half_sitting",
            feet=("left_sole_link", "right_sole_link"),
            dof=32,
            active_pairs=869,
        ),
        RobotSpec(
            "g1",
            "humanoid",
            "g1_description/urdf/g1_29dof_rev_1_0.urdf",
            None,
            "Unitree G1 humanoid, 29 DOF (example-robot-data)",
            True,
            90,
            None,
            feet=("left_ankle_roll_link", "right_ankle_roll_link"),
            dof=29,
            active_pairs=579,
        ),
        RobotSpec(
            "romeo",
            "humanoid",
            "romeo_description/urdf/romeo_small.urdf",
            "romeo_description/srdf/romeo_small.srdf",
            "Aldebaran Romeo humanoid (example-robot-data, small)",
            True,
            90,
            "half_sitting",
            feet=("l_sole", "r_sole"),
            dof=31,
            active_pairs=167,
        ),
        RobotSpec(
            "icub",
            "humanoid",
            "icub_description/robots/icub_reduced.urdf",
            "icub_description/srdf/icub.srdf",
            "IIT iCub humanoid (example-robot-data, reduced)",
            True,
            90,
            "half_sitting",
            velocity_limit={"*": ICUB_VELOCITY},
            feet=("l_sole", "r_sole"),
            dof=29,
            active_pairs=329,
        ),
        RobotSpec(
            "ur5",
            "arm",
            "ur_description/urdf/ur5_robot.urdf",
            "ur_description/srdf/ur5.srdf",
            "Universal Robots UR5 arm (example-robot-data)",
            False,
            30,
            dof=6,
            active_pairs=16,
        ),
        RobotSpec(
            "panda",
            "arm",
            "panda_description/urdf/panda.urdf",
            "panda_description/srdf/panda.srdf",
            "Franka Emika Panda arm with gripper (example-robot-data)",
            False,
            30,
            acceleration_limit=PANDA_ACCELERATION,
            jerk_limit=PANDA_JERK,
            dof=9,
            active_pairs=44,
        ),
        RobotSpec(
            "isac_arm",
            "arm",
            "isac_arm.urdf",
            "isac_arm.srdf",
            "ISAC-style 6-DOF right arm on a fixed torso (kinesynth)",
            False,
            20,
            in_project=True,
            dof=6,
            active_pairs=10,
        ),
    ]
}


def list_robots() -> list[str]:
    """Names of the built-in robots."""
    return list(BUILTINS)
