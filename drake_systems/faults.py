"""The real cell's faults in the station diagram, from Drake's primitives: what the
controller receives from the wrist sensor, and what the motors give of its torque
(`scenario.Faults`)."""

from __future__ import annotations

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    DiscreteTimeDelay,
    Gain,
    RandomSource,
    Saturation,
)

from drake_systems.scenario import Faults
from drake_systems.signals import Wrench, size


def add_faults(builder: DiagramBuilder, *, wrench_port, torque_port, faults: Faults, dt: float):
    """The sensor's and the motors' faults between the plant and the controller; returns
    (the wrench port the controller reads, the torque port the plant is actuated by)."""
    return (
        add_sensor_faults(builder, wrench_port, faults, dt),
        add_torque_limit(builder, add_actuation_delay(builder, torque_port, faults, dt), faults),
    )


def add_actuation_delay(builder: DiagramBuilder, torque_port, faults: Faults, dt: float):
    """The torque reaching the motors `faults.actuation_delay_ms` late, in whole time
    steps (a real loop's bus and driver; the controller's DOB sees the torque it
    commanded, when it commanded it)."""
    steps = int(round(faults.actuation_delay_ms * 1e-3 / dt))
    if steps <= 0:
        return torque_port
    delay = builder.AddNamedSystem(
        "actuation_delay", DiscreteTimeDelay(dt, steps, torque_port.size())
    )
    builder.Connect(torque_port, delay.get_input_port())
    return delay.get_output_port()


def add_sensor_faults(builder: DiagramBuilder, wrench_port, faults: Faults, dt: float):
    """The wrist sensor's signal as the controller receives it under `faults`: white
    noise on each force axis, a bias along the tool axis, a delay of whole time steps;
    Drake's RandomSource, Gain, ConstantVectorSource, Adder and DiscreteTimeDelay. Returns
    the output port to read (the sensor's own where there is no sensor fault)."""
    port = wrench_port
    terms = []
    if faults.sensor_noise_n > 0:
        noise = builder.AddNamedSystem(
            "sensor_noise",
            RandomSource(RandomDistribution.kGaussian, num_outputs=6, sampling_interval_sec=dt),
        )
        rms = Wrench(np.zeros(size(Wrench)))
        rms.fx = rms.fy = rms.fz = faults.sensor_noise_n
        scale = builder.AddNamedSystem("sensor_noise_rms", Gain(rms[:]))
        builder.Connect(noise.get_output_port(0), scale.get_input_port())
        terms.append(scale.get_output_port())
    if faults.sensor_bias_n != 0:
        # the wrench is in the sensor frame, whose z is the tool axis
        offset = Wrench(np.zeros(size(Wrench)))
        offset.fz = faults.sensor_bias_n
        bias = builder.AddNamedSystem("sensor_bias", ConstantVectorSource(offset[:]))
        terms.append(bias.get_output_port())
    if terms:
        adder = builder.AddNamedSystem("sensor_faults", Adder(1 + len(terms), 6))
        for i, term in enumerate([port, *terms]):
            builder.Connect(term, adder.get_input_port(i))
        port = adder.get_output_port()
    steps = int(round(faults.sensor_delay_ms * 1e-3 / dt))
    if steps > 0:
        delay = builder.AddNamedSystem("sensor_delay", DiscreteTimeDelay(dt, steps, 6))
        builder.Connect(port, delay.get_input_port())
        port = delay.get_output_port()
    return port


def add_torque_limit(builder: DiagramBuilder, torque_port, faults: Faults):
    """The motors' torque under `faults`: a Saturation at the torque limit, which the
    controller does not know of (its DOB sees the torque it commanded)."""
    if not np.isfinite(faults.torque_limit_nm):
        return torque_port
    n = torque_port.size()
    limit = builder.AddNamedSystem(
        "torque_limit",
        Saturation(np.full(n, -faults.torque_limit_nm), np.full(n, faults.torque_limit_nm)),
    )
    builder.Connect(torque_port, limit.get_input_port())
    return limit.get_output_port()
