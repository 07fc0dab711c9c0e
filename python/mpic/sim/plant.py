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
    """A welding rod on the flange, along the flange z axis; the TCP is its tip."""

    length: float = 0.15  # flange to tip [m]
    radius: float = 0.006  # [m]
    mass: float = 0.6  # true mass [kg]
    com: tuple[float, float, float] = (0.0, 0.0, 0.05)  # true centre of mass, flange frame [m]
    inertia: tuple[float, float, float] | None = None  # about the COM, flange axes [kg m²]; None: a slender rod

    def validate(self, where: str) -> None:
        for name in ("length", "radius", "mass"):
            _positive(f"{where}.{name}", getattr(self, name))
        if self.radius >= self.length:
            raise MpicError(f"{where}.radius = {fmt(self.radius)}: must be below {where}.length = {fmt(self.length)}")
        _finite(f"{where}.com", self.com)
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
    viscous: tuple[float, ...] = (2.0, 2.0, 1.5, 0.5, 0.5, 0.5)  # joint damping [N m s/rad]
    coulomb: tuple[float, ...] = (1.5, 1.5, 1.0, 0.3, 0.3, 0.3)  # joint friction loss [N m]
    armature: tuple[float, ...] = (0.15, 0.15, 0.08, 0.02, 0.02, 0.02)  # rotor inertia [kg m²]
    tool: ToolSpec = field(default_factory=ToolSpec)
    surface: SurfaceSpec = field(default_factory=SurfaceSpec)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    seed: int = 1

    def validate(self, where: str) -> None:
        _positive(f"{where}.timestep", self.timestep)
        for name in ("viscous", "coulomb", "armature"):
            values = getattr(self, name)
            _finite(f"{where}.{name}", values, 6)
            for i, x in enumerate(values):
                _non_negative(f"{where}.{name}[{i}]", x)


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


class MujocoPlant:
    """The arm, torque-actuated within its URDF effort limits; state and sensors through properties."""

    def __init__(self, urdf: Path, flange_frame: str, spec: PlantSpec, package_dirs: list[Path] | None = None):
        self.spec = spec
        dirs = [Path(p) for p in (package_dirs or [])]
        robot_spec = mujoco.MjSpec.from_string(urdf_for_mujoco(urdf, dirs + [Path(urdf).parent.parent.parent]))
        flange = robot_spec.body(flange_frame)
        if flange is None:
            raise MpicError(f"robot.tool_frame = {flange_frame!r}: not a body of the MuJoCo model of {urdf}")
        for geom in robot_spec.geoms:  # arm meshes: drawn, never in contact
            geom.contype, geom.conaffinity, geom.group = 0, 0, 1
        joints = [j for j in robot_spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
        if len(joints) != 6:
            raise MpicError(f"robot.urdf = {urdf}: MuJoCo sees {len(joints)} hinge joints, need 6")
        for i, j in enumerate(joints):
            j.damping = [spec.viscous[i], 0.0, 0.0]  # linear viscous term only
            j.frictionloss, j.armature = spec.coulomb[i], spec.armature[i]
        tool = spec.tool
        body = flange.add_body(name="mpic_tool")
        body.explicitinertial = True
        body.mass = tool.mass
        body.ipos = list(tool.com)
        rod = tool.mass * tool.length**2 / 12.0
        body.inertia = list(tool.inertia) if tool.inertia is not None else [rod + 1e-6, rod + 1e-6, 1e-6]
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0.01, 0, 0, tool.length - tool.radius],
                      size=[tool.radius, 0, 0], contype=1, conaffinity=1, condim=3, rgba=[0.8, 0.5, 0.1, 1],
                      friction=[spec.surface.friction, 0.005, 0.0001], mass=0.0)
        body.add_site(name="mpic_ft", pos=[0, 0, 0])
        body.add_site(name="mpic_tcp", pos=[0, 0, tool.length])
        if spec.surface.enabled:
            robot_spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, name="mpic_surface",
                                          pos=[0.45, 0.0, spec.surface.height - 0.01], size=[0.4, 0.4, 0.01],
                                          contype=1, conaffinity=1, condim=3, rgba=[0.6, 0.6, 0.65, 1],
                                          friction=[spec.surface.friction, 0.005, 0.0001])
        robot_spec.worldbody.add_light(pos=[0.6, -0.6, 1.5], dir=[-0.3, 0.3, -1.0], diffuse=[0.8, 0.8, 0.8])
        robot_spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="mpic_ft")
        robot_spec.add_sensor(type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=mujoco.mjtObj.mjOBJ_SITE,
                              objname="mpic_ft")
        robot_spec.add_sensor(type=mujoco.mjtSensor.mjSENS_FRAMELINVEL, objtype=mujoco.mjtObj.mjOBJ_SITE,
                              objname="mpic_tcp")
        self.joint_names = [j.name for j in joints]
        self._effort = np.zeros(6)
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
        acceleration at zero velocity and returns it (6,) [N m]."""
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

    def step(self, tau: np.ndarray, n: int = 1) -> None:
        self.data.ctrl[:] = tau
        mujoco.mj_step(self.model, self.data, n)
