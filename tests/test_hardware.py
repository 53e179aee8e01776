"""System and diagram level: the hardware interface's messages, its guard and its checks
before a run (LCM's in-process memq:// provider only: no network traffic)."""

import math

import numpy as np
import pytest
from drake import lcmt_force_torque, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import ConstantVectorSource

from drake_systems.command_samples import with_approach
from drake_systems.force_torque_receiver import ForceTorqueReceiver
from drake_systems.force_torque_sender import ForceTorqueSender
from drake_systems.hardware import FT_CHANNEL, HardwareError, robot_driver
from drake_systems.hardware_guard import (
    FORCE_LIMIT,
    SENSOR_SILENT,
    STATUS_SILENT,
    TORQUE_LIMIT,
    TORQUE_NAN,
    WORKSPACE,
    HardwareGuard,
    stop_message,
)
from drake_systems.plan import make_plan
from drake_systems.scenario import Scenario
from drake_systems.signals import Command, index


@pytest.fixture(scope="module")
def iiwa_plan():
    return make_plan(Scenario(char="I", touch="pen-short", arm="iiwa"))


def test_a_wrench_round_trips_through_encoded_lcm_messages():
    """ForceTorqueSender -> lcmt_force_torque on the bus -> ForceTorqueReceiver: the
    same (torque, force) and the sender's time, through real encoded messages."""
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    bus = builder.AddSystem(LcmInterfaceSystem(lcm))
    wrench = np.array([0.1, -0.2, 0.3, 1.5, -2.5, 9.0])
    source = builder.AddSystem(ConstantVectorSource(wrench))
    sender = builder.AddSystem(ForceTorqueSender())
    builder.Connect(source.get_output_port(), sender.wrench_input)
    publisher = builder.AddSystem(
        LcmPublisherSystem.Make(FT_CHANNEL, lcmt_force_torque, bus, publish_period=1e-3)
    )
    builder.Connect(sender.message_output, publisher.get_input_port())
    subscriber = builder.AddSystem(LcmSubscriberSystem.Make(FT_CHANNEL, lcmt_force_torque, bus))
    receiver = builder.AddSystem(ForceTorqueReceiver())
    builder.Connect(subscriber.get_output_port(), receiver.message_input)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.0105)
    context = receiver.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_allclose(receiver.wrench_output.Eval(context), wrench)
    assert 0.008 <= receiver.time_output.Eval(context)[0] <= 0.0105


def test_an_arm_without_a_drake_driver_is_refused_in_one_line():
    plan = make_plan(Scenario(char="I", touch="pen-short"))
    with pytest.raises(HardwareError, match="arm 'arm6' has no Drake LCM driver.*simulation only"):
        robot_driver(plan)


def _guard(plan, **overrides):
    control = plan.control_models
    kw = dict(
        control_plant=plan.control_plant,
        tip_frame=control.tip_frame,
        sensor_frame=control.sensor_frame,
        tool_mass_kg=control.tool_mass_kg,
        force_limit_n=5.0,
        box_lo_W=np.full(3, -5.0),
        box_hi_W=np.full(3, 5.0),
        status_type=lcmt_iiwa_status,
        status_timeout_s=0.008,
        sensor_timeout_s=0.004,
    )
    return HardwareGuard(**{**kw, **overrides})


class _Bench:
    """A guard with its inputs fixed, stepped by hand."""

    def __init__(self, plan, **overrides):
        self.guard = _guard(plan, **overrides)
        self.n = plan.cell.arm.num_joints
        self.context = self.guard.CreateDefaultContext()
        self.q = plan.q_start
        # the tool at rest: the sensor holds its weight (along the tool's axis)
        self.set(torque=np.zeros(self.n), wrench=np.zeros(6), status_s=0.0, sensor_s=0.0)

    def set(self, *, torque=None, wrench=None, status_s=None, sensor_s=None, q=None):
        g = self.guard
        if torque is not None:
            g.torque_input.FixValue(self.context, torque)
        if q is not None:
            self.q = q
        g.state_input.FixValue(self.context, np.r_[self.q, np.zeros(self.n)])
        if wrench is not None:
            g.wrench_input.FixValue(self.context, wrench)
        if status_s is not None:
            status = lcmt_iiwa_status()
            status.utime = int(round(status_s * 1e6))
            g.status_input.FixValue(self.context, status)
        if sensor_s is not None:
            g.sensor_time_input.FixValue(self.context, [sensor_s])

    def step(self, t: float):
        self.context.SetTime(t)
        update = self.guard.EvalUniquePeriodicDiscreteUpdate(self.context)
        self.context.SetDiscreteState(update)
        return self.guard.stop_state(self.context)

    def torque(self):
        return self.guard.torque_output.Eval(self.context)


def test_the_guard_passes_a_safe_torque_and_never_a_nan_one(iiwa_plan):
    b = _Bench(iiwa_plan)
    tau = np.linspace(-1.0, 1.0, b.n)
    b.set(torque=tau)
    assert b.step(0.0)[0] == 0.0
    np.testing.assert_array_equal(b.torque(), tau)
    bad = tau.copy()
    bad[2] = math.nan
    b.set(torque=bad)
    np.testing.assert_array_equal(b.torque(), np.zeros(b.n))  # at once, before the update
    stopped, reason, t_stop, *_ = b.step(0.001)
    assert stopped and reason == TORQUE_NAN and t_stop == 0.001
    b.set(torque=tau)  # a good torque again: the arm stays stopped
    b.step(0.002)
    np.testing.assert_array_equal(b.torque(), np.zeros(b.n))
    assert "NaN" in stop_message(reason, math.nan, 0)


def test_the_guard_refuses_a_torque_over_the_joint_limit(iiwa_plan):
    b = _Bench(iiwa_plan)
    tau = np.zeros(b.n)
    tau[1] = 1e4
    b.set(torque=tau)
    np.testing.assert_array_equal(b.torque(), np.zeros(b.n))
    stopped, reason, _, value, joint = b.step(0.0)
    assert stopped and reason == TORQUE_LIMIT and joint == 1 and value == 1e4
    assert "joint 2" in stop_message(reason, value, joint)


@pytest.mark.parametrize(
    "silent, reason, timeout",
    [("status", STATUS_SILENT, 0.008), ("sensor", SENSOR_SILENT, 0.004)],
)
def test_the_guard_stops_a_silent_robot_or_sensor(iiwa_plan, silent, reason, timeout):
    """Messages every 1 ms, then one stream stops: the stop comes once its timeout has
    passed since its last new message, and not before."""
    b = _Bench(iiwa_plan)
    t = 0.0
    for k in range(5):
        t = 1e-3 * k
        b.set(status_s=t, sensor_s=t)
        assert not b.step(t)[0]
    last = t
    while True:
        t += 1e-3
        b.set(**({"sensor_s": t} if silent == "status" else {"status_s": t}))
        stop = b.step(t)
        if stop[0]:
            break
        assert t - last <= timeout + 1e-9
    assert stop[1] == reason and t - last <= timeout + 1.5e-3
    np.testing.assert_array_equal(b.torque(), np.zeros(b.n))


def test_the_guard_stops_on_the_contact_force_and_outside_the_box(iiwa_plan):
    b = _Bench(iiwa_plan)
    # 20 N along the sensor's axis on a 5 N limit
    b.set(wrench=np.r_[0, 0, 0, 0, 0, 20.0])
    stopped, reason, _, value, _ = b.step(0.0)
    assert stopped and reason == FORCE_LIMIT and value > 15.0
    # a box that leaves the start posture's tip outside
    b = _Bench(iiwa_plan, box_lo_W=np.full(3, 2.0), box_hi_W=np.full(3, 3.0))
    stopped, reason, _, value, _ = b.step(0.0)
    assert stopped and reason == WORKSPACE and value > 1e3


def test_the_approach_moves_the_tip_smoothly_to_the_first_command(iiwa_plan):
    command = iiwa_plan.command
    p0 = command.values[0, :3] + np.array([0.02, -0.01, 0.03])
    out = with_approach(command, p0, 2.0)
    np.testing.assert_allclose(out.at(0.0)[:3], p0)
    np.testing.assert_allclose(out.at(2.0)[:3], command.values[0, :3])
    np.testing.assert_allclose(out.at(1.0)[:3], (p0 + command.values[0, :3]) / 2, atol=1e-9)
    v = index(Command, "vx")
    assert np.allclose(out.at(0.0)[v : v + 3], 0) and np.allclose(out.at(2.0)[v : v + 3], 0)
    # then the command itself, 2 s later
    t = np.linspace(0.0, command.end_time, 50)
    np.testing.assert_allclose(out.at_times(t + 2.0), command.at_times(t), atol=1e-12)
    assert with_approach(command, p0, 0.0) is command


def _scripted_robot(lcm, *, num_joints: int, q, sensor: bool = True, period_ms: int = 1):
    """Publishes the first statuses (and one sensor message) as a robot's driver would,
    `period_ms` apart on the robot's clock."""
    for k in range(12):
        _status(lcm, num_joints, q, 1000 * (1 + k * period_ms))
    if sensor:
        ft = lcmt_force_torque()
        ft.timestamp = 1000
        lcm.Publish(FT_CHANNEL, ft.encode())


def _status(lcm, num_joints, q, utime):
    status = lcmt_iiwa_status()
    status.utime, status.num_joints = utime, num_joints
    status.joint_position_measured = list(q)
    for name in (
        "joint_velocity_estimated",
        "joint_position_commanded",
        "joint_position_ipo",
        "joint_torque_measured",
        "joint_torque_commanded",
        "joint_torque_external",
    ):
        setattr(status, name, [0.0] * num_joints)
    lcm.Publish("IIWA_STATUS", status.encode())


@pytest.mark.parametrize(
    "case, words",
    [
        ("silent", "no status from the robot on IIWA_STATUS"),
        ("no sensor", f"no wrist sensor message on {FT_CHANNEL}"),
        ("six joints", "reports 6 joints; the scenario's arm iiwa has 7: no torque was sent"),
        ("far", "rad from the start posture .* move the arm to .* first"),
        ("5 ms", "status comes every 5.0 ms .* needs it every 1 ms"),
    ],
)
def test_a_robot_that_does_not_fit_is_refused_before_any_torque(
    iiwa_plan, monkeypatch, case, words
):
    from hcvae_app import hardware

    lcm = DrakeLcm("memq://")
    monkeypatch.setattr(hardware, "DrakeLcm", lambda url: lcm)
    sent = []
    lcm.Subscribe("IIWA_COMMAND", sent.append)
    q = np.array(iiwa_plan.q_start)
    robot = {
        "silent": None,
        "six joints": dict(num_joints=6, q=q[:6]),
        "far": dict(num_joints=7, q=q + 0.3),
        "no sensor": dict(num_joints=7, q=q, sensor=False),
        "5 ms": dict(num_joints=7, q=q, period_ms=5),
    }[case]
    first_status = hardware._first_status

    def robot_answers(h, *args, **kwargs):  # the robot speaks once the run listens
        if robot is not None:
            _scripted_robot(lcm, **robot)
        return first_status(h, *args, **kwargs)

    monkeypatch.setattr(hardware, "_first_status", robot_answers)
    with pytest.raises(hardware.HardwareStop, match=words):
        hardware.run_hardware(
            iiwa_plan, lcm_url="memq://", progress=False, first_status_timeout_s=0.2
        )
    lcm.HandleSubscriptions(0)
    assert sent == []


@pytest.mark.parametrize("arm, status_period", [("iiwa", 1e-3), ("panda", 1e-3)])
def test_the_stand_in_speaks_the_driver_s_messages_at_its_rates(arm, status_period):
    """The controller and the stand-in robot in one diagram on memq://: 50 ms of the
    robot's status at the driver's period, the sensor and the commands every 1 ms, all
    as encoded messages on the bus; the controller's estimated state is the robot's
    latest status."""
    from drake_systems.hardware import DRIVERS, build_hardware_diagram

    plan = make_plan(Scenario(char="I", touch="pen-short", arm=arm))
    driver = DRIVERS[arm]
    lcm = DrakeLcm("memq://")
    counts = {driver.status_channel: 0, driver.command_channel: 0, FT_CHANNEL: 0}
    last = {}
    for channel in counts:

        def count(data, channel=channel):
            counts[channel] += 1
            last[channel] = data

        lcm.Subscribe(channel, count)
    diagram, h = build_hardware_diagram(plan, lcm, with_stand_in=True)
    simulator = Simulator(diagram)
    simulator.Initialize()
    simulator.AdvanceTo(0.05)
    assert abs(counts[driver.status_channel] - 0.05 / status_period) <= 2
    assert abs(counts[FT_CHANNEL] - 50) <= 2 and abs(counts[driver.command_channel] - 50) <= 2
    status = driver.status_type.decode(last[driver.status_channel])
    q = status.joint_position_measured if arm == "iiwa" else status.joint_position
    root = simulator.get_context()
    state = h.controller.state_input.Eval(h.controller.GetMyContextFromRoot(root))
    np.testing.assert_allclose(state[:7], q, atol=1e-12)


def test_the_cli_refuses_hardware_on_an_arm_without_a_driver(capsys):
    from hcvae_app.commands.run_diagram import main

    assert main(["--char", "I", "--hardware", "--with-stand-in"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "arm 'arm6' has no Drake LCM driver" in err[0]
    assert main(["--char", "I", "--arm", "panda", "--hardware", "--lcm-url", "bogus://x"]) == 2
    assert "--lcm-url: 'bogus://x' is not an LCM bus" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(["--char", "I", "--arm", "panda", "--with-stand-in"])
    assert exit_.value.code == 2
    assert "--with-stand-in: it goes with --hardware" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["iiwa", "panda"])
def test_a_letter_through_the_stand_in_matches_its_simulation(arm, tmp_path):
    """'A' with pen-short on the stand-in robot over memq:// (unpaced, so that a loaded
    machine gives the same result): it completes, writes a simulated run's files with the
    hardware section, and its force and tip errors are those of the same controller fully
    simulated (Table II's force gain, `hardware_gains`) within 15 %."""
    import json

    from hcvae_app.hardware import run_hardware
    from hcvae_app.run import simulate

    plan = make_plan(Scenario(char="A", touch="pen-short", arm=arm))
    hw = run_hardware(
        plan,
        lcm_url="memq://",
        with_stand_in=True,
        out_dir=tmp_path / "run",
        progress=False,
        realtime_rate=0.0,
    ).summary
    files = {p.name for p in (tmp_path / "run").iterdir()}
    assert {"log.csv", "summary.json", "plate.png", "forces.png", "scenario.yaml"} <= files
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["hardware"]["stop"] is None and saved["completed"]
    assert saved["hardware"]["statuses_received"] > 1000
    sim_plan = make_plan(Scenario(char="A", touch="pen-short", arm=arm, force_gain="table2"))
    sim = simulate(sim_plan, progress=False, record_html=False).summary
    assert hw["force_rmse_n"] == pytest.approx(sim["force_rmse_n"], rel=0.15)
    assert hw["position_rmse_xy_m"] < 0.3e-3 and hw["mark_completeness"] > 0.9


@pytest.mark.slow
def test_a_stop_through_the_stand_in_zeroes_the_torque_and_keeps_the_log(tmp_path):
    """A 0.9 N force limit on the pen's 1.2 N touch: the guard stops the Panda as it
    presses; from the next period on the torque sent is zero, the run raises one line,
    and the log up to the stop is written."""
    from hcvae_app.hardware import HardwareStop, run_hardware

    plan = make_plan(Scenario(char="I", touch="pen-short", arm="panda", safety_force_n=0.9))
    with pytest.raises(HardwareStop, match=r"stopped at t = .* over the safety limit") as stop:
        run_hardware(
            plan,
            lcm_url="memq://",
            with_stand_in=True,
            out_dir=tmp_path / "run",
            progress=False,
            realtime_rate=0.0,
            fit_check=False,  # which refuses a touch over the limit before it starts
        )
    assert len(str(stop.value).splitlines()) == 1 and "log.csv" in str(stop.value)
    log = stop.value.result.log
    t_stop = float(str(stop.value).split("t = ")[1].split(" s")[0])
    tau = np.array([log[f"tau{i}"] for i in range(1, 8)]).T
    after = log["t"] > t_stop + 1e-3 + 1e-9  # the command of the period after the cause
    assert after.any() and np.all(tau[after] == 0.0)
    assert np.any(tau[log["t"] < t_stop] != 0.0)
    assert (tmp_path / "run" / "log.csv").exists()
    assert 0.9 < max(log["fz"]) < 5.0  # stopped near the limit, not after a slam


class _Clock:
    """A wall clock the test moves: `sleep` advances it, as the loop's work does."""

    def __init__(self):
        self.now, self.slept = 0.0, 0.0

    def perf_counter(self):
        return self.now

    def sleep(self, s):
        self.slept += s
        self.now += s


def test_pacing_waits_for_each_period_and_counts_the_late_ones(monkeypatch):
    """The warm-up's slow first periods move the clock instead of being raced after;
    then a loop faster than real time sleeps to each period's time, and a stall makes
    the periods after it late until the loop has caught up."""
    import hcvae_app.hardware as hw

    clock = _Clock()
    monkeypatch.setattr(hw.time, "perf_counter", clock.perf_counter)
    monkeypatch.setattr(hw.time, "sleep", clock.sleep)
    dt = 1e-3
    pacing = hw.Pacing(period=dt, warm_up=5)
    for k in range(5):  # the warm-up: 10 ms a period of one-off costs
        assert pacing.on_step(k * dt)
        assert not pacing.on_step(k * dt + 0.2 * dt)  # the same period: counted once
        clock.now += 10 * dt
    assert pacing.steps == 0 and pacing.late == 0.0
    for k in range(5, 20):  # half a period's work a period: on time, sleeping the rest
        pacing.on_step(k * dt)
        clock.now += 0.5 * dt
    assert pacing.missed == 0 and pacing.worst_late_s <= 1e-12
    assert clock.slept > 0
    clock.now += 5.2 * dt  # a 5.2 ms stall
    for k in range(20, 40):
        pacing.on_step(k * dt)
        clock.now += 0.5 * dt
    assert pacing.missed == 8  # late by more than a period until the loop caught up
    assert pacing.worst_late_s == pytest.approx(4.7 * dt)
    assert pacing.steps == 34


def test_unpaced_pacing_never_sleeps(monkeypatch):
    import hcvae_app.hardware as hw

    clock = _Clock()
    monkeypatch.setattr(hw.time, "perf_counter", clock.perf_counter)
    monkeypatch.setattr(hw.time, "sleep", clock.sleep)
    pacing = hw.Pacing(period=1e-3, rate=0.0, warm_up=0)
    for k in range(10):
        pacing.on_step(k * 1e-3)
        clock.now += 1e-4
    assert clock.slept == 0.0 and pacing.steps == 9
