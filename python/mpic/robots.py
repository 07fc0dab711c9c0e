"""Robot models shipped by the ``example-robot-data`` wheel."""

from __future__ import annotations

from pathlib import Path

from mpic._core import MpicError, RobotModel

# name -> (URDF path inside example-robot-data's robots/ folder, default tool frame)
EXAMPLE_ROBOTS: dict[str, tuple[str, str]] = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
}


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
    return example_robot_data_dir() / "robots" / EXAMPLE_ROBOTS[name][0]


def load_robot(name_or_urdf: str = "ur5", tool_frame: str | None = None) -> RobotModel:
    """A RobotModel from an example-robot-data name (``"ur5"``) or a URDF path plus tool frame."""
    if name_or_urdf in EXAMPLE_ROBOTS:
        return RobotModel(str(example_robot_urdf(name_or_urdf)), tool_frame or EXAMPLE_ROBOTS[name_or_urdf][1])
    if tool_frame is None:
        known = ", ".join(sorted(EXAMPLE_ROBOTS))
        raise MpicError(f"robot = {name_or_urdf!r}: not a built-in arm ({known}); a URDF path needs its tool_frame")
    return RobotModel(str(name_or_urdf), tool_frame)
