"""The physiological-motion disturbance: where the tissue surface is."""

from __future__ import annotations

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_aob.motion import SurfaceMotion


# float and AutoDiffXd only: the arithmetic is not symbolic (Expression is not offered).
@TemplateSystem.define("DisturbanceSource_", T_list=[float, AutoDiffXd])
def DisturbanceSource_(T):
    class Impl(LeafSystem_[T]):
        """Height of the tissue's rest surface: nominal height plus a physiological motion.

        Input ports:   none
        Output ports:  surface_state [z_s; z_s'] (m, m/s)
        State:         none (a function of time)

        Args:
            motion: a :class:`~drake_aob.motion.SurfaceMotion` (static, breathing, heart,
                recorded).
            nominal_height: surface height at t = 0, m.
        """

        def _construct(self, motion: SurfaceMotion, nominal_height: float, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self.motion = motion
            self.nominal_height = nominal_height
            self.DeclareVectorOutputPort(
                "surface_state",
                2,
                self._calc_surface_state,
                prerequisites_of_calc={self.time_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.motion, other.nominal_height, converter=converter)

        def _calc_surface_state(self, context, output):
            displacement, rate = self.motion.surface_state(context.get_time())
            output.SetAtIndex(0, self.nominal_height + displacement)
            output.SetAtIndex(1, rate)

    return Impl


DisturbanceSource = DisturbanceSource_[None]
