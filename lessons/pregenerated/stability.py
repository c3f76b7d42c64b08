"""The pregenerated lesson's hard cases for the report's stability table.

Nothing here has a time step to cross: the path is closed-form, so a car at 1000 m/s or a frame of
10 s cannot tunnel through a wall, and the weights are clamped, so no pile of impacts can push a
shape past what was authored. Every case is "stable", and that is the point of the comparison
with the other lessons.
"""
import numpy as np

from sandbox.report import HardCase


def _outside(scene):
    """How far (m) the rest outline — the game's collision shape — lies outside the arena."""
    outline = scene.world(np.repeat(scene.rest.to_numpy()[None], scene.p.cars, axis=0)).reshape(-1, 2)
    w, h = scene.p.arena_width / 2, scene.p.arena_height
    return float(max(np.abs(outline[:, 0]).max() - w, -outline[:, 1].min(), outline[:, 1].max() - h, 0.0))


def _beyond_authored(scene):
    """How far (m) any vertex lies beyond the sum of every target's full offset."""
    most = np.linalg.norm(scene.offsets.to_numpy(), axis=2).sum(axis=0)
    moved = np.linalg.norm(scene.x_local.to_numpy() - scene.rest.to_numpy()[None], axis=2)
    return float(max((moved - most[None]).max(), 0.0))


def cases(quick=False):
    frames = 30 if quick else 120
    return [
        HardCase("closed-form path", "1000 m/s into the walls", "default", dict(speed=1000.0), frames,
                 "stable", "no time step: every wall hit is counted, none crossed",
                 error=_outside, error_name="outline outside the arena (m)", bound=1e-9),
        HardCase("closed-form path", "10 s per frame", "default", dict(dt=10.0), frames,
                 "stable", "no time step: every wall hit is counted, none crossed",
                 error=_outside, error_name="outline outside the arena (m)", bound=1e-9),
        HardCase("clamped weights", "every weight 1, 1000 m/s, a full dent per hit", "default",
                 dict(speed=1000.0, damage_per_hit=1.0, wobble=1.0,
                      **{f"w_{n}": 1.0 for n in ("dent_front", "dent_rear", "dent_left", "dent_right", "squash", "bend")}),
                 frames, "stable", "weights clamped at 1: never past the authored shapes",
                 error=_beyond_authored, error_name="beyond the authored offsets (m)", bound=1e-9),
    ]
