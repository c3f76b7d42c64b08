"""The pressure lesson's hard cases for the report's stability table.

Symplectic Euler is stable for dt·ω_max <= √(4 - 2γ dt) on the stiffest mode, whose ω the scene
bounds by ω² <= (4 (k_s + k_bend) + P + k_contact)/m as a first test and, where that fails,
estimates by Lanczos steps on the shell and its gas (see Pressure.stability_limit). The labels give
the estimate where the bound is not tight. The crush presses a balloon flat between plates,
where only the gas, P = nRT/A, keeps the area from vanishing; slammed shut at 5 m/s the points
sink v √(m/k_contact) = 0.8 cm into the plates, less than an edge (2.7 cm), and the shell neither
folds nor nears the floor of P. Faster still it folds: at 8 m/s for a moment, at 12 m/s it turns
inside out, A falls to the floor, P = nRT/A soars and the run blows up — the guard stops it, and
its message puts that P (the pressure at the smallest area of the run) into ω: dt·ω ≈ 60.
"""
import sandbox
from sandbox.report import HardCase


def _energy_growth(scene):
    """(E(T) - E(0)) / E_scale of the finished run, E(0) from the same scene freshly loaded."""
    start = sandbox.load("pressure", scene.preset, **scene.p.as_dict())
    return (scene.metrics()["energy.total"] - start.metrics()["energy.total"]) / start.energy_scale()


def _area_shrink(scene):
    """A0 / area.min: how many times smaller than its rest area the smallest balloon is."""
    return scene.rest_area / scene.metrics()["area.min"]


def cases(quick=False):
    frames = 30 if quick else 90
    return [
        HardCase("symplectic_euler", "hard: k_s = 1e5 N/m, nRT = 500 J, dt·ω_max = 2.23", "hard", {},
                 frames, "stopped", "dt·ω_max <= √(4 - 2γdt) = 1.95"),
        HardCase("symplectic_euler", "hard at dt = 1/6000 s, dt·ω_max = 1.49", "hard",
                 dict(dt=1 / 6000, substeps=100), frames, "stable", "dt·ω_max <= √(4 - 2γdt) = 1.97",
                 error=_energy_growth, error_name="energy growth / E_scale", bound=0.01),
        HardCase("symplectic_euler", "hard nearer the limit: dt = 1/5400 s, dt·ω_max = 1.65", "hard",
                 dict(dt=1 / 5400, substeps=90), frames, "stable", "dt·ω_max <= √(4 - 2γdt) = 1.96",
                 error=_energy_growth, error_name="energy growth / E_scale", bound=0.01),
        HardCase("symplectic_euler", "contact 50× stiffer: k_contact = 1e5 N/m, dt·ω = 3.9 on landing",
                 "default", dict(k_contact=1e5), frames, "stopped", "dt·ω <= √(4 - 2γdt) = 1.83"),
        HardCase("symplectic_euler", "crush: plates closed to a zero gap", "crush", {},
                 60 if quick else 120, "stable", "P = nRT/A grows as A falls: A stays > 0",
                 error=_area_shrink, error_name="A0 / area.min", bound=1e3),
        HardCase("symplectic_euler", "plates slam shut at 5 m/s, 17× the crush",
                 "crush", dict(plate_speed=5.0), frames, "stable",
                 "dt·ω = 1.18 <= 1.83: the limit does not depend on speed", error=_area_shrink,
                 error_name="A0 / area.min", bound=1e3),
        HardCase("symplectic_euler", "plates slam shut at 12 m/s: the shell turns inside out",
                 "crush", dict(plate_speed=12.0), frames, "stopped",
                 "dt·ω <= 1.83 with P = nRT/A at the smallest area"),
    ]
