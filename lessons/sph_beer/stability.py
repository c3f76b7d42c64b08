"""The sph_beer lesson's hard cases for the report's stability table.

WCSPH is explicit: a sound wave must not cross more than a fraction of a kernel radius per step,
dt (c + v_max)/h <= 0.4 (Becker & Teschner), with c = c_s (ρ/ρ0)³ the Tait sound speed, so a
compressed start is stiffer still. The bound is a conservative one: the dam break at a fixed dt
(on the 400 particles of the quick cases) still runs at 1.2 h/c_s and blows up at 1.6 h/c_s in
the first frame, so the cases sit well on either side of it, at 0.3 and 3.2 h/c_s.

The position-based solvers project positions onto the density constraints (or relax them, ddr)
instead of integrating a stiff force: they stay stable at any substep, even one per frame, and the
projection onto the glass keeps every particle in it however hard it is shaken.
"""
import numpy as np

import sandbox
from sandbox.report import HardCase

from .scene import CFL_LIMIT


def _escaped(scene):
    """Particles outside the glass; infinite if any position is not finite."""
    if not np.isfinite(scene.state()["x"]).all():
        return float("inf")
    return scene.metrics()["particles.escaped"]


def _compression(scene):
    """density.mean_rel_error, infinite if a particle left the glass or a position is not finite."""
    return scene.metrics()["density.mean_rel_error"] if _escaped(scene) == 0 else float("inf")


def _cfl_dt(preset, n_particles, courant):
    """The fixed substep at Courant number ``courant`` for the sound speed at rest: courant h/c_s."""
    scene = sandbox.load("sph_beer", preset, n_particles=n_particles)
    return courant * scene.support / scene.p.sound_speed


def cases(quick=False):
    n_dam, dam_frames = (400, 20) if quick else (1800, 60)
    out = []
    for courant, expect in ((3.2, "stopped"), (0.3, "stable")):
        dt = _cfl_dt("dam_break", n_dam, courant)
        out.append(HardCase("wcsph", f"dam break at fixed dt = {courant:g} h/c_s", "dam_break",
                            dict(n_particles=n_dam, adaptive=False, dt=dt), dam_frames, expect,
                            f"dt (c + v_max)/h <= {CFL_LIMIT}", error=_compression,
                            error_name="density.mean_rel_error", bound=0.05))
    out.append(HardCase("wcsph", "dam break, CFL-adaptive dt (λ = 0.4)", "dam_break",
                        dict(n_particles=n_dam), dam_frames, "stable", f"dt = λ h/(c + v_max), λ = {CFL_LIMIT}",
                        error=_compression, error_name="density.mean_rel_error", bound=0.05))
    out.append(HardCase("wcsph", "started at 3× ρ0", "compressed",
                        dict(n_particles=600) if quick else {}, 4 if quick else 15, "stable",
                        "adaptive dt follows c = c_s (ρ/ρ0)³: 27× c_s at the start",
                        error=_escaped, error_name="particles.escaped", bound=0.0))
    shake = dict(n_particles=1000, bubbles=0) if quick else {}
    shake_frames = 12 if quick else 90
    out.append(HardCase("pbf_gs", "shaken ±0.9 rad every 1.5 s", "shake", shake, shake_frames, "stable",
                        "projection onto the glass: nothing leaves", error=_escaped,
                        error_name="particles.escaped", bound=0.0))
    for solver in ("pbf", "pbf_gs", "ddr"):
        out.append(HardCase(solver, "shaken at one 1/30 s substep a frame", "shake",
                            dict(shake, solver=solver, substeps=1), shake_frames, "stable",
                            "position projection: no step limit", error=_escaped,
                            error_name="particles.escaped", bound=0.0))
    return out
