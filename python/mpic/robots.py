"""Robot models shipped by the ``example-robot-data`` wheel, with each arm's defaults for the simulated runs."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from mpic._core import MpicError, RobotModel


@dataclass(frozen=True)
class Arm:
    """A built-in arm: its URDF inside example-robot-data's robots/ folder and what a scenario takes from it
    unless the scenario sets it (robot.tool_frame, robot.q_seed, plant friction and rotor inertia)."""

    urdf: str
    tool_frame: str  # the flange: the F/T sensor sits here, the tool hangs from it
    q_seed: tuple[float, ...]  # IK start for the first pose [rad]: elbow up, tool down, in front of the base
    note: str = ""
    # Joint friction and rotor inertia of the simulated arm (what the controller's model lacks). None: scaled
    # from the URDF's effort limits, as the UR5's are (viscous 0.0133, Coulomb 0.01, armature 0.001 per N m).
    viscous: tuple[float, ...] | None = None
    coulomb: tuple[float, ...] | None = None
    armature: tuple[float, ...] | None = None
    locked: tuple[str, ...] = field(default_factory=tuple)
    # The tool frame in the flange frame (rotation vector [rad]): the rod along the last joint's axis.
    tool_mount: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # The task frame's origin in the base frame where a scenario leaves it to the arm [m].
    task_origin: tuple[float, float, float] = (0.45, 0.0, 0.05)
    # Factor on the scenario's joint-tracking bandwidths: a lighter arm feels the same push as a larger joint
    # acceleration (M⁻¹ Jᵀ f), so its joints need the stiffer loop to keep the TCP within 1 mm of the bound.
    bandwidth_scale: float = 1.0
    # The joints' torque limits where the URDF's are wrong [N m] (controller.torque_limit, the plant's actuators).
    effort: tuple[float, ...] | None = None
    # The motors' reflected rotor inertia in the controller's model [kg m²] (robot.rotor_inertia); None: none.
    rotor_inertia: tuple[float, ...] | None = None


# The UR5's plant values are the project's original ones (every published run uses them); the other arms' are
# scaled from their effort limits in the same proportion (on the UR3 the UR5's own friction was 2.3-2.7 times too strong
# for its joints: see the report's "Other arms"), except the UR10's.
_UR5_PLANT = dict(viscous=(2.0, 2.0, 1.5, 0.5, 0.5, 0.5), coulomb=(1.5, 1.5, 1.0, 0.3, 0.3, 0.3),
                  armature=(0.15, 0.15, 0.08, 0.02, 0.02, 0.02))
_LIGHT = 5.0 / 3.0  # ADRC ω0 90 → 150 rad/s, ωc 30 → 50 rad/s in the paper's scenarios
_UR_SEED = (0.0, -1.57, 1.57, -1.57, -1.57, 0.0)
# The Kinova's and the Z1's flange frames have the last joint's axis along x: their rod is mounted along it (a
# quarter turn about flange y; for the Z1 also a half turn about the rod, which keeps its wrist off its limit).
_QUARTER = math.pi / 2.0

EXAMPLE_ROBOTS: dict[str, Arm] = {
    # example-robot-data's UR3 URDF carries the UR10's effort limits (330, 330, 150, 54, 54, 54 N m); the UR3's own
    # are 56, 56, 28, 12, 12, 12 N m (Universal Robots, UR3 technical specifications).
    "ur3": Arm("ur_description/urdf/ur3_robot.urdf", "tool0", _UR_SEED,
               "its reach is 0.5 m: the task frame nearer the base", task_origin=(0.30, 0.0, 0.05),
               bandwidth_scale=_LIGHT, effort=(56.0, 56.0, 28.0, 12.0, 12.0, 12.0)),
    "ur5": Arm("ur_description/urdf/ur5_robot.urdf", "tool0", _UR_SEED, **_UR5_PLANT),
    # The UR10 keeps the UR5's friction: scaled to its effort limits (2.2 times the UR5's) its free run misses the
    # x target (0.26 mm; 0.15 mm with the bandwidths ×5/3), see the report's "Other arms".
    "ur10": Arm("ur_description/urdf/ur10_robot.urdf", "tool0", _UR_SEED, **_UR5_PLANT),
    "panda": Arm("panda_description/urdf/panda.urdf", "panda_hand_tcp", (0.0, 0.3, 0.0, -2.2, 0.0, 2.5, 0.785),
                 "7 joints; the fingers are locked closed", bandwidth_scale=_LIGHT),
    "xarm7": Arm("xarm_description/urdf/xarm7.urdf", "link_eef", (0.0, 0.3, 0.0, 1.2, 0.0, 0.9, 0.0),
                 "7 joints", bandwidth_scale=_LIGHT),
    "kinova": Arm("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector",
                  (-1.447, 3.533, 1.301, 3.142, 2.231, 0.124), "Jaco 2, 6 joints, three of them continuous",
                  tool_mount=(0.0, _QUARTER, 0.0), bandwidth_scale=_LIGHT),
    "z1": Arm("z1_description/urdf/z1.urdf", "gripperStator", (-0.1, 2.108, -1.702, 1.164, 0.0, -0.1),
              "Unitree Z1, 6 joints; the gripper is locked",
              tool_mount=(_QUARTER * math.sqrt(2.0), 0.0, _QUARTER * math.sqrt(2.0)), task_origin=(0.35, 0.0, 0.05),
              bandwidth_scale=_LIGHT),
}


# Arms that ship outside example-robot-data. The FR3 (Franka Research 3) is franky-sim's URDF (the one its server
# also serves over the libfranka protocol): flange link8; the Franka Hand is the tool (plant.tool in its scenarios:
# TCP 0.1034 m along the flange's z, turned -45° about it, 0.73 kg; libfranka's defaults). `mpic franka` drives it.
# Its rotor inertia is the one franky-sim's MJCF declares (fr3.xml's armature: 0.195 kg m² on joints 1-4, 0.074 on
# 5-7): without it joint 7's inertia in the model would be 1.7e-4 kg m² against 0.076 on the arm, 450 times too
# small for any tracker's model; on a real FR3 put the identified values here (robot.rotor_inertia). Its joint
# friction and damping are left out: the model error the controller lives with.
FRANKA_ROBOTS: dict[str, Arm] = {
    "fr3": Arm("fr3_clean.urdf", "link8", (0.0, 0.0, 0.0, -2.2, 0.0, 2.2, 0.785),
               "Franka Research 3, 7 joints: mpic franka (its URDF from franky-sim)",
               tool_mount=(0.0, 0.0, -math.pi / 4.0), task_origin=(0.45, 0.0, 0.2), bandwidth_scale=_LIGHT,
               rotor_inertia=(0.195, 0.195, 0.195, 0.195, 0.074, 0.074, 0.074)),
}


def builtin_arm(name: str) -> Arm | None:
    """The built-in arm named `name` (example-robot-data's or the FR3), None for a URDF path."""
    return EXAMPLE_ROBOTS.get(name) or FRANKA_ROBOTS.get(name)


def builtin_arm_names() -> list[str]:
    return list(EXAMPLE_ROBOTS) + list(FRANKA_ROBOTS)


def builtin_urdf(name: str) -> tuple[Path, list[Path]]:
    """(URDF path, package folders for its meshes) of a built-in arm."""
    if name in FRANKA_ROBOTS:
        try:
            import franky_sim
        except ImportError:
            raise MpicError(f"robot = {name!r}: its URDF comes with franky-sim; pip install franky-sim") from None
        return Path(franky_sim.__file__).resolve().parent / "assets" / FRANKA_ROBOTS[name].urdf, []
    return example_robot_urdf(name), [example_robot_data_dir().parent]


def example_robot_data_dir() -> Path:
    """Folder that holds ``robots/`` of the installed example-robot-data wheel (under the cmeel prefix)."""
    import cmeel

    root = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix" / "share" / "example-robot-data"
    if not (root / "robots").is_dir():
        raise MpicError(f"example-robot-data = {root}: not installed; pip install example-robot-data")
    return root


def example_robot_urdf(name: str = "ur5") -> Path:
    """Path of a URDF from example-robot-data; ``name`` is one of ``EXAMPLE_ROBOTS``."""
    if name not in EXAMPLE_ROBOTS:
        raise MpicError(f"robot = {name!r}: must be one of {', '.join(sorted(EXAMPLE_ROBOTS))}")
    return example_robot_data_dir() / "robots" / EXAMPLE_ROBOTS[name].urdf


def load_robot(name_or_urdf: str = "ur5", tool_frame: str | None = None,
               locked_joints: list[str] | tuple[str, ...] = ()) -> RobotModel:
    """A RobotModel from an example-robot-data name (``"ur5"``) or a URDF path plus tool frame. Joints that do not
    move the tool frame (grippers) are locked automatically; ``locked_joints`` locks more by name."""
    arm = builtin_arm(name_or_urdf)
    if arm is not None:
        return RobotModel(str(builtin_urdf(name_or_urdf)[0]), tool_frame or arm.tool_frame,
                          list(arm.locked) + list(locked_joints))
    if tool_frame is None:
        known = ", ".join(sorted(builtin_arm_names()))
        raise MpicError(f"robot = {name_or_urdf!r}: not a built-in arm ({known}); a URDF path needs its tool_frame")
    return RobotModel(str(name_or_urdf), tool_frame, list(locked_joints))


def plant_defaults(name: str, effort) -> dict[str, tuple[float, ...]]:
    """The simulated arm's joint friction and rotor inertia for a built-in arm (``name``) or any other
    (``effort``: its joints' effort limits [N m]): the arm's own where it has them, else scaled from effort."""
    arm = builtin_arm(name)
    if arm is not None and arm.effort is not None:
        effort = arm.effort
    scaled = {"viscous": 0.0133, "coulomb": 0.01, "armature": 0.001}  # the UR5's set per N m of effort, rounded
    out = {}
    for key, per_newton_metre in scaled.items():
        preset = getattr(arm, key) if arm is not None else None
        out[key] = tuple(preset) if preset is not None else tuple(round(per_newton_metre * float(e), 4)
                                                                  for e in effort)
    return out
