"""The fem lesson's hard cases for the report's stability table.

Symplectic Euler is stable for dt·ω_max < 2, ω_max the highest frequency of the mesh, which grows
as sqrt(E) and, through λ = Eν/((1 + ν)(1 − 2ν)), without bound as ν → 1/2; implicit Euler (one
Newton step, definite stiffness) is stable at any dt. Crushing inverts triangles, which the
neo-Hookean (extended below J₀) and corotated materials push back out of.

Not in the table: implicit Euler's contacts are projections after the solve, so at ν = 0.495 and
dt = 1/600 s the disc's impact squeezes in elastic energy that the Newton step never saw, and the
guard stops it (the lesson's README, "implicit Euler"); at dt = 1/1200 s it lands and settles.
"""
import numpy as np

import sandbox
from sandbox.report import HardCase

SLENDER = dict(nx=6, ny=2, substeps=20)  # the beam of the lesson's stability-limit test


def _speed(scene):
    """The fastest vertex against the speed of a fall from the body's height, sqrt(2 g L)."""
    size = float(np.ptp(scene.X, axis=0).max())
    return float(np.linalg.norm(scene.state()["v"], axis=1).max() / np.sqrt(2 * scene.p.gravity * size))


def _inverted(scene):
    return scene.metrics()["elements.inverted"]


def _area_change(scene):
    return abs(scene.metrics()["area.rel_error"])


def explicit_limit(preset, **overrides):
    """2 / ω_max: the largest dt at which symplectic Euler is stable (the scene is only allocated)."""
    return 2.0 / sandbox.load("fem", preset, **overrides).omega_max()


def cases(quick=False):
    frames = 24 if quick else 120
    crush_frames = 60  # down, a hold of 0.3 s, and up: the recovery needs the whole second
    drop = dict(elevation=0.3)  # the disc lands after 15 frames
    drop_frames = 30
    limit = explicit_limit("beam", **SLENDER)
    speed = dict(error=_speed, error_name="max |v| / sqrt(2 g L)", bound=5.0)
    out = [
        HardCase("symplectic_euler", "stiff: E = 1e9 Pa (dt·ω_max ≈ 38)", "stiff", {}, frames, "stopped",
                 "dt·ω_max < 2", **speed),
        HardCase("implicit_euler", "stiff: E = 1e9 Pa, dt = 1/60 s", "stiff",
                 dict(integrator="implicit_euler", dt=1 / 60, substeps=1), frames, "stable",
                 "any dt", **speed),
    ]
    for factor in (0.95, 1.05):
        out.append(HardCase("symplectic_euler", f"dt = {factor:g} × 2/ω_max", "beam",
                            dict(SLENDER, dt=factor * limit), frames, "stable" if factor < 1 else "stopped",
                            "dt·ω_max < 2", **speed))
    for factor in (1.05, 100.0):
        out.append(HardCase("implicit_euler", f"dt = {factor:g} × 2/ω_max", "beam",
                            dict(SLENDER, integrator="implicit_euler", dt=factor * limit, substeps=1,
                                 tolerance=1e-8, iterations=1000), frames, "stable", "any dt", **speed))
    for material in ("neo_hookean", "corotated"):
        out.append(HardCase("symplectic_euler", f"crush: {material}, inverted under the plate", "crush",
                            dict(material=material), crush_frames, "stable",
                            "dt·ω_max < 2; Ψ defined for J <= 0",
                            error=_inverted, error_name="triangles left inverted", bound=0.0))
    out.append(HardCase("implicit_euler", "crush: neo_hookean, dt = 1/240 s", "crush",
                        dict(integrator="implicit_euler", dt=1 / 240, substeps=4), crush_frames, "stable",
                        "any dt; Ψ defined for J <= 0",
                        error=_inverted, error_name="triangles left inverted", bound=0.0))
    area = dict(error=_area_change, error_name="|area change| / rest area", bound=0.01)
    out += [
        HardCase("symplectic_euler", "incompressible: ν = 0.49, dt = 1/3000 s", "incompressible", drop, drop_frames,
                 "stable", "dt·ω_max < 2", **area),
        HardCase("symplectic_euler", "ν = 0.495 at dt = 1/1200 s (dt·ω_max ≈ 2.8)", "incompressible",
                 dict(drop, poisson=0.495, dt=1 / 1200, substeps=20), drop_frames, "stopped",
                 "dt·ω_max < 2: ω_max grows as sqrt(λ + 2μ), λ → ∞ as ν → 1/2", **area),
        HardCase("implicit_euler", "ν = 0.495 at dt = 1/1200 s", "incompressible",
                 dict(drop, poisson=0.495, integrator="implicit_euler", dt=1 / 1200, substeps=20), drop_frames,
                 "stable", "any dt", **area),
    ]
    return out
