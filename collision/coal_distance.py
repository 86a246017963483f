"""δ_i with Coal: the spindle axis against each leg's axis, placed by Pinocchio.

The spindle's collision body in the URDF runs from its back end S = O' − l·w (the ``spindle``
frame) to the tool point P; leg i's axis runs from B_i (the ``leg{i}_cylinder`` frame) to A_i
(the ``leg{i}_rod`` frame), a length that changes with the stroke. Coal gets both as radius-0
capsules (segments) placed from the reference model's frames, so its distance is the exact
distance δ_i between the axes; the leg capsule's length is set to q_i for each configuration.
This is the reference the vectorised analytic segment distance is tested against.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from powerhead.kinematics.reference import ReferenceModel
from powerhead.robot import urdf_writer as w
from powerhead.types import FloatArray


class CoalDelta:
    """Coal distances between the spindle axis and the three leg axes of a reference model."""

    def __init__(self, ref: ReferenceModel) -> None:
        self.ref = ref
        head = ref.head
        self.spindle_length = head.e + head.l
        self.spindle = coal.Capsule(0.0, self.spindle_length)
        self.legs = [coal.Capsule(0.0, 1.0) for _ in range(3)]
        model = ref.model
        self.frame_spindle = model.getFrameId(w.SPINDLE_LINK)
        self.frame_cylinders = [model.getFrameId(w.cylinder_link(i)) for i in (1, 2, 3)]
        self.request = coal.DistanceRequest()

    def delta(self, configuration: FloatArray) -> FloatArray:
        """δ_i (3,) in m for one Pinocchio configuration of the reference model."""
        ref = self.ref
        pin.forwardKinematics(ref.model, ref.data, configuration)
        pin.updateFramePlacements(ref.model, ref.data)
        spindle = ref.data.oMf[self.frame_spindle]
        # A capsule's axis is its local z, centred on its origin.
        t_spindle = coal.Transform3s(
            spindle.rotation,
            spindle.translation + spindle.rotation[:, 2] * (0.5 * self.spindle_length),
        )
        out = np.empty(3)
        for i in range(3):
            q_i = float(configuration[ref.idx_p[i]])
            leg = self.legs[i]
            leg.halfLength = 0.5 * q_i
            cyl = ref.data.oMf[self.frame_cylinders[i]]
            t_leg = coal.Transform3s(
                cyl.rotation, cyl.translation + cyl.rotation[:, 2] * (0.5 * q_i)
            )
            result = coal.DistanceResult()
            out[i] = coal.distance(self.spindle, t_spindle, leg, t_leg, self.request, result)
        return out
