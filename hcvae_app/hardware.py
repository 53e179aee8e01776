"""Runs a scenario on a real arm, or on the stand-in robot, over LCM: the library function
under ``hcvae-run --hardware``.

The run: wait for the robot's first status and the wrist sensor's first message, check
the status against the scenario (joint count, finite, inside the joint limits, near the
start posture), approach the start slowly from where the tip is, then write the
scenario in real time. `HardwareGuard` stops the arm on any fault (`STOP_REASONS`); the
run then keeps sending zero extra torque for `STOP_HOLD_S`, writes the log up to the stop
and raises `HardwareStop` with one line. The files are those of a simulated run, the
contact and the marks from the wrist sensor, with a ``hardware`` section in
summary.json: the driver, the bus, the share of control periods missed and the worst
status-to-command latency.
"""

from __future__ import annotations

import gc
import os
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus
from tqdm import tqdm

from drake_systems.hardware import (
    FT_CHANNEL,
    HardwareError,
    build_hardware_diagram,
    workspace_box,
)
from drake_systems.hardware_guard import LATE, stop_message
from drake_systems.plan import Plan
from hcvae_app.run import SimulationFailure, check_plan, run_result
from hcvae_common.atomic import check_writable_dir, staged_folder

LCM_PROVIDERS = ("udpm", "memq", "tcpq", "file")
FIRST_STATUS_TIMEOUT_S = 2.0  # how long the run waits for the robot and the sensor
START_TOLERANCE_RAD = 0.1  # the arm's joints this close to the start posture
APPROACH_SPEED_M_S = 0.02  # the tip's mean speed on its approach to the start
MIN_APPROACH_S = 0.5  # the least approach (it lets the filters and the tare settle)
STOP_HOLD_S = 0.05  # zero extra torque is sent this long after a stop
# A paced run that falls this far behind real time stops: the robot would be getting
# its commands late (a real driver's own watchdog trips at a few missed periods)
MAX_LATE_S = 0.02
RATE_STATUSES = 11  # a real robot's status period is measured over its first statuses


class HardwareStop(SimulationFailure):
    """The run was stopped: by the guard, or before it started (one line)."""


@dataclass
class BusTimes:
    """When the robot's statuses and our commands were seen on the bus (wall clock), for
    the status-to-command latency: each command answers the newest status seen before
    it."""

    pending: float | None = None  # the newest status not answered yet
    latencies: list[float] = field(default_factory=list)
    last_status: bytes | None = None
    statuses: int = 0
    sensor_messages: int = 0
    first_statuses: list[bytes] = field(default_factory=list)  # for the status period

    def on_sensor(self, data: bytes) -> None:
        self.sensor_messages += 1

    def on_status(self, data: bytes) -> None:
        self.last_status, self.statuses = data, self.statuses + 1
        if len(self.first_statuses) < RATE_STATUSES:
            self.first_statuses.append(data)
        if self.pending is None:
            self.pending = time.perf_counter()

    def on_command(self, data: bytes) -> None:
        if self.pending is not None:
            self.latencies.append(time.perf_counter() - self.pending)
            self.pending = None


@dataclass
class Pacing:
    """Paces the loop to real time one control period at a time, and measures how late
    each period starts against its deadline (its time from the end of the warm-up: the
    first `warm_up` periods, while the tip still holds at the approach's start, pay the
    first calls' one-off costs, and the clock waits for them instead of racing after).

    Drake's own pacing (`Simulator.set_target_realtime_rate`) sleeps at every simulator
    step, five a period here (LCM's messages add steps), and those sleeps' wake-ups took
    the loop's margin on a loaded machine: this sleeps once a period."""

    period: float
    rate: float = 1.0  # the target real-time rate; 0: as fast as it goes (measured at 1)
    warm_up: int = 50
    wall0: float | None = None
    t0: float = 0.0
    steps: int = 0
    missed: int = 0
    worst_late_s: float = 0.0

    last_period: int = -1
    started: bool = False  # the clock started at this step (the warm-up just ended)
    late: float = 0.0  # how late the loop is at the newest period [s]

    def on_step(self, t: float) -> bool:
        """After a simulator step to time t: whether it is the first step into a control
        period, which is counted once (sleeping until its time, paced); `late` is then
        how late it came [s]."""
        k = int(t / self.period + 1e-9)
        if k == self.last_period:
            return False
        self.last_period = k
        now = time.perf_counter()
        if self.wall0 is None:
            self.wall0, self.t0 = now, t
        self.late = (now - self.wall0) - (t - self.t0) / (self.rate or 1.0)
        self.started = k == self.warm_up
        if k <= self.warm_up:
            if self.late > 0:  # the one-off costs: the clock waits for them
                self.wall0 += self.late
            self.late = 0.0
        else:
            self.steps += 1
            self.worst_late_s = max(self.worst_late_s, self.late)
            if self.late > self.period:
                self.missed += 1
        if self.rate > 0 and self.late < 0:
            time.sleep(-self.late)
        return True


def run_hardware(
    plan: Plan,
    *,
    lcm_url: str = "",
    with_stand_in: bool = False,
    out_dir: str | os.PathLike | None = None,
    progress: bool = True,
    realtime_rate: float = 1.0,
    fit_check: bool = True,
    first_status_timeout_s: float = FIRST_STATUS_TIMEOUT_S,
    keep_force_gain: bool = False,
):
    """Runs `plan` against the robot on `lcm_url` ("" is LCM's default, UDP multicast;
    "memq://" is in-process), or against the stand-in robot in the same process with
    `with_stand_in`. Returns the `RunResult`; writes the run's files to `out_dir` as
    `hcvae_app.run.simulate` does.

    Raises:
        HardwareError: the arm has no Drake driver.
        HardwareStop: no robot or sensor answered, the first status does not fit the
            scenario, or the guard stopped the arm (the log up to the stop is written).
        FitError, OutOfReachError, PermissionError: as `simulate`.
    """
    scheme = lcm_url.split("://")[0] if "://" in lcm_url else None
    if lcm_url and scheme not in LCM_PROVIDERS:
        # LCM makes a silent bus of an unknown provider, and the robot would never answer
        raise HardwareError(
            f"--lcm-url: {lcm_url!r} is not an LCM bus; give "
            + ", ".join(f"{p}://..." for p in LCM_PROVIDERS)
        )
    out = check_writable_dir(out_dir) if out_dir is not None else None
    fit = check_plan(plan, fit_check=fit_check)
    lcm = DrakeLcm(lcm_url) if lcm_url else DrakeLcm()
    diagram, h = build_hardware_diagram(
        plan, lcm, with_stand_in=with_stand_in, keep_force_gain=keep_force_gain
    )
    driver = h.driver
    bus = BusTimes()
    lcm.Subscribe(driver.status_channel, bus.on_status)
    lcm.Subscribe(driver.command_channel, bus.on_command)
    lcm.Subscribe(FT_CHANNEL, bus.on_sensor)
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    if h.stand_in is not None:  # the stand-in's first messages, as a robot's driver sends
        for publisher in h.stand_in.publishers:
            publisher.ForcedPublish(publisher.GetMyContextFromRoot(root))
    q = _first_status(h, bus, first_status_timeout_s, lcm_url, measure_period=h.stand_in is None)
    p0, duration = _approach(h.plan, q)
    h.approach.set_approach(h.approach.GetMyMutableContextFromRoot(root), p0, duration)
    lo, hi = workspace_box(h.plan, p0)
    h.guard.set_workspace_box(h.guard.GetMyMutableContextFromRoot(root), lo, hi)
    pacing = Pacing(period=h.plan.scenario.time_step_s, rate=realtime_rate)
    guard_context = h.guard.GetMyMutableContextFromRoot(root)

    def monitor(context):
        # LCM's messages add steps within a control period: the checks run at its first
        if not pacing.on_step(context.get_time()):
            return EventStatus.DidNothing()
        if pacing.started:
            bus.latencies.clear()  # the latency counts from the end of the warm-up, too
        if pacing.rate > 0 and pacing.late > MAX_LATE_S:
            h.guard.stop(guard_context, LATE, 1e3 * pacing.late)
        if h.guard.stopped(guard_context):
            return EventStatus.ReachedTermination(h.guard, "stopped")
        return EventStatus.DidNothing()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    bus.pending = None  # the latency counts from the run's first status on
    end_time = duration + plan.command.end_time
    gc.collect()  # before the clock starts: the loop runs without the collector
    wall0 = time.perf_counter()
    _advance_paced(
        simulator, end_time, h, guard_context, f"{driver.arm} {plan.scenario.label}", progress
    )
    stop = h.guard.stop_state(guard_context)
    failure = None
    if stop[0]:
        failure = f"stopped at t = {stop[2]:.3f} s: " + stop_message(stop[1], stop[3], stop[4])
        simulator.clear_monitor()
        simulator.AdvanceTo(root.get_time() + STOP_HOLD_S)  # zero extra torque goes out
    wall = time.perf_counter() - wall0
    logs = h.logger.logs(root)
    contacts = h.logger.sensor_contacts(logs["state"], logs["wrench"])
    result = run_result(
        h.plan, h, root, logs, contacts, wall=wall, failure=failure, fit=fit, out=out
    )
    result.summary["hardware"] = _hardware_summary(
        h, lcm_url, with_stand_in, realtime_rate, duration, q, pacing, bus, failure
    )
    if out is not None:
        from hcvae_app.outputs import write_outputs

        with staged_folder(out) as stage:
            write_outputs(result, folder=stage, scenario=plan.scenario, diagram=diagram)
    if failure:
        where = f"; the log up to the stop is in {out / 'log.csv'}" if out else ""
        raise HardwareStop(failure + where, result=result)
    return result


def _advance_paced(simulator, end_time: float, h, guard_context, desc: str, progress: bool):
    """Advances the hardware run to `end_time` or to the guard's stop, in 0.1 s steps of
    the simulator (its monitor paces each control period)."""
    root = simulator.get_context()
    # no garbage collection pauses in the real-time loop: its objects are freed by their
    # reference counts, and the collector's passes over the whole heap stalled it
    gc.disable()
    try:
        with tqdm(
            total=end_time,
            unit="s",
            desc=desc,
            disable=not progress,
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]",
        ) as bar:
            t = 0.0
            while t < end_time - 1e-9 and not h.guard.stopped(guard_context):
                t = min(end_time, t + 0.1)
                simulator.AdvanceTo(t)
                bar.update(min(root.get_time(), end_time) - bar.n)
    finally:
        gc.enable()


def _hardware_summary(
    h, lcm_url, with_stand_in, realtime_rate, approach_s, q, pacing, bus, failure
) -> dict:
    """summary.json's ``hardware``: the driver and its channels, the approach, and how the
    run kept its periods and its latency."""
    driver = h.driver
    return {
        "driver": driver.driver,
        "lcm_url": lcm_url or "LCM's default (udpm)",
        "stand_in": with_stand_in,
        "status_channel": driver.status_channel,
        "command_channel": driver.command_channel,
        "sensor_channel": FT_CHANNEL,
        "status_period_s": driver.status_period_s,
        "target_realtime_rate": realtime_rate,
        "force_gain_kf_z": h.plan.gains.kf[2],
        "approach_s": approach_s,
        "start_joint_error_rad": float(np.max(np.abs(q - h.plan.q_start))),
        "control_periods": pacing.steps,
        "missed_period_share": pacing.missed / max(pacing.steps, 1),
        "worst_lateness_s": pacing.worst_late_s,
        "worst_status_to_command_latency_s": max(bus.latencies, default=None),
        "statuses_received": bus.statuses,
        "stop": failure,
        "marks_from": "the wrist sensor (the tip's position while it presses)",
    }


def _first_status(
    h, bus: BusTimes, timeout_s: float, lcm_url: str, *, measure_period: bool = True
) -> np.ndarray:
    """Waits for the robot's first status and the sensor's first message (and, from a
    robot, for `RATE_STATUSES` statuses to measure its status period); returns the
    measured joint positions once the status fits the scenario.

    Raises:
        HardwareStop: nothing came, or the status does not fit.
    """
    driver, plan = h.driver, h.plan
    deadline = time.perf_counter() + timeout_s
    where = lcm_url or "LCM's default bus"
    wanted = RATE_STATUSES if measure_period else 1
    while time.perf_counter() < deadline:
        h.lcm.HandleSubscriptions(10)
        if len(bus.first_statuses) >= wanted and bus.sensor_messages > 0:
            break
    if bus.last_status is None or bus.sensor_messages == 0:
        missing = (
            f"no status from the robot on {driver.status_channel}"
            if bus.last_status is None
            else f"no wrist sensor message on {FT_CHANNEL}"
        )
        raise HardwareStop(
            f"{missing} at {where} within {timeout_s:g} s; is {driver.driver.split(',')[0]} "
            "running?"
        )
    status = driver.status_type.decode(bus.last_status)
    if measure_period:
        stamps = [driver.status_type.decode(b).utime * 1e-6 for b in bus.first_statuses]
        period = (
            float(np.median(np.diff(stamps)))
            if len(stamps) >= wanted
            else timeout_s / len(stamps)  # too few in the whole wait
        )
        if not period <= 1.5 * driver.status_period_s:
            raise HardwareStop(
                f"the robot's status comes every {period * 1e3:.1f} ms on "
                f"{driver.status_channel}; the controller needs it every "
                f"{driver.status_period_s * 1e3:g} ms ({driver.driver}): no torque was sent"
            )
    n = plan.cell.arm.num_joints
    if status.num_joints != n:
        raise HardwareStop(
            f"the robot on {driver.status_channel} reports {status.num_joints} joints; the "
            f"scenario's arm {plan.cell.arm.name} has {n}: no torque was sent"
        )
    measured = status.joint_position_measured if driver.arm == "iiwa" else status.joint_position
    q = np.asarray(measured, dtype=float)
    if not np.all(np.isfinite(q)):
        raise HardwareStop("the robot's first status is not finite: no torque was sent")
    lo = plan.control_plant.GetPositionLowerLimits()
    hi = plan.control_plant.GetPositionUpperLimits()
    outside = np.flatnonzero((q < lo) | (q > hi))
    if outside.size:
        j = int(outside[0])
        raise HardwareStop(
            f"joint {j + 1} is at {q[j]:.3f} rad, outside the model's limits "
            f"[{lo[j]:.3f}, {hi[j]:.3f}]: no torque was sent"
        )
    error = np.abs(q - plan.q_start)
    if error.max() > START_TOLERANCE_RAD:
        start = ", ".join(f"{v:.3f}" for v in plan.q_start)
        raise HardwareStop(
            f"joint {int(np.argmax(error)) + 1} is {error.max():.2f} rad from the start "
            f"posture (at most {START_TOLERANCE_RAD:g}); move the arm to [{start}] rad first: "
            "no torque was sent"
        )
    return q


def _approach(plan: Plan, q: np.ndarray) -> tuple[np.ndarray, float]:
    """Where the tip is at the measured joints `q`, and how long its approach to the
    first command takes."""
    plant = plan.control_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    tip = plan.control_models.tip_frame
    p0 = plant.CalcRelativeTransform(context, plant.world_frame(), tip).translation()
    distance = float(np.linalg.norm(plan.command.values[0, :3] - p0))
    return p0, max(MIN_APPROACH_S, distance / APPROACH_SPEED_M_S)


def run_stand_in(plan: Plan, *, lcm_url: str = "", duration_s: float | None = None) -> float:
    """Runs the stand-in robot of `plan` on `lcm_url` in real time, for `duration_s`
    (None: until interrupted); returns the time it ran [s]."""
    from drake_systems.hardware import build_stand_in_diagram

    lcm = DrakeLcm(lcm_url) if lcm_url else DrakeLcm()
    diagram, h = build_stand_in_diagram(plan, lcm)
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    for publisher in h.publishers:  # its first messages, before its clock runs
        publisher.ForcedPublish(publisher.GetMyContextFromRoot(root))
    simulator.set_target_realtime_rate(1.0)
    simulator.Initialize()
    end = float("inf") if duration_s is None else float(duration_s)
    try:
        while root.get_time() < end - 1e-9:
            simulator.AdvanceTo(min(end, root.get_time() + 0.1))
    except KeyboardInterrupt:
        pass
    return root.get_time()
