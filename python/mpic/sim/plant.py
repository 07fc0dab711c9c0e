"""The simulated arm: MuJoCo, built from the same URDF the controller uses, with what the controller
does not know — joint friction (Coulomb and viscous), rotor inertia, the true tool — plus a rigid work
surface, a wrist F/T sensor with noise and bias, and a pushing human."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from mpic._core import MpicError
from mpic.config import fmt


@dataclass
class ToolSpec:
    """A welding rod on the flange, along the tool frame's z axis; the TCP is its tip. The tool frame is the flange
    turned by `mount` (the flange's own axes on the URs, Panda and xArm, whose last joint turns about flange z; a
    quarter turn on arms whose flange frame has that axis along x, the Kinova and the Z1)."""

    length: float = 0.15  # flange to tip [m]
    radius: float = 0.006  # [m]
    mass: float = 0.6  # true mass [kg]
    com: tuple[float, float, float] = (0.0, 0.0, 0.05)  # true centre of mass, tool frame [m]
    inertia: tuple[float, float, float] | None = None  # about the COM, tool axes [kg m²]; None: a slender rod
    mount: tuple[float, float, float] | None = None  # tool frame in the flange frame, a rotation vector [rad]; None:
    # the arm's (mpic.robots)

    def rotation(self) -> np.ndarray:
        """The mount as a rotation matrix (tool axes in flange axes)."""
        w = np.asarray(self.mount if self.mount is not None else (0.0, 0.0, 0.0), dtype=float)
        R = np.zeros(9)
        quat = np.zeros(4)
        angle = float(np.linalg.norm(w))
        mujoco.mju_axisAngle2Quat(quat, w / angle if angle > 0 else np.array([0.0, 0.0, 1.0]), angle)
        mujoco.mju_quat2Mat(R, quat)
        return R.reshape(3, 3)

    def validate(self, where: str) -> None:
        for name in ("length", "radius", "mass"):
            _positive(f"{where}.{name}", getattr(self, name))
        if self.radius >= self.length:
            raise MpicError(f"{where}.radius = {fmt(self.radius)}: must be below {where}.length = {fmt(self.length)}")
        _finite(f"{where}.com", self.com)
        if self.mount is not None:
            _finite(f"{where}.mount", self.mount, 3)
        if self.inertia is not None:
            for i, x in enumerate(self.inertia):
                _positive(f"{where}.inertia[{i}]", x)


@dataclass
class SurfaceSpec:
    """A rigid plane z = height (base frame) under the tool."""

    enabled: bool = True
    height: float = 0.0  # [m], base frame
    friction: float = 0.2  # sliding friction coefficient [-]

    def validate(self, where: str) -> None:
        _finite(f"{where}.height", [self.height])
        _non_negative(f"{where}.friction", self.friction)


@dataclass
class ObstacleSpec:
    """A plate the tool can be driven into, its face at `offset` from the task origin with `normal` toward the tool:
    rigid (stiffness inf, stiff contact), or a person's hand, a plate of the hand's mass behind a spring and damper
    along the normal (ISO/TS 15066 models the hand's contact as one; the person's arm behind it is not moved)."""

    enabled: bool = False
    offset: tuple[float, float, float] = (0.05, 0.0, 0.0)  # face centre from the task origin, base axes [m]
    normal: tuple[float, float, float] = (-1.0, 0.0, 0.0)  # the face's outward normal [-]
    stiffness: float = 5000.0  # the spring behind the plate [N/m]; inf: a rigid plate
    damping: float = 20.0  # [N s/m]
    mass: float = 0.6  # the plate's (the hand's, ISO/TS 15066 Table A.3) [kg]
    size: float = 0.05  # half the face's side [m]

    def validate(self, where: str) -> None:
        _finite(f"{where}.offset", self.offset, 3)
        _finite(f"{where}.normal", self.normal, 3)
        if not np.linalg.norm(self.normal) > 0:
            raise MpicError(f"{where}.normal = {fmt(list(self.normal))}: must not be zero")
        if not (self.stiffness > 0 and not math.isnan(self.stiffness)):
            raise MpicError(f"{where}.stiffness = {fmt(self.stiffness)}: must be > 0 (inf: rigid) [N/m]")
        _non_negative(f"{where}.damping", self.damping)
        _positive(f"{where}.mass", self.mass)
        _positive(f"{where}.size", self.size)


@dataclass
class SensorSpec:
    """Wrist F/T sensor at the flange, sampled every physics step."""

    bias: tuple[float, ...] = (0.8, -0.5, 1.2, 0.03, -0.02, 0.01)  # [N, N m]
    force_noise: float = 0.1  # standard deviation [N]
    torque_noise: float = 0.005  # standard deviation [N m]

    def validate(self, where: str) -> None:
        _finite(f"{where}.bias", self.bias, 6)
        _non_negative(f"{where}.force_noise", self.force_noise)
        _non_negative(f"{where}.torque_noise", self.torque_noise)


@dataclass
class PlantSpec:
    timestep: float = 0.001  # physics step [s]
    # Per joint; None: the arm's own (mpic.robots.plant_defaults; the UR5's: 2, 2, 1.5, 0.5, 0.5, 0.5 / 1.5, 1.5, 1,
    # 0.3, 0.3, 0.3 / 0.15, 0.15, 0.08, 0.02, 0.02, 0.02), filled in when the scenario is loaded.
    viscous: tuple[float, ...] | None = None  # joint damping [N m s/rad]
    coulomb: tuple[float, ...] | None = None  # joint friction loss [N m]
    armature: tuple[float, ...] | None = None  # rotor inertia [kg m²]
    tool: ToolSpec = field(default_factory=ToolSpec)
    surface: SurfaceSpec = field(default_factory=SurfaceSpec)
    obstacle: ObstacleSpec = field(default_factory=ObstacleSpec)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    seed: int = 1

    def validate(self, where: str) -> None:
        _positive(f"{where}.timestep", self.timestep)
        for name in ("viscous", "coulomb", "armature"):
            values = getattr(self, name)
            if values is not None:
                _finite(f"{where}.{name}", values)
                for i, x in enumerate(values):
                    _non_negative(f"{where}.{name}[{i}]", x)

    @staticmethod
    def check_joints(where: str, values, n: int) -> None:
        """`values` has one entry per joint of an n-joint arm."""
        _finite(where, values, n)


def link_side_torque(model: mujoco.MjModel, data: mujoco.MjData, motor: np.ndarray) -> np.ndarray:
    """(nv,) what joint-torque sensors behind the gear read for the physics step just taken, the motors' torque
    `motor` (nv,) given: less what the joints' damping, dry friction and the rotors' inertia (armature) took [N m].
    The simulated arm's sensors (MujocoPlant.link_torque) and franky-sim's FR3 (mpic.franka.sim_server) both."""
    rows = slice(0, data.nefc)
    friction = np.zeros(model.nv)
    dry = data.efc_type[rows] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
    np.add.at(friction, data.efc_id[rows][dry], data.efc_force[rows][dry])
    return motor + data.qfrc_passive + friction - model.dof_armature * data.qacc


_THICKNESS = 0.01  # the obstacle plate's half thickness [m]
_STIFF_CONTACT = [0.002, 1.0]  # solref of the obstacle's contact: time constant 2 physics steps, critically damped


def _add_obstacle(robot_spec: mujoco.MjSpec, ob: ObstacleSpec, friction: float) -> None:
    """The plate of `ob` (its offset already in the base frame): welded to the world when rigid, else on a slide
    joint along its normal with the spring and damper."""
    n = np.asarray(ob.normal, dtype=float) / np.linalg.norm(ob.normal)
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, n)
    body = robot_spec.worldbody.add_body(name="mpic_obstacle", pos=list(np.asarray(ob.offset) - _THICKNESS * n),
                                         quat=list(quat))
    if math.isfinite(ob.stiffness):
        body.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, name="mpic_obstacle_slide", axis=[0, 0, 1],
                       stiffness=[ob.stiffness, 0, 0], damping=[ob.damping, 0, 0])
        body.explicitinertial = True
        body.mass = ob.mass
        body.inertia = [1e-3, 1e-3, 1e-3]
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[ob.size, ob.size, _THICKNESS], contype=1, conaffinity=1,
                  condim=3, rgba=[0.85, 0.6, 0.5, 1], friction=[friction, 0.005, 0.0001], solref=_STIFF_CONTACT,
                  mass=0.0)


def _finite(where: str, values, n: int | None = None) -> None:
    if n is not None and len(values) != n:
        raise MpicError(f"{where} = {fmt(list(values))}: must be a list of {n} numbers (one per joint)")
    if not all(math.isfinite(x) for x in values):
        raise MpicError(f"{where} = {fmt(list(values))}: must be finite")


def _positive(where: str, x: float) -> None:
    if not (math.isfinite(x) and x > 0.0):
        raise MpicError(f"{where} = {fmt(x)}: must be finite and > 0")


def _non_negative(where: str, x: float) -> None:
    if not (math.isfinite(x) and x >= 0.0):
        raise MpicError(f"{where} = {fmt(x)}: must be finite and >= 0")


def _resolve_package(path: str, package_dirs: list[Path]) -> str | None:
    if not path.startswith("package://"):
        return path
    rel = path[len("package://"):]
    for base in package_dirs:
        for candidate in (base / rel, base / rel.split("/", 1)[-1]):
            if candidate.is_file():
                return str(candidate)
    return None


def urdf_for_mujoco(urdf: Path, package_dirs: list[Path]) -> str:
    """URDF text MuJoCo loads: absolute mesh paths, only meshes it reads (STL/OBJ) kept, as collision
    geometry (MuJoCo takes no .dae); visuals, gazebo and transmission elements dropped."""
    text = Path(urdf).read_text()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<gazebo.*?</gazebo>", "", text, flags=re.S)
    text = re.sub(r"<transmission.*?</transmission>", "", text, flags=re.S)

    def collision(match: re.Match) -> str:
        block = match.group(0)
        mesh = re.search(r'filename="([^"]+)"', block)
        if mesh is None:
            return block
        path = _resolve_package(mesh.group(1), package_dirs)
        if path is None or not path.lower().endswith((".stl", ".obj")):
            return ""
        return block.replace(mesh.group(1), path)

    text = re.sub(r"<collision>.*?</collision>", collision, text, flags=re.S)
    return re.sub(r"(<robot[^>]*>)", r'\1<mujoco><compiler fusestatic="false" strippath="false" '
                  r'discardvisual="false" balanceinertia="true"/></mujoco>', text, count=1)


def _weld(spec: mujoco.MjSpec, joint, value: float) -> None:
    """Removes `joint` from `spec`, its child link fixed where the joint at `value` [rad or m] puts it."""
    body = joint.parent
    if value != 0.0:
        axis = np.asarray(joint.axis, dtype=float)
        axis /= np.linalg.norm(axis)
        quat = np.asarray(body.quat, dtype=float)
        if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
            shift = axis * value
            new_quat = quat
        else:
            turn = np.zeros(4)
            mujoco.mju_axisAngle2Quat(turn, axis, value)
            anchor = np.asarray(joint.pos, dtype=float)
            moved = np.zeros(3)
            mujoco.mju_rotVecQuat(moved, anchor, turn)
            shift = anchor - moved  # rotating about the joint's anchor, not the body's origin
            new_quat = np.zeros(4)
            mujoco.mju_mulQuat(new_quat, quat, turn)
        offset = np.zeros(3)
        mujoco.mju_rotVecQuat(offset, shift, quat)
        body.pos = np.asarray(body.pos, dtype=float) + offset
        body.quat = new_quat
    spec.delete(joint)


class MujocoPlant:
    """The arm, torque-actuated within its URDF effort limits; state and sensors through properties."""

    def __init__(self, urdf: Path, flange_frame: str, spec: PlantSpec, package_dirs: list[Path] | None = None,
                 joint_names: list[str] | None = None, locked: dict[str, float] | None = None):
        """`joint_names`: the joints the controller drives (its RobotModel.joint_names), in its order; None: every
        hinge. `locked`: the joints its model locks, with their positions; they are welded there (MuJoCo loses
        the joint, the link stays where the lock puts it)."""
        self.spec = spec
        dirs = [Path(p) for p in (package_dirs or [])]
        robot_spec = mujoco.MjSpec.from_string(urdf_for_mujoco(urdf, dirs + [Path(urdf).parent.parent.parent]))
        flange = robot_spec.body(flange_frame)
        if flange is None:
            raise MpicError(f"robot.tool_frame = {flange_frame!r}: not a body of the MuJoCo model of {urdf}")
        for geom in robot_spec.geoms:  # arm meshes: drawn, never in contact
            geom.contype, geom.conaffinity, geom.group = 0, 0, 1
        movable = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
        by_name = {j.name: j for j in robot_spec.joints if j.type in movable}
        if joint_names is None:
            joint_names = [j.name for j in robot_spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
        missing = [n for n in joint_names if n not in by_name]
        if missing:
            raise MpicError(f"robot.urdf = {urdf}: MuJoCo's model has no joint {', '.join(missing)}")
        welded = [name for name in by_name if name not in joint_names]
        for eq in list(robot_spec.equalities):  # a mimic joint's coupling goes with the joints it couples
            if eq.name1 in welded or eq.name2 in welded:
                robot_spec.delete(eq)
        for name in welded:
            _weld(robot_spec, by_name[name], (locked or {}).get(name, 0.0))
        joints = [by_name[n] for n in joint_names]
        n = len(joints)
        for key in ("viscous", "coulomb", "armature"):
            if getattr(spec, key) is None:
                raise MpicError(f"plant.{key} = None: must be set, one per joint (mpic.robots.plant_defaults)")
            PlantSpec.check_joints(f"plant.{key}", getattr(spec, key), n)
        for i, j in enumerate(joints):
            j.damping = [spec.viscous[i], 0.0, 0.0]  # linear viscous term only
            j.frictionloss, j.armature = spec.coulomb[i], spec.armature[i]
        tool = spec.tool
        body = flange.add_body(name="mpic_tool")
        mount = np.zeros(4)
        mujoco.mju_mat2Quat(mount, tool.rotation().reshape(-1))
        body.quat = mount
        body.explicitinertial = True
        body.mass = tool.mass
        body.ipos = list(tool.com)
        rod = tool.mass * tool.length**2 / 12.0
        body.inertia = list(tool.inertia) if tool.inertia is not None else [rod + 1e-6, rod + 1e-6, 1e-6]
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0.01, 0, 0, tool.length - tool.radius],
                      size=[tool.radius, 0, 0], contype=1, conaffinity=1, condim=3, rgba=[0.8, 0.5, 0.1, 1],
                      friction=[spec.surface.friction, 0.005, 0.0001], mass=0.0)
        sensor_axes = np.zeros(4)  # the F/T sensor keeps the flange's axes, as the controller takes them
        mujoco.mju_negQuat(sensor_axes, mount)
        body.add_site(name="mpic_ft", pos=[0, 0, 0], quat=sensor_axes)
        body.add_site(name="mpic_tcp", pos=[0, 0, tool.length])
        if spec.surface.enabled:
            robot_spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, name="mpic_surface",
                                          pos=[0.45, 0.0, spec.surface.height - 0.01], size=[0.4, 0.4, 0.01],
                                          contype=1, conaffinity=1, condim=3, rgba=[0.6, 0.6, 0.65, 1],
                                          friction=[spec.surface.friction, 0.005, 0.0001])
        if spec.obstacle.enabled:
            _add_obstacle(robot_spec, spec.obstacle, spec.surface.friction)
        robot_spec.worldbody.add_light(pos=[0.6, -0.6, 1.5], dir=[-0.3, 0.3, -1.0], diffuse=[0.8, 0.8, 0.8])
        robot_spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="mpic_ft")
        robot_spec.add_sensor(type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=mujoco.mjtObj.mjOBJ_SITE,
                              objname="mpic_ft")
        robot_spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMELINVEL, objtype=mujoco.mjtObj.mjOBJ_SITE,
                              objname="mpic_tcp")
        self.joint_names = [j.name for j in joints]
        self._effort = np.zeros(n)
        for j in joints:
            act = robot_spec.add_actuator(name=f"motor_{j.name}", target=j.name,
                                          trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_motor()
        robot_spec.option.timestep = spec.timestep
        robot_spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        self.model = robot_spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qpos_index = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
                               for n in self.joint_names])
        self.qvel_index = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
                               for n in self.joint_names])
        self.tool_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "mpic_tool")
        self.tool_geom = m.body_geomadr[self.tool_body]
        self.tcp_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "mpic_tcp")
        self.ft_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "mpic_ft")
        self._rng = np.random.default_rng(spec.seed)
        self._bias = np.asarray(spec.sensor.bias, dtype=float)
        self._noise = np.array([spec.sensor.force_noise] * 3 + [spec.sensor.torque_noise] * 3)
        self.human_force = np.zeros(3)
        self._contact = np.zeros(6)

    def set_effort_limit(self, limit: np.ndarray) -> None:
        self._effort = np.asarray(limit, dtype=float)
        self.model.actuator_ctrlrange[:] = np.stack([-self._effort, self._effort], axis=1)
        self.model.actuator_ctrllimited[:] = 1

    def reset(self, q: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos_index] = q
        mujoco.mj_forward(self.model, self.data)

    def hold(self) -> np.ndarray:
        """Holds the arm still where it is (as its brakes would): sets the torque that gives zero joint
        acceleration at zero velocity and returns it (n,) [N m]."""
        d = self.data
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(self.model, d)
        applied = np.zeros(self.model.nv)  # qfrc_inverse includes what the hand applies: leave that to the hand
        mujoco.mj_applyFT(self.model, d, d.xfrc_applied[self.tool_body, :3].copy(),
                          d.xfrc_applied[self.tool_body, 3:].copy(), d.xipos[self.tool_body].copy(), self.tool_body,
                          applied)
        tau = (d.qfrc_inverse - applied)[self.qvel_index]
        d.ctrl[:] = tau
        mujoco.mj_forward(self.model, d)
        return tau

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self.qpos_index]

    @property
    def qd(self) -> np.ndarray:
        return self.data.qvel[self.qvel_index]

    @property
    def qdd(self) -> np.ndarray:
        return self.data.qacc[self.qvel_index]

    def tcp(self) -> tuple[np.ndarray, np.ndarray]:
        """TCP position (3,) [m] and rotation (3, 3), base frame."""
        return self.data.site_xpos[self.tcp_site].copy(), self.data.site_xmat[self.tcp_site].reshape(3, 3).copy()

    def tcp_velocity(self) -> np.ndarray:
        return self.data.sensordata[6:9].copy()

    @property
    def sensor_bias(self) -> np.ndarray:
        return self._bias

    def sensor_noise(self, n: int) -> np.ndarray:
        """(n, 6) noise samples [N, N m], from the plant's generator."""
        return self._noise * self._rng.standard_normal((n, 6))

    def read_wrench(self, noise: np.ndarray | None = None) -> np.ndarray:
        """What the sensor reports: the wrench the tool exerts on it (its weight included), in sensor axes,
        plus bias and noise [N, N m]; `noise` (6,) is a sample from sensor_noise, else one is drawn."""
        if noise is None:
            noise = self._noise * self._rng.standard_normal(6)
        return self._bias - self.data.sensordata[0:6] + noise

    def apply_human(self, force: np.ndarray) -> None:
        """A person's hand on the tool tip: force (3,) [N], base frame, held until changed."""
        f = self.human_force = np.asarray(force, dtype=float)
        r = self.data.site_xpos[self.tcp_site] - self.data.xipos[self.tool_body]
        self.data.xfrc_applied[self.tool_body, :3] = f
        # r × f written out: np.cross costs more than the rest of a control cycle's bookkeeping
        self.data.xfrc_applied[self.tool_body, 3:] = (r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2],
                                                      r[0] * f[1] - r[1] * f[0])

    def contact_force(self) -> np.ndarray:
        """Force of the surface on the tool, base frame (3,) [N]."""
        total = np.zeros(3)
        f6 = self._contact
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            if c.geom1 != self.tool_geom and c.geom2 != self.tool_geom:
                continue
            mujoco.mj_contactForce(self.model, self.data, i, f6)
            f = c.frame.reshape(3, 3).T @ f6[:3]  # contact frame → world; acts on geom2 from geom1
            total += f if c.geom2 == self.tool_geom else -f
        return total

    def link_torque(self) -> np.ndarray:
        """(n,) what link-side joint-torque sensors (a Franka's, behind the gear) read at the last physics step [N m]
        (link_side_torque of the actuators' torque)."""
        return link_side_torque(self.model, self.data, self.data.qfrc_actuator)[self.qvel_index]

    def step(self, tau: np.ndarray, n: int = 1) -> None:
        self.data.ctrl[:] = tau
        mujoco.mj_step(self.model, self.data, n)
