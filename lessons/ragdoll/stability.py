"""The ragdoll lesson's hard cases for the report's stability table.

Verlet with constraints and collisions solved by projection has no time-step limit of its own:
a projection only moves points back to where they are allowed, so huge speeds, big time steps,
extreme mass ratios, a tiny ragdoll, joints crushed at once and a single iteration all stay
stable. What they cost is accuracy — joints stretched after the projection, particles inside
surfaces — which is what the bounds measure.
"""
import numpy as np

from sandbox.report import HardCase


def _depth_in_radii(scene):
    """Deepest penetration of the run's last frame, in units of the smallest particle radius,
    or infinity if any particle left the box (tunnelled)."""
    x = scene.state()["x"]
    inside = (np.abs(x[:, 0]) <= scene.p.box_width / 2 + 1e-9).all() and (x[:, 1] >= -1e-9).all()
    return scene.metrics()["penetration.max"] / scene.bodies.radius.min() if inside else np.inf


def _joint_error(scene):
    return scene.metrics()["constraint.max_rel_error"]


def cases(quick=False):
    frames = 30 if quick else 90
    out = []
    for solver in ("jacobi", "gauss_seidel"):
        for speed in (50.0, 200.0):
            out.append(HardCase(solver, f"thrown at {speed:g} m/s into a wall", "thrown",
                                dict(solver=solver, speed=speed), frames, "stable",
                                "projection onto the half-planes: no tunnelling at any speed",
                                error=_depth_in_radii, error_name="penetration.max / radius", bound=1.0))
        out.append(HardCase(solver, "100× smaller (1.7 cm, radii 0.25 mm) thrown at 50 m/s", "thrown",
                            dict(solver=solver, scale=0.000125), frames, "stable",
                            "projection works at any size: a joint of 1.5 mm keeps its length, a disc of "
                            "0.25 mm moving 83 mm a substep does not tunnel",
                            error=_depth_in_radii, error_name="penetration.max / radius", bound=1.0))
        out.append(HardCase(solver, "every joint crushed to a fifth of its length at once", "default",
                            dict(solver=solver, min_stretch=0.2, max_stretch=0.2), frames, "stable",
                            "the projections pull the points in; Verlet turns that into a velocity the next "
                            "projections take back",
                            error=_joint_error, error_name="constraint.max_rel_error", bound=0.05))
        out.append(HardCase(solver, "head 1000× heavier than a hand", "heavy_head", dict(solver=solver),
                            frames, "stable", "inverse-mass weighting puts the corrections on the hands",
                            error=_joint_error, error_name="constraint.max_rel_error", bound=0.05))
        out.append(HardCase(solver, "one substep of dt = 1/30 s per frame", "default",
                            dict(solver=solver, dt=1 / 30, substeps=1), frames, "stable",
                            "no dt limit: projections only remove stretch",
                            error=_joint_error, error_name="constraint.max_rel_error", bound=0.1))
        out.append(HardCase(solver, "a single iteration per substep", "default",
                            dict(solver=solver, iterations=1), frames, "stable",
                            "any iteration count converges over the substeps",
                            error=_joint_error, error_name="constraint.max_rel_error", bound=0.05))
    return out
