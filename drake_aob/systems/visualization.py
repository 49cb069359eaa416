"""Meshcat drawing of the tissue surface (the arm is drawn by Drake's default visualizer)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import Box, Rgba, Shape
from pydrake.geometry import Cylinder as CylinderGeometry
from pydrake.geometry import Sphere as SphereGeometry
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from drake_aob.systems.surface_contact import SURFACE_POSE_SIZE
from drake_aob.tissue.surfaces import Cylinder, Sphere, SurfaceShape

#: Size of the drawn tissue block, m (its top face is the surface); a cylinder is drawn as long.
BLOCK_SIZE = (0.12, 0.12, 0.04)
#: Colour of the drawn tissue.
TISSUE_COLOUR = Rgba(0.85, 0.45, 0.45, 0.8)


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
        meshcat.SetObject("tissue", Box(*BLOCK_SIZE), TISSUE_COLOUR)

    def _publish(self, context) -> None:
        height = self._surface_state.Eval(context)[0]
        centre = [self._xy[0], self._xy[1], height - BLOCK_SIZE[2] / 2]
        self._meshcat.SetTransform("tissue", RigidTransform(centre), context.get_time())


def surface_drawing(shape: SurfaceShape) -> tuple[Shape, RigidTransform]:
    """The geometry G drawn for ``shape`` and its pose ``X_SG`` in the surface frame S.

    A sphere or a cylinder is the shape itself (its centre or axis one radius below So, the
    cylinder's axis along x_S); a plane is a block whose top face is the plane.
    """
    if isinstance(shape, Sphere):
        return SphereGeometry(shape.radius), RigidTransform([0.0, 0.0, -shape.radius])
    if isinstance(shape, Cylinder):
        # Drake's cylinder lies along its own z axis: turned onto x_S.
        return CylinderGeometry(shape.radius, BLOCK_SIZE[0]), RigidTransform(
            RotationMatrix.MakeYRotation(math.pi / 2.0), [0.0, 0.0, -shape.radius]
        )
    return Box(*BLOCK_SIZE), RigidTransform([0.0, 0.0, -BLOCK_SIZE[2] / 2.0])


class SurfaceShapeVisualizer(LeafSystem):
    """Draws a 3-D tissue surface (plane, sphere or cylinder) in its moving, tilting pose, at
    30 Hz and on a forced publish: the drawing G at ``X_WG = X_WS(t) X_SG``
    (:func:`surface_drawing`).

    Input ports:   surface_pose (see :class:`~drake_aob.systems.surface_contact.SurfacePoseSource`)
    Output ports:  none
    State:         none

    Args:
        meshcat: the Meshcat instance.
        shape: the surface's shape in its frame S.
    """

    def __init__(self, meshcat, shape: SurfaceShape) -> None:
        super().__init__()
        self._meshcat = meshcat
        geometry, self._X_SG = surface_drawing(shape)
        self._surface_pose = self.DeclareVectorInputPort("surface_pose", SURFACE_POSE_SIZE)
        self.DeclarePeriodicPublishEvent(1.0 / 30.0, 0.0, self._publish)
        # And on demand: a Diagram's ForcedPublish draws the surface where it is.
        self.DeclareForcedPublishEvent(self._publish)
        meshcat.SetObject("tissue", geometry, TISSUE_COLOUR)

    def _publish(self, context) -> None:
        pose = self._surface_pose.Eval(context)
        X_WS = RigidTransform(RotationMatrix(pose[3:12].reshape(3, 3)), pose[0:3])
        self._meshcat.SetTransform("tissue", X_WS @ self._X_SG, context.get_time())
