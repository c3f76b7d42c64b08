"""``sandbox bench pregenerated``: what a frame of pre-generated deformation costs — the blend's
throughput on a large outline, and the frame time before and after a thousand impacts (the same:
a hit changes one weight, never the work)."""
import statistics

import numpy as np

import sandbox
from sandbox.bench import figure, interleaved_seconds, median_seconds


def bench(quick=False):
    repeats = 3 if quick else 7
    frames = 20 if quick else 100
    out = []
    big = sandbox.load("pregenerated", vertices=100_000, speed=0.0, w_dent_front=0.5, w_squash=0.2)
    terms = big.p.vertices * len(big.names)
    seconds = median_seconds(lambda: [big.advance() for _ in range(frames)], repeats=repeats) / frames
    out.append(figure("blend throughput", terms / seconds / 1e6, "M terms/s",
                      f"{big.p.vertices:,} vertices × {len(big.names)} targets, one launch per frame"))
    fresh = sandbox.load("pregenerated", speed=0.0)
    crashed = sandbox.load("pregenerated", speed=0.0)
    for k in range(1000):
        crashed.slam(k % 4)
    # Interleaved, so that the shared machine's load and the order fall on both alike.
    times = interleaved_seconds({"crashed": lambda: [crashed.advance() for _ in range(frames)],
                                 "fresh": lambda: [fresh.advance() for _ in range(frames)]}, rounds=2 * repeats)
    before, after = (statistics.median(times[name]) / frames for name in ("fresh", "crashed"))
    out.append(figure("frame, no impacts", before * 1e6, "µs",
                      f"{fresh.p.vertices} vertices × {len(fresh.names)} targets: Python and one launch"))
    out.append(figure("frame after 1000 impacts", after * 1e6, "µs",
                      f"ratio {after / before:.2f}: the cost does not grow with the impacts "
                      f"(weights clamped at {np.max(crashed.weight.to_numpy()):g})"))
    return out
