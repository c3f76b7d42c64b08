"""``sandbox bench shape_matching``: the pile (200 bodies × 64 points, with body-body collisions)
in substeps per second, the cost of each of its three kernels, and the same bodies without contacts
(one launch per frame). The bench runs in f32; figures are medians, the machine is shared."""
import sandbox
from sandbox.bench import figure, median_seconds, substeps_per_second


def kernel_times(scene, repeats):
    """Median µs of each kernel of one contact substep of ``scene``."""
    t = scene.time
    parts = {
        "step the bodies (match + pull)": lambda: scene.step_bodies(0, 1, scene.x_pred, scene.v_pred),
        "sort into cells": lambda: scene.sort(scene.x_pred),
        "collide bodies": lambda: scene.collide(t),
        "whole substep": lambda: scene.substep_with_contacts(0, t),
    }
    return {name: median_seconds(fn, repeats=repeats) * 1e6 for name, fn in parts.items()}


def bench(quick=False):
    repeats = 3 if quick else 7
    pile = sandbox.load("shape_matching", "pile")
    pile.run_unchecked(10 if quick else 30)  # compiled, and the bodies in contact
    points = pile.n_points
    sps = substeps_per_second(pile, substeps=100 if quick else 300, repeats=repeats)
    figures = [
        figure("pile: 200 bodies × 64 points, contacts", sps, "substeps/s", "target ≥ 300 on 2 cores"),
        figure("pile: point updates", sps * points, "points·substeps/s"),
    ]
    for name, us in kernel_times(pile, repeats).items():
        figures.append(figure(f"pile: {name}", us, "µs"))
    free = sandbox.load("shape_matching", "pile", collisions=False)
    free.run_unchecked(1)
    figures.append(figure("pile without contacts (a frame per launch)",
                          substeps_per_second(free, substeps=100 if quick else 300, repeats=repeats),
                          "substeps/s"))
    return figures
