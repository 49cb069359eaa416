"""Meshcat drawing of the tissue surface (the arm is drawn by Drake's default visualizer)."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Rgba
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

#: Size of the drawn tissue block, m (its top face is the surface).
BLOCK_SIZE = (0.12, 0.12, 0.04)


class TissueSurfaceVisualizer(LeafSystem):
    """Draws the tissue as a block whose top face follows the surface height, at 30 Hz.

    Input ports:   surface_state [z_s; z_s'] (m, m/s)
    Output ports:  none
    State:         none

    Args:
        meshcat: the Meshcat instance.
        tip_xy: horizontal centre of the block, m.
    """

    def __init__(self, meshcat, tip_xy) -> None:
        super().__init__()
        self._meshcat = meshcat
        self._xy = np.asarray(tip_xy, dtype=float)
        self._surface_state = self.DeclareVectorInputPort("surface_state", 2)
        self.DeclarePeriodicPublishEvent(1.0 / 30.0, 0.0, self._publish)
        meshcat.SetObject("tissue", Box(*BLOCK_SIZE), Rgba(0.85, 0.45, 0.45, 0.8))

    def _publish(self, context) -> None:
        height = self._surface_state.Eval(context)[0]
        centre = [self._xy[0], self._xy[1], height - BLOCK_SIZE[2] / 2]
        self._meshcat.SetTransform("tissue", RigidTransform(centre), context.get_time())
