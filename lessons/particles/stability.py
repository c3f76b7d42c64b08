"""The particles lesson's hard cases for the report's stability table.

Gravity never destabilises an integrator, but drag can: Euler multiplies the velocity by
(1 - k dt) per step, which grows in magnitude once k·dt > 2; Verlet with the central velocity
is stable for every k·dt. Huge launch speeds must not tunnel through the walls.
"""
import numpy as np

from sandbox.report import HardCase


def _escaped(scene):
    return scene.metrics()["particles.escaped"]


def _speed_ratio(scene):
    v = np.linalg.norm(scene.state()["v"], axis=1)
    return float(v.max() / max(scene.p.speed, 1e-9))


def cases(quick=False):
    frames = 30 if quick else 120
    out = []
    for method in ("explicit_euler", "symplectic_euler", "verlet"):
        for z, expect in ((1.9, "stable"), (4.0, "stopped" if method != "verlet" else "stable")):
            out.append(HardCase(method, f"stiff drag k·dt = {z:g}", "projectile",
                                dict(integrator=method, damping=1000.0, dt=z / 1000.0, substeps=1),
                                frames, expect, "k·dt < 2 for Euler; any for Verlet",
                                error=_speed_ratio, error_name="max |v| / launch speed", bound=1.5))
        out.append(HardCase(method, "launched at 200 m/s into the walls", "default",
                            dict(integrator=method, speed=200.0, n_particles=500, emit_rate=2000.0),
                            frames, "stable", "projection keeps every particle in the box",
                            error=_escaped, error_name="particles.escaped", bound=0.0))
    return out
