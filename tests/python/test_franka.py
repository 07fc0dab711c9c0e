"""`mpic franka`: the FR3 through libfranka against franky-sim in a process of its own (the project's server: a table,
a person pushing from the server side, the ground truth there), the robot lost mid-run, refused connections and bad
input, and the loop's handling of a state that does not advance."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mpic._core import ControllerStatus, FaultReason
from mpic.franka.client import Setup, drive, load_franka_scenario
from rosbags.typesys import Stores, get_typestore

pytest.importorskip("pylibfranka")
pytest.importorskip("franky_sim")


def mpic(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "mpic", "franka", *args], capture_output=True, text=True,
                          timeout=180, **kwargs)


@pytest.fixture(scope="module")
def push_run(tmp_path_factory):
    """fr3_push on franky-sim: 4 s, a person pushing 20 N along +x into a bound 1 cm away, from the server."""
    out = tmp_path_factory.mktemp("franka")
    done = mpic("fr3_push", "--sim", "--mcap", "--out", str(out))
    assert done.returncode == 0, done.stderr
    folder = out / "fr3_push" / "franka"
    import json

    return {"summary": json.loads((folder / "summary.json").read_text()), "log": dict(np.load(folder / "log.npz")),
            "truth": dict(np.load(folder / "server_truth.npz")), "folder": folder, "stdout": done.stdout}


def test_the_bound_holds_on_the_command_and_on_the_servers_tcp(push_run):
    s = push_run["summary"]
    # Every tick of the 4 s a cycle, or a state lost on the way (the reference follows the robot's clock).
    assert s["cycles"] + s["franka"]["states_missed"] == 4001 and s["franka"]["error"] == ""
    assert s["max_commanded_bound_excess_m"] <= 1e-9
    # Measured on the arm: the TCP of franky-sim's MuJoCo model, from the server's own log.
    assert s["max_tcp_bound_excess_m"] < 1e-3
    truth, log = push_run["truth"], push_run["log"]
    bound = log["position_upper"][0]
    assert truth["tcp"][:, 0].max() - bound < 1e-3
    # The push reached the bound: without it the impedance would have moved the TCP 4 cm (20 N / 500 N/m).
    assert truth["tcp"][:, 0].max() > bound - 2e-3


def test_every_torque_sent_keeps_libfrankas_rate_limit_and_the_fr3s_limits(push_run):
    f = push_run["summary"]["franka"]
    log = push_run["log"]
    steps = np.abs(np.diff(log["tau"], axis=0)).max()
    assert steps <= 1.0 + 1e-9 and f["max_torque_step_Nm"] <= 1.0 + 1e-9
    limit = np.array([87, 87, 87, 87, 12, 12, 12], dtype=float)
    assert (np.abs(log["tau"]) <= limit + 1e-9).all()  # what was sent (the server clips it there)
    # What the server applied (the command plus its gravity) within the joints' limits too.
    assert (np.abs(push_run["truth"]["tau_applied"]) <= limit + 1e-9).all()
    assert f["max_joint_torque_over_limit_Nm"] <= 1e-9


def test_the_estimated_force_matches_the_true_one_from_the_server(push_run):
    force = push_run["summary"]["franka"]["force_estimate"]
    assert force["static_cycles"] > 500  # the true force held still (the push, the table) for half a second at least
    assert force["static_max_error_over_allowed"] <= 1.0  # max(2 N, 10 %) while the true force is static
    log = push_run["log"]
    t, f_hat, human = log["t"], log["f_ext"], log["f_human"]
    held = (t > 1.5) & (t < 2.5)
    # The person's force was applied from the server as the scenario says: 20 N along +x.
    np.testing.assert_allclose(human[held], np.tile([20.0, 0.0, 0.0], (held.sum(), 1)), atol=1e-9)
    assert abs(np.median(f_hat[held, 0]) - 20.0) < 1.0


def test_a_push_along_plus_x_from_the_server_moves_the_tcp_along_plus_x(push_run):
    log, truth = push_run["log"], push_run["truth"]
    t = log["t"]
    before, during = np.searchsorted(t, 0.95), np.searchsorted(t, 1.6)
    assert log["p"][during, 0] - log["p"][before, 0] > 5e-3  # toward the bound 1 cm away, in the base frame
    assert log["f_ext"][during, 0] > 10.0  # and the estimate says +x as well
    assert truth["f_human"][:, 0].max() == pytest.approx(20.0)


def test_the_run_writes_an_mcap_that_rosbags_reads(push_run):
    store = get_typestore(Stores.ROS2_HUMBLE)
    count = 0
    with open(push_run["folder"] / "log.mcap", "rb") as f:
        for schema, _channel, message in make_reader(f).iter_messages(topics=["/joint_states"]):
            msg = store.deserialize_cdr(message.data, schema.name)
            count += 1
    assert count == push_run["summary"]["cycles"] and list(msg.name) == [f"joint{i}" for i in range(1, 8)]


def _server_pid(spec: Path, timeout: float = 60.0) -> int:
    """The pid of the franky-sim server started with `spec` (the run's own), once it is up."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                cmd = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"mpic.franka.sim_server" in cmd and str(spec).encode() in cmd:
                return int(entry.name)
        time.sleep(0.1)
    raise AssertionError("the server did not start")


def test_the_robot_gone_mid_run_is_one_line_a_non_zero_exit_and_the_log_so_far(tmp_path):
    cli = subprocess.Popen([sys.executable, "-m", "mpic", "franka", "fr3_push", "--sim", "--out", str(tmp_path)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    folder = tmp_path / "fr3_push" / "franka"
    pid = _server_pid(folder / "server_spec.json")
    # Once it serves (its start takes longer on a loaded machine), a second or so into the torque loop.
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and "ready " not in (folder / "server.log").read_text():
        time.sleep(0.05)
    time.sleep(2.0)
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = cli.communicate(timeout=120)
    assert cli.returncode == 1, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: the robot stopped answering at t = ")
    assert "Traceback" not in stderr
    log = dict(np.load(folder / "log.npz"))
    assert 100 < len(log["t"]) < 4001  # what ran before the server went, kept
    assert np.isfinite(log["tau"]).all()


def test_an_arm_away_from_the_start_pose_is_brought_there_first(tmp_path):
    from mpic.franka.client import SimServer, run_franka

    setup = Setup.of(load_franka_scenario("fr3_push", ["task.duration=0.5", "human=[]"]))
    away = setup.q_start + np.array([0.15, -0.1, 0.0, 0.1, 0.0, 0.0, 0.2])
    with SimServer(setup, tmp_path, initial_q=away) as server:
        result = run_franka(setup, server.hostname, server=server)
    assert result.error == ""
    # Torque control started at the start pose: the joint motion (libfranka's joint-position interface) took it
    # there, within 0.02 rad.
    assert np.abs(result.log["q"][0] - setup.q_start).max() < 0.02
    assert result.summary["max_commanded_bound_excess_m"] <= 1e-9


@pytest.mark.parametrize("args, says", [
    (["fr3_push", "--ip", "127.0.0.9", "--yes"], "--ip 127.0.0.9: cannot connect to the robot"),
    (["fr3_push"], "give exactly one of --ip ADDRESS"),
    (["fr3_push", "--sim", "--ip", "127.0.0.9"], "give exactly one of --ip ADDRESS"),
    (["rectangle_hri", "--sim"], "scenario = 'rectangle_hri': not a file"),
    (["fr3_push", "--sim", "--set", "controller.period=0.002"], "controller.period = 0.002: must be 0.001"),
    (["fr3_push", "--sim", "--set", "controller.torque_rate_limit=2000"], "controller.torque_rate_limit = 2000"),
    (["fr3_push", "--sim", "--set", "robot.urdf=ur5"], "robot.urdf = 'ur5': mpic franka drives the FR3"),
])
def test_bad_input_and_a_refused_connection_are_one_line_exit_2(args, says):
    done = mpic(*args, stdin=subprocess.DEVNULL)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], done.stderr


def test_a_real_robot_is_not_driven_unconfirmed():
    done = mpic("fr3_push", "--ip", "127.0.0.9", stdin=subprocess.DEVNULL)
    assert done.returncode == 2
    assert "not confirmed" in done.stderr and "--yes" in done.stderr and "user stop" in done.stderr


class _Duration:
    def __init__(self, s):
        self.s = s

    def to_sec(self):
        return self.s


class _State:
    def __init__(self, t, q, tau, wrench=None):
        self.time, self.q, self.dq = _Duration(t), q, np.zeros(7)
        self.tau_J, self.O_F_ext_hat_K = tau, np.zeros(6) if wrench is None else wrench


class _FrozenRobot:
    """A libfranka robot whose state stops advancing after `live` cycles: the same packet again and again; from
    cycle `lost` on, 5 states in a row go missing once."""

    def __init__(self, setup, model, live, lost=None, wrench=None):
        self.q, self.g, self.live, self.lost, self.k = setup.q_start, model.gravity(setup.q_start), live, lost, 0
        self.sent, self.wrench = [], wrench

    def start_torque_control(self):
        return self

    def readOnce(self):  # noqa: N802 - libfranka's name
        tick = min(self.k, self.live) + (5 if self.lost is not None and self.k >= self.lost else 0)
        self.k += 1
        return _State(tick * 1e-3, self.q, self.g, self.wrench), _Duration(1e-3)

    def writeOnce(self, torques):  # noqa: N802
        self.sent.append(np.array(torques.tau_J))


def test_a_state_that_stops_advancing_latches_the_fault_a_stale_sensor_does():
    scenario = load_franka_scenario("fr3_push", ["task.duration=0.5"])
    setup = Setup.of(scenario)
    controller = setup.controller()
    robot = _FrozenRobot(setup, controller.model, live=100)
    stops = iter(range(10**6))
    cycles = drive(robot, setup, controller, should_stop=lambda: next(stops) >= 300).trimmed()
    columns = _columns(controller)
    status = cycles.rows[:, columns.index("status")]
    fault = cycles.rows[:, columns.index("fault_reason")]
    assert cycles.stale == cycles.count - 101
    assert status[-1] == int(ControllerStatus.fault.value)
    assert fault[-1] == int(FaultReason.joint_position.value)
    # Latched once the joints had gone unbelieved for safety.fault_time, as for a stale encoder; before that the
    # stale cycles ran on the prediction.
    first = int(np.argmax(status == int(ControllerStatus.fault.value)))
    wait = controller.parameters.safety.fault_time / controller.period
    assert 100 + wait - 2 <= first <= 100 + wait + 2
    sent = np.array(robot.sent)
    assert np.isfinite(sent).all() and np.abs(np.diff(sent, axis=0)).max() <= 1.0 + 1e-9


def _columns(controller):
    from mpic._core import ControllerOutput

    names = []
    for name, width, _, _ in ControllerOutput.log_layout(controller.model.dof):
        names += [name] * width
    return names


def test_lost_states_are_counted_and_the_reference_follows_the_robots_clock():
    from mpic.franka.client import franka_figures

    setup = Setup.of(load_franka_scenario("fr3_push", ["task.duration=0.5"]))
    controller = setup.controller()
    robot = _FrozenRobot(setup, controller.model, live=10**6, lost=200)
    cycles = drive(robot, setup, controller).trimmed()
    assert cycles.error == "" and cycles.stale == 0
    assert cycles.t[200] - cycles.t[199] == pytest.approx(0.006)  # the robot's clock jumped past 5 states
    assert cycles.count == len(setup.ref.t) - 5  # the reference ended on that clock, 5 cycles early
    assert franka_figures(controller, cycles, {}, None, None)["states_missed"] == 5


def test_the_robots_own_estimate_is_taken_with_libfrankas_sign_turned():
    # libfranka's O_F_ext_hat_K is the robot's force on the world: a person pushing the TCP along +x reads -x there.
    setup = Setup.of(load_franka_scenario("fr3_push", ["task.duration=0.2", "controller.wrench.source=reported",
                                                       "controller.wrench.cutoff_frequency=0"]))
    controller = setup.controller()
    robot = _FrozenRobot(setup, controller.model, live=10**6, wrench=np.array([-5.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    cycles = drive(robot, setup, controller).trimmed()
    f_ext = cycles.rows[:, [i for i, name in enumerate(_columns(controller)) if name == "f_ext"]]
    np.testing.assert_allclose(f_ext[-1], [5.0, 0.0, 0.0], atol=1e-12)


def test_the_campaigns_draws_are_valid_fr3_scenarios_pushing_into_their_bound():
    from mpic.franka.campaign import draw

    rng = np.random.default_rng(7)
    for _ in range(20):
        s = load_franka_scenario("fr3_push", draw(rng))
        (name, bound), = s.bounds.items()
        axis = int(np.flatnonzero(np.isfinite(bound))[0])
        push = np.asarray(s.human[0].force)
        gap = abs(bound[axis] - (-0.05, -0.04)[axis])
        assert 0.005 <= gap <= 0.015 and 10.0 <= abs(push[axis]) <= 40.0
        assert np.sign(push[axis]) == (1.0 if name == "position_upper" else -1.0)  # into the bound


def test_a_server_whose_client_was_killed_does_not_outlive_it(tmp_path):
    starter = subprocess.Popen([sys.executable, "-c", (
        "import sys, time\n"
        "from mpic.franka.client import Setup, SimServer, load_franka_scenario\n"
        "setup = Setup.of(load_franka_scenario('fr3_push'))\n"
        "with SimServer(setup, sys.argv[1]):\n"
        "    print('up', flush=True)\n"
        "    time.sleep(600)\n"), str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert starter.stdout.readline().strip() == "up"
    pid = _server_pid(tmp_path / "server_spec.json")
    starter.kill()  # SIGKILL: no clean-up runs in it
    starter.wait()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and _running(pid):
        time.sleep(0.1)
    assert not _running(pid)


def _running(pid: int) -> bool:
    """Whether the process runs (a zombie has exited: only its new parent has not reaped it yet)."""
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().split()[2] != "Z"
    except (OSError, IndexError):
        return False
