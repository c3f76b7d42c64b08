"""Lab exercises for the pregenerated lesson: write these four functions.

Each has the signature of the lesson's own function in ``lessons/pregenerated/scene.py``; keep the
``@ti.func`` decorator and return what the docstring says. Check your work with

    sandbox grade pregenerated exercise.py                             # unit checks, then scenes
    sandbox render pregenerated --with exercise.py                     # the car, dented by you
    sandbox render pregenerated --scene jelly --with exercise.py       # your wobble loop

Write ``float`` and ``vec2`` (below), never ``ti.f32``: the grader runs in f64. LAB.md has the tasks.
"""
import taichi as ti

import sandbox
from lessons.pregenerated.scene import dent_site  # noqa: F401  (centre and normal of a dent: for exercise 3)
from sandbox.exercise import todo

vec2 = sandbox.vec2


@ti.func
def mask_falloff(r: float, radius: float):
    """Exercise 1. The mask of a dent at a vertex at distance r from the dent's centre: 1 at the
    centre, falling smoothly to 0 at the rim r = R (its slope 0 there too), 0 beyond:

        m(r) = (1 - (r/R)²)²  for r < R,   m(r) = 0  for r >= R

    Returns a float."""
    todo("a smooth bump that is 1 at the centre and falls to 0 with zero slope at the radius, in (r/R)²")
    return r


@ti.func
def add_target(x, offset, w: float):
    """Exercise 2. One term of the blend x = x_rest + Σ_k w_k (x_k - x_rest): the library stores
    each target as its offset δ_k = x_k - x_rest, and the kernel starts from x = x_rest and adds
    the targets one by one:

        x' = x + w δ_k

    Returns a vec2."""
    todo("one weighted term of the linear blend: the rest shape moved by w times the target's offset")
    return x


@ti.func
def nearest_dent(p, half):
    """Exercise 3. The dent a hit triggers: the one whose centre is nearest the contact point p
    (body frame). The dents are 0 front, 1 rear, 2 left, 3 right; dent s has its centre c_s in
    the middle of that side of the rest bounding box, c, n = dent_site(s, half), for the half
    extents ``half``:

        s = argmin_s |p - c_s|     (the first one on a tie)

    Returns an int."""
    todo("the dent whose centre (dent_site) is closest to the contact point, over the four sides")
    return 0


@ti.func
def wobble_keyframes(t: float, period: float, frames: int):
    """Exercise 4. Where the wobble loop of F = ``frames`` keyframes and period T is at time t:

        phase = F (t/T - floor(t/T))        (0 <= phase < F)
        a = floor(phase),  b = (a + 1) mod F,  f = phase - a

    The loop shows (1 - f) of keyframe a and f of keyframe b. Keep a <= F - 1: round-off can put
    the phase on F itself. Returns (a, b, f): two ints and a float."""
    todo("a periodic loop: the phase of t in the period, scaled to the keyframes; the pair that brackets it and "
         "the fraction between")
    return 0, 0, t

# The lab's numeric questions (LAB.md): replace each None by your number. The grader compares
# each with the value the lesson computes (within ±2% unless the line says otherwise).
ANSWERS = {
    "dent_depth":  None,  # the front dent's depth at its centre, task 1 (m)
}
