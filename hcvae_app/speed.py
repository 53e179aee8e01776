"""The machine's speed reference: every real-time factor the benches report is given
against the plant alone, measured in the same run."""

from __future__ import annotations

import time


def plant_alone_rtf(solver: str = "tamsi", seconds: float = 1.0, cell=None) -> float:
    """The machine's reference: the plant alone, the pen pressed 0.2 mm into the work
    piece's centre by Drake's C++ JointStiffnessController (no Python per step). `cell`:
    the arm and work piece (`station.Cell`; None: the shipped arm6 on the plate)."""
    import numpy as np
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.controllers import JointStiffnessController
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_systems.reach import solve_tip_ik
    from drake_systems.station import add_station_models, make_control_plant, shipped_cell

    cell = shipped_cell() if cell is None else cell
    cplant, cmodels = make_control_plant("pen", cell)
    normal = cell.surface.frames(np.zeros((1, 2)))[0, :, 2]
    centre = cell.surface.point(np.zeros((1, 2)), -2e-4)[0]
    q = solve_tip_ik(cplant, cmodels.tip_frame, centre, cell.q_seed, axis_W=-normal)
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=1e-3, contact_model="hydroelastic", discrete_contact_approximation=solver
    )
    plant, _ = AddMultibodyPlant(config, builder)
    models = add_station_models(plant, "pen", cell=cell)
    plant.Finalize()
    plant.SetDefaultPositions(models.arm, q)
    n = len(q)
    ctl = builder.AddSystem(JointStiffnessController(plant, np.full(n, 300.0), np.full(n, 10.0)))
    builder.Connect(plant.get_state_output_port(), ctl.get_input_port_estimated_state())
    builder.Connect(ctl.get_output_port_actuation(), plant.get_actuation_input_port())
    desired = builder.AddSystem(ConstantVectorSource(np.concatenate((q, np.zeros(n)))))
    builder.Connect(desired.get_output_port(), ctl.get_input_port_desired_state())
    sim = Simulator(builder.Build())
    sim.AdvanceTo(0.2)
    t0 = time.perf_counter()
    sim.AdvanceTo(0.2 + seconds)
    return seconds / (time.perf_counter() - t0)
