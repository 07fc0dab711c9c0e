"""Arms other than the UR5: the reduced model (grippers locked) against Pinocchio's full model, continuous joints,
and a short closed-loop run per arm that holds the bound on the arm, not only on the command."""

import mpic
import numpy as np
import pinocchio as pin
import pytest
from mpic.robots import EXAMPLE_ROBOTS, example_robot_urdf, load_robot
from mpic.sim.runner import run
from mpic.sim.scenario import load_scenario


def _full_configuration(full: pin.Model, robot: mpic.RobotModel, q: np.ndarray) -> np.ndarray:
    """The full model's q: the arm's angles (cos/sin for continuous joints), the locked joints at their locks."""
    qf = pin.neutral(full)
    values = {**dict(zip(robot.joint_names, q, strict=True)),
              **dict(zip(robot.locked_joints, np.asarray(robot.locked_positions), strict=True))}
    for j in range(1, full.njoints):
        jm, x = full.joints[j], values[full.names[j]]
        if jm.nq == 2:
            qf[jm.idx_q:jm.idx_q + 2] = np.cos(x), np.sin(x)
        else:
            qf[jm.idx_q] = x
    return qf


@pytest.mark.parametrize("name", ["panda", "z1", "kinova", "xarm7"])
def test_reduced_model_matches_the_full_model_with_the_locks_in(name, rng):
    robot = load_robot(name)
    full = pin.buildModelFromUrdf(str(example_robot_urdf(name)))
    data = full.createData()
    arm_v = [full.joints[full.getJointId(n)].idx_v for n in robot.joint_names]
    frame = next(i for i, f in enumerate(full.frames) if f.name == EXAMPLE_ROBOTS[name].tool_frame
                 and f.type == pin.FrameType.BODY)
    lo, hi = np.asarray(robot.position_lower), np.asarray(robot.position_upper)
    for _ in range(5):
        finite = np.isfinite(lo) & np.isfinite(hi)
        span = np.where(finite, hi - lo, 0.0)
        q = np.where(finite, np.where(finite, lo, 0.0) + span * rng.uniform(0.1, 0.9, robot.dof),
                     rng.uniform(-3, 3, robot.dof))
        qf = _full_configuration(full, robot, q)
        pin.framesForwardKinematics(full, data, qf)
        p, R = robot.forward_kinematics(q)
        np.testing.assert_allclose(p, data.oMf[frame].translation, atol=1e-12)
        np.testing.assert_allclose(R, data.oMf[frame].rotation, atol=1e-12)
        M = pin.crba(full, data, qf)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(robot.mass_matrix(q), M[np.ix_(arm_v, arm_v)], atol=1e-10)
        g = pin.computeGeneralizedGravity(full, data, qf)
        np.testing.assert_allclose(robot.gravity(q), g[arm_v], atol=1e-10)


def test_arm_sizes_and_locks():
    sizes = {name: load_robot(name).dof for name in EXAMPLE_ROBOTS}
    assert sizes == {"ur3": 6, "ur5": 6, "ur10": 6, "panda": 7, "xarm7": 7, "kinova": 6, "z1": 6}
    assert list(load_robot("panda").locked_joints) == ["panda_finger_joint1", "panda_finger_joint2"]
    assert list(load_robot("z1").locked_joints) == ["jointGripper"]
    assert sum(load_robot("kinova").continuous_joints) == 3


@pytest.mark.parametrize("arm", [a for a in EXAMPLE_ROBOTS if a != "ur5"])
def test_each_arm_holds_the_bound_on_the_arm_and_tracks(arm):
    """The quick HRI run (a person pushing at the bound) and the quick free run on every built-in arm."""
    hri = run(load_scenario("rectangle_hri", quick=True, overrides=[f"robot.urdf={arm}"]), "mpic")
    assert hri.summary["max_commanded_bound_excess_m"] <= 1e-9
    assert hri.summary["max_tcp_bound_excess_m"] < 1e-3
    assert hri.log["tau"].shape[1] == load_robot(arm).dof
    free = run(load_scenario("rectangle_free", quick=True, overrides=[f"robot.urdf={arm}"]), "mpic").summary
    e = free["mean_abs_tracking_error_mm"]
    assert e["x"] <= 0.14 and e["y"] <= 0.34, e


def test_reproduce_for_another_arm(tmp_path):
    from mpic.report.reproduce import reproduce

    report = reproduce(tmp_path, quick=True, names=["rectangle_hri"], robot="panda")
    text = report.read_text()
    assert "`mpic reproduce --quick --robot panda`" in text and "Plant: MuJoCo (panda" in text
    assert "## Other arms" not in text  # that section belongs to the UR5's report
    # The update times come with what the machine's own interruptions were while it ran.
    assert "| control cycle | 2 ms | controller update p99" in text and "this machine, which was" in text
    assert "interrupted" in text
    log = np.load(tmp_path / "rectangle_hri" / "mpic" / "log.npz")
    assert log["q"].shape[1] == 7 and log["posture_error"].shape == log["t"].shape


def test_cli_reproduce_rejects_an_unknown_arm(tmp_path):
    from mpic.cli import app
    from typer.testing import CliRunner

    res = CliRunner().invoke(app, ["reproduce", "--quick", "--robot", "fanuc", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--robot = 'fanuc': must be a built-in arm" in res.output, res.output
    assert "Traceback" not in res.output


def test_report_section_on_the_other_arms(tmp_path):
    from mpic.report.arms import arms_section, plot_posture, posture_runs, run_arms

    results = run_arms(tmp_path, quick=True, arms=["ur5", "panda"])
    posture = plot_posture(posture_runs(tmp_path, quick=True), tmp_path / "figures" / "arms_posture.png")
    assert posture["end"] < 0.3 * posture["start"]  # converging (3 s here)
    assert posture["command_error_m"] < 1e-9  # on the command the posture never moves the TCP
    text = "\n".join(arms_section(results, posture))
    assert "| ur5 | 6 |" in text and "| panda | 7 (panda_finger_joint1, panda_finger_joint2) |" in text
    assert "Why the UR3" in text and (tmp_path / "figures" / "arms_posture.png").is_file()


def test_plant_welds_a_joint_locked_away_from_zero_where_the_model_locks_it():
    """The panda's elbow (limits -3.07 .. -0.07 rad) locked by name sits at -0.07 rad in the model and the plant."""
    from mpic.robots import example_robot_data_dir, plant_defaults
    from mpic.sim.plant import MujocoPlant, PlantSpec

    robot = load_robot("panda", locked_joints=["panda_joint4"])
    locked = dict(zip(robot.locked_joints, np.asarray(robot.locked_positions), strict=True))
    assert robot.dof == 6 and locked["panda_joint4"] == pytest.approx(-0.0698, abs=1e-4)
    spec = PlantSpec(**plant_defaults("panda", robot.effort_limit))
    spec.surface.enabled = False
    plant = MujocoPlant(example_robot_urdf("panda"), "panda_hand_tcp", spec, [example_robot_data_dir().parent],
                        list(robot.joint_names), locked)
    robot.set_tool_offset([0.0, 0.0, spec.tool.length])
    q = np.array([0.2, 0.3, -0.1, 0.1, 1.2, 0.4])
    plant.reset(q)
    p_plant, R_plant = plant.tcp()
    p, R = robot.forward_kinematics(q)
    np.testing.assert_allclose(p_plant, p, atol=1e-9)
    np.testing.assert_allclose(R_plant, R, atol=1e-9)
