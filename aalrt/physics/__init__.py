"""The vehicle's physics, one force per module: running and grade resistance
(:mod:`~aalrt.physics.resistance`), adhesion (:mod:`~aalrt.physics.adhesion`), tractive and
braking effort and the regeneration efficiency (:mod:`~aalrt.physics.traction`), the split of
braking between electric and friction brakes (:mod:`~aalrt.physics.blending`).
"""

from . import adhesion, blending, resistance, traction

__all__ = [
    "adhesion",
    "blending",
    "resistance",
    "traction",
]
