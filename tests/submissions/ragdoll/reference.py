"""The lesson's own functions: full marks."""
from lessons.ragdoll.scene import (  # noqa: F401
    angle_correction, contact_response, stick_correction, sticks_in_parallel, verlet_step)
