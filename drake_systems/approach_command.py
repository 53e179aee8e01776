"""ApproachCommand: the command a real arm follows, its approach from where it stands
prepended."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_systems.command_samples import CommandSamples, with_approach


class ApproachCommand(LeafSystem):
    """The touch's command, delayed by an approach from the measured tip position.

    .. pydrake_system::

        name: ApproachCommand
        input_ports:
        - command_samples
        output_ports:
        - command_samples

    Its numeric parameter is (p0_W [m], the approach's duration [s]): where the arm's
    first status puts the tip, set in the Context before the run starts
    (`set_approach`); a zero duration passes the command through. The output is
    `command_samples.with_approach` of the input (cached: computed again only when the
    input or the parameter changes).
    """

    def __init__(self):
        super().__init__()
        self._param = self.DeclareNumericParameter(BasicVector(np.zeros(4)))
        self.command_input = self.DeclareAbstractInputPort(
            "command_samples", AbstractValue.Make(CommandSamples.empty())
        )
        # cached on the input and the parameter alone (by default an output is also
        # computed again at every new time)
        self.command_output = self.DeclareAbstractOutputPort(
            "command_samples",
            lambda: AbstractValue.Make(CommandSamples.empty()),
            self._calc,
            prerequisites_of_calc={
                self.input_port_ticket(self.command_input.get_index()),
                self.all_parameters_ticket(),
            },
        )

    def set_approach(self, context, p0_W, duration_s: float) -> None:
        context.get_mutable_numeric_parameter(self._param).SetFromVector(
            np.r_[np.asarray(p0_W, dtype=float), float(duration_s)]
        )

    def approach_s(self, context) -> float:
        return float(context.get_numeric_parameter(self._param).get_value()[3])

    def _calc(self, context, output):
        p = context.get_numeric_parameter(self._param).get_value()
        output.set_value(with_approach(self.command_input.Eval(context), p[:3], float(p[3])))
