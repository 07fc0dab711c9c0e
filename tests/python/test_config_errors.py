"""Every configuration error a user can type is caught before the run: one line naming the field as the
user wrote it (dotted, in the user's frame), exit code 2, no traceback. And no silent override: every
controller field set through --set reaches the constructed controller."""

import math

import mpic
import numpy as np
import pytest
from mpic.cli import app
from mpic.robots import example_robot_data_dir
from mpic.sim.runner import build_controller_model
from mpic.sim.scenario import load_scenario
from typer.testing import CliRunner

SO100 = example_robot_data_dir() / "robots" / "so_arm_description" / "urdf" / "so100.urdf"
UR5_COPY = example_robot_data_dir() / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"  # a path, not a name


def _cli(tmp_path, *args):
    res = CliRunner().invoke(app, ["run", "rectangle_hri", "--quick", "--law", "mpic", "--out", str(tmp_path), *args])
    return res.exit_code, res.output


CASES = {
    # what the user typed -> what the message must say
    "bounds_lower_above_upper": (["--set", "bounds.position_lower=[0.05, -.inf, -.inf]"],
                                 "bounds.position_lower[0] = 0.05: must be <= bounds.position_upper[0] = 0.01"),
    "tool_mass_negative": (["--set", "plant.tool.mass=-1"], "plant.tool.mass = -1: must be finite and > 0"),
    "mass_factor_negative": (["--set", "model_error.tool_mass_factor=-2"],
                             "model_error.tool_mass_factor = -2: must be finite and >= 0"),
    "config_missing": (["--config", "/nonexistent/mine.yaml"], "--config = '/nonexistent/mine.yaml': no such file"),
    "robot_unsupported": (["--set", "robot.urdf=fanuc"], "robot.urdf = 'fanuc': neither a file nor a built-in arm"),
    "plant_step_does_not_divide": (["--set", "plant.timestep=0.005"],
                                   "plant.timestep = 0.005: must divide the control period controller.period = 0.002"),
    "duration_negative": (["--set", "task.duration=-3"], "task.duration = -3"),
    "horizon_zero": (["--set", "controller.mpic.Np=0"], "controller.mpic.Np = 0: must be in [1, 200]"),
    "horizon_fraction": (["--set", "controller.mpic.Np=1.5"], "controller.mpic.Np = 1.5: must be an integer"),
    "override_conflicts_with_bounds": (["--set", "controller.mpic.constraints.position_upper=[0.02, .inf, .inf]"],
                                       "controller.mpic.constraints.position_upper: also set by bounds.position_upper"),
    "override_conflicts_with_model_error": (["--set", "controller.wrench.tool_mass=1.0"],
                                            "controller.wrench.tool_mass: set in a scenario by model_error"),
    "law_in_controller": (["--set", "controller.cartesian_law=impedance"], "controller.cartesian_law: chosen per run"),
    "old_period_name": (["--set", "controller.mpic.impedance.Ts=0.002"],
                        "controller.mpic.impedance.Ts: unknown field; moved to period"),
    "five_dof_arm_with_a_jaw": (["--set", f"robot.urdf={SO100}", "--set", "robot.tool_frame=jaw"],
                                "has 5 joints that move tool_frame 'jaw'"),
    "own_urdf_without_seed": (["--set", f"robot.urdf={UR5_COPY}", "--set", "robot.tool_frame=tool0"],
                              "robot.q_seed = None: a URDF of your own"),
    "seed_of_wrong_length": (["--set", "robot.urdf=panda", "--set", "robot.q_seed=[0, 0, 0, 0, 0, 0]"],
                             "robot.q_seed = [0, 0, 0, 0, 0, 0]: must be a list of 7 numbers, one per joint of panda"),
    "adrc_gains_of_wrong_length": (["--set", "robot.urdf=panda", "--set", "controller.adrc.omega0=[90, 90, 90, 90, 90, "
                                    "90]"], "adrc.omega0 = 6 values: must have 1 (every joint) or 7"),
    "locked_joint_unknown": (["--set", "robot.locked_joints=[elbow]"], "locked_joints = 'elbow': must be a joint"),
    "halfspace_without_offset": (["--set", "bounds.halfspaces=[{n: [1, 0, 0]}]"],
                                 "bounds.halfspaces[0] = {'n': [1, 0, 0]}: must be a mapping with the keys n, d"),
    "set_without_value": (["--set", "controller.period"], "--set 'controller.period': must be dotted.key=value"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_cli_error_is_one_line_with_exit_code_2(tmp_path, case):
    args, message = CASES[case]
    code, text = _cli(tmp_path, *args)
    assert code == 2, text
    assert message in text, text
    assert "Traceback" not in text and len(text.strip().splitlines()) == 1, text
    assert not any(tmp_path.iterdir())  # nothing ran


def test_malformed_yaml_names_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: {duration: 3\nhuman: [\n")
    code, text = _cli(tmp_path / "out", "--config", str(bad))
    assert code == 2 and f"--config = '{bad}': malformed YAML at line" in text, text


def test_yaml_1_1_numbers_and_task_frame_halfspaces_are_accepted():
    s = load_scenario("rectangle_free", overrides=["controller.period=2e-3",
                                                    "bounds.halfspaces=[{n: [1, 1, 0], d: 0.01}]"])
    params = s.controller_parameters()
    assert params.period == 0.002
    (h,) = params.mpic.constraints.halfspaces  # moved into the base frame: d + n·origin
    assert h.d == pytest.approx(0.01 + 0.45)


def test_load_robot_without_tool_frame_says_what_is_missing():
    with pytest.raises(mpic.MpicError, match=r"robot = 'fanuc': not a built-in arm \(fr3, kinova, panda, ur10, ur3, "
                                             r"ur5, xarm7, z1\); a URDF path needs its tool_frame"):
        mpic.load_robot("fanuc")


# ---- zero silent overrides ----------------------------------------------------------------------------------

# Set by the scenario itself (an override is an error, tested above) or per run; a time budget needs the
# default backend (dual) or qpoases, and the test changes the backend: it is read back on its own below.
SCENARIO_OWNED = {"wrench.tool_mass", "wrench.tool_com", "wrench.bias", "cartesian_law", "mpic.solver.time_budget_us"}


def _changed(field, value):
    """A valid value different from `value` for one field."""
    kind, name = field["kind"], field["name"]
    if kind == "bool":
        return not value
    if kind == "enum":
        members = list(field["type"].__members__.values())
        return next(m for m in members if m != value).name
    if kind == "int":
        return {"norm_facets": 26}.get(name, value - 1 if value > 1 else value + 1)
    if kind == "list":
        return [{"n": [1.0, 0.0, 0.0], "d": 1.0}]
    if kind == "matrix":
        return (0.9 * np.asarray(value)).tolist()
    if kind == "vector":
        v = np.asarray(value, dtype=float)
        if v.size == 0:
            return [100.0] * 6
        return np.where(np.isfinite(v), 0.9 * v, np.sign(v) * 1.0).tolist()
    if name == "period":
        return 0.004
    if name in ("position_floor", "velocity_floor"):  # each at most its cap (0.9 × 2 mm, 0.9 × 10 mm/s)
        return {"position_floor": 1e-3, "velocity_floor": 5e-3}[name]
    return 0.9 * value if math.isfinite(value) and value != 0 else 0.5


def _leaves(cls, prefix=""):
    for f in cls.FIELDS:
        path = f"{prefix}{f['name']}"
        if f["kind"] == "struct":
            yield from _leaves(f["type"], path + ".")
        else:
            yield path, f


def test_every_controller_field_set_through_set_reaches_the_controller():
    defaults = mpic.ControllerParameters()
    overrides, expected = [], {}
    for path, field in _leaves(mpic.ControllerParameters):
        if path in SCENARIO_OWNED:
            continue
        obj = defaults
        for part in path.split("."):
            obj = getattr(obj, part)
        value = _changed(field, obj)
        overrides.append(f"controller.{path}={value}")
        expected[path] = value
    assert len(expected) >= 60  # every leaf field of ControllerParameters but the five above
    scenario = load_scenario("rectangle_free", overrides=overrides)
    params = scenario.controller_parameters()
    controller = mpic.Controller(build_controller_model(scenario, params), params)
    got = mpic.controller_parameters_to_dict(controller.parameters)
    for path, value in expected.items():
        node = got
        for part in path.split("."):
            node = node[part]
        if isinstance(value, float | list) and not (path.endswith("halfspaces")):
            np.testing.assert_allclose(node, value, err_msg=path)
        else:
            assert node == value, path
    budget = load_scenario("rectangle_free", overrides=["controller.mpic.solver.time_budget_us=400"])
    params = budget.controller_parameters()
    controller = mpic.Controller(build_controller_model(budget, params), params)
    assert controller.parameters.mpic.solver.time_budget_us == 400.0


def test_summary_counts_task_frame_halfspaces():
    # A slanted plane in the task frame: IC crosses it, the summary says so; the MPIC holds it.
    from mpic.sim.runner import run

    s = load_scenario("rectangle_free", overrides=["task.duration=6.0", "bounds.halfspaces=[{n: [1, 1, 0], d: -0.07}]"])
    ic, mp = run(s, "impedance").summary, run(s, "mpic").summary
    assert ic["max_commanded_bound_excess_m"] > 5e-3
    assert mp["max_commanded_bound_excess_m"] <= 1e-9
