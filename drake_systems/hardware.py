"""The station on a real arm: the same trajectory sources, controller and logger as in
simulation, with the plant and its sensor swapped for LCM messages (Drake's
hardware_sim pattern: one plan builds either side, with the same port names).

- `add_hardware_interface`: what the controller talks to. The robot's status
  (``lcmt_iiwa_status`` / ``lcmt_panda_status``, decoded by Drake's
  `IiwaStatusReceiver` / `PandaStatusReceiver`) gives ``estimated_state``; the wrist
  sensor's ``lcmt_force_torque`` on `FT_CHANNEL` gives ``sensor_wrench``; the joint
  torque goes out through `HardwareGuard` and Drake's `IiwaCommandSender` /
  `PandaCommandSender`, in torque mode, every control period.
- `add_stand_in`: the robot for someone without one. The arm, the tool, the work piece
  and the F/T sensor in Drake, from the same plan, answering with exactly the drivers'
  messages at the drivers' rates: the command plus the arm's gravity from Drake's
  `InverseDynamics` in gravity-compensation mode, as the KUKA cabinet and libfranka's
  torque control add it; for the iiwa within its torque limits and with its filtered
  external torque, as Drake's `SimIiwaDriver` does in torque-only mode.

Both drivers compensate the arm's and the configured load's gravity themselves, so the
controller's gravity feed-forward is off on hardware (`hardware_gains`): the tool's mass
must be set as the robot's load.

The loop's delay margin. With one period of torque delay added after the controller in
simulation, two parts of the controller oscillated: a per-joint DOB on a 7-DOF arm (its
self-motion moves little mass, so the DOB's loop gain there exceeds 5: the 7-DOF arms' DOB is
coupled, `dynamics.resolved_gains`), and the force gain derived from the contact
stiffness (Kf_z 1.9 on the pen; 1.0 and 0.5 as well, Table II's 0.15 not; the
`actuation-delay:1` fault, bench/bench_hardware.py). Through the
stand-in's bus (the status sampled at a period's start, the torque acting from the next)
both hold (bench/bench_hardware.py), so one period is the derived gain's whole margin: a
hardware run uses Table II's force gain (`hardware_gains`). The robot's status must come
every 1 ms: with the iiwa's default 5 ms, the state held between statuses made the
loop oscillate through the stand-in.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from drake import (
    lcmt_force_torque,
    lcmt_iiwa_command,
    lcmt_iiwa_status,
    lcmt_panda_command,
    lcmt_panda_status,
)
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import (
    IiwaCommandReceiver,
    IiwaCommandSender,
    IiwaControlMode,
    IiwaStatusReceiver,
    IiwaStatusSender,
    PandaCommandReceiver,
    PandaCommandSender,
    PandaControlMode,
    PandaStatusReceiver,
    PandaStatusSender,
)
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import (
    Adder,
    Demultiplexer,
    LinearSystem,
    Multiplexer,
    Saturation,
)

from drake_systems.approach_command import ApproachCommand
from drake_systems.diagram import add_controller, add_station_plant, add_trajectory_sources
from drake_systems.force_logger import ForceLogger
from drake_systems.force_torque_receiver import ForceTorqueReceiver
from drake_systems.force_torque_sender import ForceTorqueSender
from drake_systems.hardware_guard import HardwareGuard
from drake_systems.impedance_dob_controller import ImpedanceDobController, effort_limits
from drake_systems.plan import Plan
from drake_systems.scenario import ControllerGains
from drake_systems.signals import Command, span
from drake_systems.stroke_order_source import StrokeOrderSource
from drake_systems.touch_trajectory_source import TouchTrajectorySource


def _shared(self, memo):
    return self


# Drake copies a Python value by deepcopy at every state update and every output it
# holds: for the LCM messages the Python systems read (each received status and sensor
# message), that was among the loop's largest costs at 1 kHz. A message decoded from the bus
# is never changed afterwards, here or in Drake, so its copy is the message itself.
for _message_type in (lcmt_force_torque, lcmt_iiwa_status, lcmt_panda_status):
    _message_type.__deepcopy__ = _shared

# The wrist sensor's channel: a real sensor's bridge publishes lcmt_force_torque here,
# (torque, force) that the flange applies to the tool, in the tool's `tool_base` frame
# (`ForceTorqueReceiver`), timestamp in microseconds, at the control rate or faster.
FT_CHANNEL = "WRIST_FORCE_TORQUE"
FT_PERIOD_S = 1e-3
# The time constant of the iiwa's external torque estimate (Drake's SimIiwaDriver's) [s]
IIWA_EXTERNAL_TORQUE_FILTER_S = 0.01
# How far the tip may leave the command's own bounding box before the guard stops [m]
WORKSPACE_MARGIN_M = 0.03
# A status or sensor message late by this many control periods past its own period
# stops the run
TIMEOUT_PERIODS = 3
# Where in each control period the controller updates and the command goes out, as a
# share of the period: after the robot's status of the period's start has been handled
# (an LCM message reaches its subscriber's state one simulator step after it arrives),
# and before the robot's next step. Updated at the period's start, the controller would
# read each status a period late and the robot its command another period late.
UPDATE_PHASE, PUBLISH_PHASE = 0.2, 0.4


@dataclass(frozen=True)
class RobotDriver:
    """A robot that Drake has an LCM driver for, as this station uses it.

    Args:
        arm: the scenario's arm name.
        driver: the driver program to run on the robot's computer, and its mode.
        status_channel, command_channel: the driver's LCM channels.
        status_type, command_type: their message types.
        status_period_s: how often the driver publishes its status.
    """

    arm: str
    driver: str
    status_channel: str
    command_channel: str
    status_type: type
    command_type: type
    status_period_s: float

    @property
    def velocity_output(self) -> str:
        """The status receiver's velocity port."""
        return "velocity_estimated" if self.arm == "iiwa" else "velocity_measured"

    @property
    def command_message_input(self) -> str:
        """The command receiver's message port (the stand-in's)."""
        return f"lcmt_{self.arm}_command"

    def status_receiver(self, n: int):
        return IiwaStatusReceiver(n) if self.arm == "iiwa" else PandaStatusReceiver(n)

    def command_sender(self, n: int):
        if self.arm == "iiwa":
            return IiwaCommandSender(n, IiwaControlMode.kTorqueOnly)
        return PandaCommandSender(n, PandaControlMode.kTorque)


DRIVERS = {
    "iiwa": RobotDriver(
        "iiwa",
        "drake-iiwa-driver (FRI, send period 1 ms), torque-only mode",
        "IIWA_STATUS",
        "IIWA_COMMAND",
        lcmt_iiwa_status,
        lcmt_iiwa_command,
        1e-3,
    ),
    "panda": RobotDriver(
        "panda",
        "drake-franka-driver (libfranka), torque control mode",
        "PANDA_STATUS",
        "PANDA_COMMAND",
        lcmt_panda_status,
        lcmt_panda_command,
        1e-3,
    ),
}


class HardwareError(ValueError):
    """A scenario that cannot run on hardware (one line)."""


def robot_driver(plan: Plan) -> RobotDriver:
    """The driver of the plan's arm.

    Raises:
        HardwareError: an arm without a Drake LCM driver (arm6, the UR-class arms, any
            URDF): those run in simulation only.
    """
    name = plan.cell.arm.name
    if name not in DRIVERS:
        raise HardwareError(
            f"arm {name!r} has no Drake LCM driver: hardware runs take "
            f"{' or '.join(DRIVERS)}; other arms run in simulation only"
        )
    return DRIVERS[name]


def hardware_gains(plan: Plan, *, keep_force_gain: bool = False) -> Plan:
    """`plan` with the controller's gravity feed-forward off (the robot's driver
    compensates gravity, the arm's and its configured load's, itself) and Table II's
    normal force gain: the gain derived from the contact stiffness oscillates with one
    period of torque delay more than the stand-in's loop has (module docstring).
    `keep_force_gain` keeps the plan's (bench_hardware measures it over the bus)."""
    kf = plan.gains.kf
    if plan.scenario.force_control and not keep_force_gain:
        kf = ControllerGains().kf
    return replace(plan, gains=replace(plan.gains, gravity_feedforward=False, kf=kf))


def workspace_box(plan: Plan, p0_W=None) -> tuple[np.ndarray, np.ndarray]:
    """The box the tip must stay in: the command's positions (and the approach's start
    `p0_W`) with `WORKSPACE_MARGIN_M` around them [m]."""
    points = plan.command.values[:, span(Command, "x", "z")]
    if p0_W is not None:
        points = np.vstack([points, np.asarray(p0_W, dtype=float)[None, :]])
    return points.min(axis=0) - WORKSPACE_MARGIN_M, points.max(axis=0) + WORKSPACE_MARGIN_M


@dataclass(frozen=True)
class HardwareHandles:
    """The systems of a hardware diagram."""

    plan: Plan
    driver: RobotDriver
    lcm: DrakeLcm
    stroke_order: StrokeOrderSource
    touch: TouchTrajectorySource
    approach: ApproachCommand
    controller: ImpedanceDobController
    guard: HardwareGuard
    logger: ForceLogger
    stand_in: StandInHandles | None = None


@dataclass(frozen=True)
class StandInHandles:
    """The stand-in robot's systems, where it runs in the same diagram."""

    plant: object
    models: object
    publishers: tuple[LcmPublisherSystem, ...]  # its status and sensor publishers


def add_hardware_interface(
    builder: DiagramBuilder, plan: Plan, lcm: LcmInterfaceSystem, driver: RobotDriver
):
    """The robot's status, the wrist sensor and the torque command, over `lcm`.

    Returns (the estimated_state port, the sensor_wrench port, a function that connects
    a joint-torque port to the robot's command through the guard and returns the
    guard)."""
    n = plan.cell.arm.num_joints
    dt = plan.scenario.time_step_s
    status_sub = builder.AddNamedSystem(
        "status_subscriber",
        LcmSubscriberSystem.Make(
            driver.status_channel, driver.status_type, lcm, use_cpp_serializer=True
        ),
    )
    receiver = builder.AddNamedSystem("status_receiver", driver.status_receiver(n))
    builder.Connect(status_sub.get_output_port(), receiver.get_input_port())
    state = builder.AddNamedSystem("estimated_state", Multiplexer([n, n]))
    builder.Connect(receiver.GetOutputPort("position_measured"), state.get_input_port(0))
    builder.Connect(receiver.GetOutputPort(driver.velocity_output), state.get_input_port(1))
    status_py = builder.AddNamedSystem(
        "status_checks", LcmSubscriberSystem.Make(driver.status_channel, driver.status_type, lcm)
    )
    ft_sub = builder.AddNamedSystem(
        "sensor_subscriber", LcmSubscriberSystem.Make(FT_CHANNEL, lcmt_force_torque, lcm)
    )
    ft = builder.AddNamedSystem("force_torque_receiver", ForceTorqueReceiver())
    builder.Connect(ft_sub.get_output_port(), ft.message_input)

    def connect_torque(torque: OutputPort) -> HardwareGuard:
        control = plan.control_models
        lo, hi = workspace_box(plan)
        guard = builder.AddNamedSystem(
            "hardware_guard",
            HardwareGuard(
                control_plant=plan.control_plant,
                tip_frame=control.tip_frame,
                sensor_frame=control.sensor_frame,
                tool_mass_kg=control.tool_mass_kg,
                force_limit_n=plan.scenario.safety_force_n,
                box_lo_W=lo,
                box_hi_W=hi,
                status_type=driver.status_type,
                status_timeout_s=driver.status_period_s + TIMEOUT_PERIODS * dt,
                sensor_timeout_s=FT_PERIOD_S + TIMEOUT_PERIODS * dt,
                period=dt,
                offset=UPDATE_PHASE * dt,
            ),
        )
        builder.Connect(torque, guard.torque_input)
        builder.Connect(state.get_output_port(), guard.state_input)
        builder.Connect(ft.wrench_output, guard.wrench_input)
        builder.Connect(status_py.get_output_port(), guard.status_input)
        builder.Connect(ft.time_output, guard.sensor_time_input)
        sender = builder.AddNamedSystem("command_sender", driver.command_sender(n))
        builder.Connect(guard.torque_output, sender.GetInputPort("torque"))
        if driver.arm == "iiwa":  # the command answers the status of this time
            builder.Connect(receiver.GetOutputPort("time_measured"), sender.GetInputPort("time"))
        publisher = builder.AddNamedSystem(
            "command_publisher",
            LcmPublisherSystem.Make(
                driver.command_channel,
                driver.command_type,
                lcm,
                publish_period=dt,
                publish_offset=PUBLISH_PHASE * dt,
                use_cpp_serializer=True,
            ),
        )
        builder.Connect(sender.get_output_port(), publisher.get_input_port())
        return guard

    return state.get_output_port(), ft.wrench_output, connect_torque


def add_stand_in(
    builder: DiagramBuilder, plan: Plan, lcm: LcmInterfaceSystem, driver: RobotDriver
) -> StandInHandles:
    """The robot, its driver and its F/T sensor, simulated, over `lcm` (module
    docstring). The arm starts at the plan's start posture."""
    n = plan.cell.arm.num_joints
    plant, _, models, sensor = add_station_plant(builder, plan, "robot_wrist_sensor")
    plant.SetDefaultPositions(models.arm, plan.q_start)
    state = plant.get_state_output_port(models.arm)
    command_sub = builder.AddNamedSystem(
        "robot_command_subscriber",
        LcmSubscriberSystem.Make(
            driver.command_channel, driver.command_type, lcm, use_cpp_serializer=True
        ),
    )
    # the driver: the command plus the arm's gravity, as the KUKA cabinet and libfranka's
    # torque control add it
    if driver.arm == "iiwa":
        receiver = builder.AddNamedSystem(
            "robot_command_receiver", IiwaCommandReceiver(n, IiwaControlMode.kTorqueOnly)
        )
    else:
        receiver = builder.AddNamedSystem(
            "robot_command_receiver", PandaCommandReceiver(n, PandaControlMode.kTorque)
        )
    gravity = builder.AddNamedSystem(
        "robot_gravity_compensation",
        InverseDynamics(
            plan.control_plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation
        ),
    )
    builder.Connect(state, gravity.get_input_port_estimated_state())
    actuation = builder.AddNamedSystem("robot_actuation", Adder(2, n))
    builder.Connect(receiver.GetOutputPort("torque"), actuation.get_input_port(0))
    builder.Connect(gravity.get_output_port_generalized_force(), actuation.get_input_port(1))
    split = builder.AddNamedSystem("robot_state_split", Demultiplexer([n, n]))
    builder.Connect(state, split.get_input_port())
    builder.Connect(split.get_output_port(0), receiver.GetInputPort("position_measured"))
    senders = _iiwa_status if driver.arm == "iiwa" else _panda_status
    status = senders(builder, plan, plant, models, driver, receiver, actuation, split)
    builder.Connect(
        command_sub.get_output_port(), receiver.GetInputPort(driver.command_message_input)
    )
    status_pub = builder.AddNamedSystem(
        "robot_status_publisher",
        LcmPublisherSystem.Make(
            driver.status_channel,
            driver.status_type,
            lcm,
            publish_period=driver.status_period_s,
            use_cpp_serializer=True,
        ),
    )
    builder.Connect(status.get_output_port(), status_pub.get_input_port())
    ft = builder.AddNamedSystem("robot_force_torque_sender", ForceTorqueSender())
    builder.Connect(sensor.wrench_output, ft.wrench_input)
    ft_pub = builder.AddNamedSystem(
        "robot_force_torque_publisher",
        LcmPublisherSystem.Make(FT_CHANNEL, lcmt_force_torque, lcm, publish_period=FT_PERIOD_S),
    )
    builder.Connect(ft.message_output, ft_pub.get_input_port())
    return StandInHandles(plant=plant, models=models, publishers=(status_pub, ft_pub))


def _iiwa_status(builder, plan, plant, models, driver, receiver, actuation, split):
    """The iiwa driver's side of the stand-in: the torque limited, the status sender fed
    (the external torque filtered as the driver filters it); returns the sender."""
    n = plan.cell.arm.num_joints
    # Drake's SimIiwaDriver in torque-only mode, but for its external torque's 10 ms
    # low-pass filter, here in discrete time: that filter's continuous state made
    # the whole diagram integrate, and look for witness functions, at each of the
    # simulator's steps (five a control period, LCM's messages adding them)
    limits = effort_limits(plan.control_plant)
    limiter = builder.AddNamedSystem("robot_torque_limiter", Saturation(-limits, limits))
    builder.Connect(actuation.get_output_port(), limiter.get_input_port())
    builder.Connect(limiter.get_output_port(), plant.get_actuation_input_port(models.arm))
    a = float(np.exp(-driver.status_period_s / IIWA_EXTERNAL_TORQUE_FILTER_S))
    external = builder.AddNamedSystem(
        "robot_external_torque_filter",
        LinearSystem(
            A=a * np.eye(n),
            B=(1.0 - a) * np.eye(n),
            C=np.eye(n),
            D=np.zeros((n, n)),
            time_period=driver.status_period_s,
        ),
    )
    builder.Connect(
        plant.get_generalized_contact_forces_output_port(models.arm),
        external.get_input_port(),
    )
    status = builder.AddNamedSystem("robot_status_sender", IiwaStatusSender(n))
    for name in ("position_commanded", "position_measured"):
        builder.Connect(split.get_output_port(0), status.GetInputPort(name))
    builder.Connect(split.get_output_port(1), status.GetInputPort("velocity_estimated"))
    for name in ("torque_commanded", "torque_measured"):
        builder.Connect(limiter.get_output_port(), status.GetInputPort(name))
    builder.Connect(external.get_output_port(), status.GetInputPort("torque_external"))
    return status


def _panda_status(builder, plan, plant, models, driver, receiver, actuation, split):
    """The Panda driver's side of the stand-in: the status sender fed as libfranka fills
    its state; returns the sender."""
    n = plan.cell.arm.num_joints
    builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port(models.arm))
    status = builder.AddNamedSystem("robot_status_sender", PandaStatusSender(n))
    for name in ("position_commanded", "position_measured"):
        builder.Connect(split.get_output_port(0), status.GetInputPort(name))
    for name in ("velocity_commanded", "velocity_measured"):
        builder.Connect(split.get_output_port(1), status.GetInputPort(name))
    # libfranka's desired torque excludes gravity, its measured torque includes it
    builder.Connect(receiver.GetOutputPort("torque"), status.GetInputPort("torque_commanded"))
    builder.Connect(actuation.get_output_port(), status.GetInputPort("torque_measured"))
    return status


def build_hardware_diagram(
    plan: Plan, lcm: DrakeLcm, *, with_stand_in: bool = False, keep_force_gain: bool = False
) -> tuple[Diagram, HardwareHandles]:
    """The station of `plan` against a robot over `lcm`: the trajectory sources, the
    approach, the controller (`hardware_gains`), the guard and the logger; with
    `with_stand_in`, the stand-in robot in the same diagram, on the same bus.

    Raises:
        HardwareError: the plan's arm has no Drake driver.
    """
    driver = robot_driver(plan)
    plan = hardware_gains(plan, keep_force_gain=keep_force_gain)
    s = plan.scenario
    builder = DiagramBuilder()
    bus = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    stroke_order, touch = add_trajectory_sources(builder, plan)
    approach = builder.AddNamedSystem("approach", ApproachCommand())
    builder.Connect(touch.command_samples_output, approach.command_input)
    state, wrench, connect_torque = add_hardware_interface(builder, plan, bus, driver)
    control = plan.control_models
    controller = add_controller(builder, plan, offset=UPDATE_PHASE * s.time_step_s)
    builder.Connect(state, controller.state_input)
    builder.Connect(wrench, controller.wrench_input)
    builder.Connect(approach.command_output, controller.command_input)
    guard = connect_torque(controller.torque_output)
    logger = ForceLogger.AddToBuilder(
        builder=builder,
        state_port=state,
        wrench_port=wrench,
        contact_forces_port=None,
        contact_port=None,
        command_samples_port=approach.command_output,
        torque_port=guard.torque_output,
        control_plant=plan.control_plant,
        tip_frame=control.tip_frame,
        sensor_frame=control.sensor_frame,
        tool_mass_kg=control.tool_mass_kg,
        surface=plan.cell.surface,
        publish_period=s.time_step_s,
    )
    stand_in = add_stand_in(builder, plan, bus, driver) if with_stand_in else None
    diagram = builder.Build()
    diagram.set_name(plan.name + ("_with_stand_in" if with_stand_in else "_hardware"))
    return diagram, HardwareHandles(
        plan=plan,
        driver=driver,
        lcm=lcm,
        stroke_order=stroke_order,
        touch=touch,
        approach=approach,
        controller=controller,
        guard=guard,
        logger=logger,
        stand_in=stand_in,
    )


def build_stand_in_diagram(plan: Plan, lcm: DrakeLcm) -> tuple[Diagram, StandInHandles]:
    """The stand-in robot alone (`hcvae-hardware-sim`), on `lcm`."""
    driver = robot_driver(plan)
    builder = DiagramBuilder()
    bus = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    handles = add_stand_in(builder, plan, bus, driver)
    diagram = builder.Build()
    diagram.set_name(f"stand_in_{driver.arm}")
    return diagram, handles
