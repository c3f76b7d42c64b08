"""The shape_matching lesson's hard cases for the report's stability table.

Held to fixed goals the pull is the map e' = (1 − α) e + u, u' = u − α e (e = x − g, u = dt v),
whose eigenvalues lie on the unit circle for α <= 4: no dt limit for rigid, linear (β blend) or
quadratic goals (the lesson's README). So every mode is run with α = 0.1 and 1 at dt = 10⁻⁴,
10⁻² and 1 s, and the `extreme` starts (scrambled, collapsed onto a line or a point, mirrored) at
dt = 0.05 s and 1 s: stable, R a rotation, nothing NaN; the squashed box recovers within 1 %.

Two cases lie outside the guarantee, and the guard stops them: area-preserving goals (Â = A/√det A
is no least-squares fit: a shrinking body's goal swells), and undamped degenerate starts. The
analysis holds the goals fixed, but a cloud collapsed onto a point or mirrored passes through
A_pq ≈ 0, where R jumps; each jump kicks the points, and without damping nothing takes that energy
out again (at α = 1, dt = 10⁻⁴ s the collapsed and mirrored bodies stray 5–25× their size from their
rest shapes within 1–6 s). The `extreme` rows start the same way but in the box, whose inelastic
contacts take that energy out, damped or not.
"""
import math

import numpy as np

from sandbox.report import HardCase

#: No gravity, boundaries or contacts: the pull alone, from the scrambled starts.
FREE = dict(layout="scrambled", gravity=0.0, ground=False, walls=False, collisions=False)
MODES = {"rigid": dict(mode="rigid"), "linear (β = 0.5)": dict(mode="linear", beta=0.5),
         "quadratic (β = 0.5)": dict(mode="quadratic", beta=0.5)}


def _shape_error(scene):
    """shape.rest_rms_error: the RMS distance from each body's rest shape, rigidly fitted, relative
    to its size; infinite where some R is not a rotation or anything is NaN."""
    m = scene.metrics()
    if not np.all(np.isfinite(scene.state()["x"])) or not m["rotation.max_error"] < 1e-9:
        return math.inf
    return m["shape.rest_rms_error"]


SHAPE = dict(error=_shape_error, error_name="rest-shape RMS error (∞ if R is no rotation)")


def cases(quick=False):
    frames = 24 if quick else 120
    # Contacts cost two more launches a substep: the quick sweep drops the bodies through each other.
    contacts = dict(collisions=False) if quick else {}
    out = []
    for method, mode in MODES.items():
        for alpha in (0.1, 1.0):
            for dt in (1e-4, 1e-2, 1.0):
                # At dt = 1 s the bodies land flattened (they sag g dt²/α, far more than their size): stable,
                # not accurate.
                case = f"drop: α = {alpha:g}, dt = {dt:g} s" + (", lands flat" if dt == 1.0 else "")
                out.append(HardCase(method, case, "default",
                                    dict(mode, **contacts, alpha=alpha, dt=dt, substeps=100 if dt < 1e-3 else 10,
                                         preserve_area=False),
                                    frames, "stable", "none: |λ| = 1 for α <= 4, whatever dt", bound=1.0, **SHAPE))
    out += [
        HardCase("all modes", "extreme: scrambled, collapsed, mirrored; α = 1, dt = 0.05 s", "extreme", {}, frames,
                 "stable", "none: |λ| = 1 for α <= 4, whatever dt", bound=1.0, **SHAPE),
        HardCase("all modes", "extreme at dt = 1 s", "extreme", dict(dt=1.0), frames, "stable",
                 "none: |λ| = 1 for α <= 4, whatever dt", bound=1.0, **SHAPE),
        HardCase("all modes", "extreme, undamped", "extreme", dict(damping=0.0), frames, "stable",
                 "none: |λ| = 1 for α <= 4, whatever dt", bound=1.0, **SHAPE),
        HardCase("linear (β = 0.3)", "squash: pressed to 40 %, released", "squash", {}, 150, "stable",
                 "none; recovers to within 1 % RMS", bound=0.01, **SHAPE),
        HardCase("linear, area kept", "scrambled, area kept: Â = A/√det A is no least-squares fit; α = 1, β = 0.9",
                 "default", dict(FREE, mode="linear", preserve_area=True, alpha=1.0, beta=0.9, substeps=30), frames,
                 "stopped",
                 "no guarantee: Â is no least-squares fit, the goal of a shrinking body swells", bound=1.0, **SHAPE),
        HardCase("rigid", "scrambled, undamped, α = 1, dt = 1e-4 s: R jumps where A_pq ≈ 0", "default",
                 dict(FREE, mode="rigid", alpha=1.0, dt=1e-4, substeps=100, damping=0.0), frames, "stopped",
                 "the guarantee holds the goals fixed; R jumps where A_pq ≈ 0 (collapsed, mirrored), and without "
                 "damping the kicks add up", bound=1.0, **SHAPE),
    ]
    if not quick:  # 200 bodies × 64 points, 20 substeps of three launches a frame
        out.append(HardCase("linear (β = 0.3)", "pile: 200 boxes into a box", "pile", {}, frames, "stable",
                            "none: |λ| = 1 for α <= 4, whatever dt", bound=1.0, **SHAPE))
    return out
