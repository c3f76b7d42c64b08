"""The springs lesson's hard cases for the report's stability table.

One undamped spring on both sides of each integrator's limit dt·ω (2 for symplectic Euler and
Verlet, 2√2 for RK4, none for implicit Euler, never stable for explicit Euler); the stiff cloth
(dt·ω_max ≈ 6.6, where Gershgorin's bound says 10.2), which every explicit method must be stopped
on and implicit Euler must carry; a spring of near-zero rest length (10⁻⁶ m) stretched 10⁴-fold,
whose ends pass through each other (d = 0) every half period; and the jelly crushed flat, slowly and by a disc slamming down at 20 m/s, whose
cells invert but whose springs must stay finite. (The lesson has one mass for all points, so
there is no mass-ratio case beyond the pins, which are infinitely heavy.)
"""
import math

import numpy as np

from sandbox.report import HardCase

OMEGA_ONE = math.sqrt(100.0 * 2 / 0.01)  # one spring of the chain preset between two free points


def _energy_ratio(scene):
    """energy.total at the end over its first value: bounded for a stable method."""
    return scene.metrics()["energy.total"] / scene.reference_energy


def _max_strain(scene):
    return scene.metrics()["constraint.max_rel_error"]


def _largest_displacement(scene):
    return float(np.abs(scene.state()["x"] - scene.network.points).max())


def cases(quick=False):
    frames = 20 if quick else 100  # of 100 substeps each
    out = []
    for method, stable_z, unstable_z, limit in (("explicit_euler", None, 0.3, "none: energy × (1 + z²) a step"),
                                                ("symplectic_euler", 1.9, 2.1, "dt·ω < 2"),
                                                ("verlet", 1.9, 2.1, "dt·ω < 2"),
                                                ("rk4", 2.7, 2.9, "dt·ω < 2√2 ≈ 2.83"),
                                                ("implicit_euler", 100.0, None, "every dt")):
        for z, expect in ((stable_z, "stable"), (unstable_z, "stopped")):
            if z is not None:
                out.append(HardCase(method, f"one spring, dt·ω = {z:g}", "chain",
                                    dict(nx=2, pin="none", integrator=method, dt=z / OMEGA_ONE, substeps=100,
                                         cg_tolerance=1e-10),
                                    frames if method != "implicit_euler" else frames // 10, expect, limit,
                                    error=_energy_ratio, error_name="E / E0", bound=60.0))
    for method in ("explicit_euler", "symplectic_euler", "verlet", "rk4"):
        out.append(HardCase(method, "stiff cloth, dt·ω_max ≈ 6.6", "stiff", dict(integrator=method), 10 if quick else 30,
                            "stopped", "dt·ω_max < 2 (2.83 for RK4)", error=_max_strain, error_name="max strain",
                            bound=1.0))
    out.append(HardCase("implicit_euler", "stiff cloth, dt·ω_max ≈ 6.6", "stiff",
                        dict(integrator="implicit_euler", nx=16, ny=16, spacing=1 / 15),  # same k_s/m: same dt·ω
                        5 if quick else 10, "stable", "every dt", error=_max_strain, error_name="max strain",
                        bound=0.5))
    for method in ("explicit_euler", "symplectic_euler", "verlet", "rk4", "implicit_euler"):
        out.append(HardCase(method, "rest length 10⁻⁶ m, ends pass through d = 0", "chain",
                            dict(nx=2, pin="none", spacing=1e-6, amplitude=0.01, integrator=method), frames,
                            "stopped" if method == "explicit_euler" else "stable",
                            "none: energy × (1 + z²) a step" if method == "explicit_euler" else "dt·ω = 0.14 < 2",
                            error=_energy_ratio, error_name="E / E0", bound=60.0))
    for method, speed in (("symplectic_euler", 1.0), ("symplectic_euler", 20.0), ("verlet", 20.0)):
        out.append(HardCase(method, f"jelly crushed flat by a disc at {speed:g} m/s (cells invert)", "inversion",
                            dict(integrator=method, obstacle_speed=speed), 40 if quick else 90, "stable",
                            "dt·ω_max ≈ 0.58 < 2", error=_largest_displacement, error_name="largest displacement (m)",
                            bound=5.0))
    return out
