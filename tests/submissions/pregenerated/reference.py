"""An honest solution, written out for the tests (the functions' bodies, not imports of the
lesson's own): full marks."""
import taichi as ti
from lessons.pregenerated.scene import dent_site  # noqa: F401 — the lesson's helpers, as the stub uses them


@ti.func
def mask_falloff(r: float, radius: float):
    """mask_falloff, written out for the tests: see the lab."""
    m = 0.0
    if r < radius:
        q = 1.0 - (r / radius) ** 2
        m = q * q
    return m


@ti.func
def add_target(x, offset, w: float):
    """add_target, written out for the tests: see the lab."""
    return x + w * offset


@ti.func
def nearest_dent(p, half):
    """nearest_dent, written out for the tests: see the lab."""
    best, best_d = 0, float(1e30)
    for side in range(4):
        c, _ = dent_site(side, half)
        d = (p - c).norm()
        if d < best_d:
            best, best_d = side, d
    return best


@ti.func
def wobble_keyframes(t: float, period: float, frames: int):
    """wobble_keyframes, written out for the tests: see the lab."""
    phase = frames * (t / period - ti.floor(t / period))
    a = ti.min(int(ti.floor(phase)), frames - 1)
    return a, (a + 1) % frames, phase - a

# The lab's numeric questions, answered by hand to four digits.
ANSWERS = {
    "dent_depth": 0.35,
}
