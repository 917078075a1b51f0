"""The gripper's layout that the sim and the robot description share (SI units).

The sim (vel_gripper_sim) builds the fingers in its plane from these, and
vel_gripper_description renders the URDF from the same numbers, so the two cannot drift.
The fingers' own dimensions come from the model's ``FingerGeometry``; these are the parts
the model does not know. Imports nothing.
"""

from __future__ import annotations

#: Default gap between the two fingers' inner (contact) faces (m): the sim's
#: ``opening_m`` and the URDF's mount spacing.
DEFAULT_OPENING_M = 0.06
#: Half-thickness of the palm between the finger mounts (m): the sim's palm segment has
#: this radius about y = 0, thin, so an object pressed against it stops at the palm face.
PALM_RADIUS_M = 1e-3
