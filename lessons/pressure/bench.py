"""``sandbox bench pressure``: substeps per second of balloon piles (f32, medians; the machine is
shared, so the figures are noisy). Each pile first falls for a while so that the balloons touch
and the contact passes do real work."""
import sandbox
from sandbox.bench import figure, substeps_per_second


def pile_rate(n_balloons, box_width, settle_frames, substeps, repeats):
    scene = sandbox.load("pressure", "pile", n_balloons=n_balloons, box_width=box_width)
    scene.run_unchecked(settle_frames)
    contacts = int((scene.contact_edge.to_numpy() >= 0).sum())
    return substeps_per_second(scene, substeps, repeats), contacts


def bench(quick=False):
    repeats = 3 if quick else 7
    figures = []
    lone = sandbox.load("pressure")
    figures.append(figure("default: one balloon × 64 points", substeps_per_second(lone, 400, repeats),
                          "substeps/s", "one kernel launch per substep"))
    rate, contacts = pile_rate(20, 2.4, 60, 400, repeats)
    figures.append(figure("pile: 20 balloons × 64 points, with contacts", rate, "substeps/s",
                          f"target ≥ 500; {contacts} points in contact"))
    rate, contacts = pile_rate(200, 8.0, 30, 60 if quick else 100, repeats)
    figures.append(figure("pile: 200 balloons × 64 points, with contacts", rate, "substeps/s",
                          f"target ≥ 60; {contacts} points in contact"))
    return figures
