"""Signal arithmetic whose outputs depend on their inputs only."""

from __future__ import annotations

from collections.abc import Sequence

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_aob.errors import InvalidParameterError


@TemplateSystem.define("SignedSum_", T_list=[float, AutoDiffXd])
def SignedSum_(T):
    class Impl(LeafSystem_[T]):
        """``y = sum_i signs[i] u_i``: Drake's ``Adder`` (with ``Gain`` for a minus sign),
        whose output depends on its inputs alone.

        Drake's C++ ``Adder`` and ``Gain`` declare their outputs on every source, time
        included: each stage of the arm's integrator then invalidates them, and with them
        every sampled output downstream (the supervisor's command, the held joint torque),
        which are computed again at each stage for the same value. This sum is cached from one
        change of its inputs to the next.

        Input ports:   u0, u1, ... (one per sign, each of ``size``)
        Output ports:  sum (``size``)
        State:         none

        Args:
            signs: +1 or -1 for each input.
            size: the inputs' and output's size.
        """

        def _construct(self, signs: Sequence[float], size: int = 1, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            if not signs or any(sign not in (1, -1) for sign in signs):
                raise InvalidParameterError("signs", list(signs), "a non-empty list of +1 or -1")
            self.signs = tuple(float(sign) for sign in signs)
            self.size = size
            self._inputs = [
                self.DeclareVectorInputPort(f"u{index}", size) for index in range(len(signs))
            ]
            self.DeclareVectorOutputPort(
                "sum",
                size,
                self._calc_sum,
                prerequisites_of_calc={port.ticket() for port in self._inputs},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.signs, other.size, converter=converter)

        def _calc_sum(self, context, output):
            total = self.signs[0] * self._inputs[0].Eval(context)
            for sign, port in zip(self.signs[1:], self._inputs[1:], strict=True):
                total = total + sign * port.Eval(context)
            output.SetFromVector(total)

    return Impl


SignedSum = SignedSum_[None]
