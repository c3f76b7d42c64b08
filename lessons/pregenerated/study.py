"""Study: how many keyframes a wobble loop needs — the loop's error against the motion it samples.

The jelly's keyframes sample one continuous authored motion, the offset
d(φ) = A (sin φ s² + cos φ x s/(2h_x), -cos φ s/2) at φ = 2π t/T, and the loop interpolates them
linearly. Linear interpolation of a smooth motion errs by about (2π/F)²/8 of its amplitude, so the
error falls as F⁻² while the blend's work (and the memory of the library) grows as F.
"""
import numpy as np

from sandbox.study import Case, Study

AMPLITUDE = 0.2
PERIOD = 1.2
VERTICES = 20_000  # enough that a frame's cost is the blend's, not the kernel launch's (2,000 quick)
SAMPLES = 256      # steps of one period at which the loop is compared: every keyframe and midpoint for F <= 128


def continuous_wobble(rest, half, amplitude, phase):
    """The motion the keyframes sample, x_rest + d(φ), in NumPy (the oracle)."""
    s = (rest[:, 1] + half[1]) / (2 * half[1])
    d = np.stack([np.sin(phase) * s * s + np.cos(phase) * rest[:, 0] * s / (2 * half[0]),
                  -0.5 * np.cos(phase) * s], axis=1)
    return rest + amplitude * d


def loop_error(scene, case):
    """The largest distance of any vertex from the continuous motion over one period (m)."""
    rest = scene.rest.to_numpy().astype(np.float64)
    no_hits = np.zeros((scene.p.cars, 4), dtype=np.int32)
    worst = 0.0
    for t in np.linspace(0.0, PERIOD, SAMPLES + 1):
        scene.blend(t, no_hits)
        exact = continuous_wobble(rest, scene.half, AMPLITUDE, 2 * np.pi * t / PERIOD)
        worst = max(worst, float(np.linalg.norm(scene.x_local.to_numpy()[0] - exact, axis=1).max()))
    return worst


def study(quick=False):
    frames = [2, 4, 8, 16, 32] if quick else [2, 4, 8, 16, 32, 64]
    vertices = 2_000 if quick else VERTICES
    cases = [Case("keyframed loop", "wobble_frames", f,
                  dict(targets="wobble", wobble_frames=f, wobble_amplitude=AMPLITUDE, wobble_period=PERIOD,
                       vertices=vertices),
                  frames=10 if quick else 60, preset="jelly")
             for f in frames]
    return Study(
        lesson="pregenerated",
        title="pregenerated: keyframes of the wobble loop against the motion they sample",
        error_measure=(f"the largest distance (m) of any of the jelly's {vertices:,} vertices from the continuous "
                       f"authored wobble (amplitude {AMPLITUDE} m), at {SAMPLES} evenly spaced times of one period."),
        cases=cases,
        error=loop_error,
        notes=["Linear interpolation between keyframes: the error falls as F⁻² (about (2π/F)²/8 of the amplitude), "
               "the work per frame grows as F."])
