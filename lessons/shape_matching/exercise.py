"""Lab exercises for the shape_matching lesson: write these five functions.

Each has the signature of the lesson's own function in ``lessons/shape_matching/formulas.py``; keep
the ``@ti.func`` decorators and return what the docstrings say. Together they are one step of
Müller et al.'s meshless deformations: per cluster the centre of mass and A_pq, the rotation R
that best maps the rest shape onto the points, the goals g = R q + x_cm, and the pull of every
point towards its goal. Check your work with

    sandbox grade shape_matching exercise.py                              # unit checks, then scenes
    sandbox render shape_matching --with exercise.py                      # dropped shapes, your way
    sandbox render shape_matching --scene extreme --with exercise.py      # scrambled and mirrored

Write ``float``, ``vec2`` and ``mat2`` (below), never ``ti.f32``: the grader runs in f64. LAB.md
has the tasks.
"""
import taichi as ti

import sandbox
from sandbox.exercise import todo

mat2 = sandbox.mat2
vec2 = sandbox.vec2


@ti.func
def centre_of_mass(first, count, members: ti.template(), m: ti.template(), shares: ti.template(),
                   x: ti.template()):
    """Exercise 1. The centre of mass of one cluster: its points are i = members[k] for
    k = first, …, first + count − 1, and a point in n_i = shares[i] clusters weighs
    w_i = m_i / n_i in each (so that a point is not counted n_i times over):

        x_cm = Σ w_i x_i / Σ w_i

    The lesson calls it with the velocities v for x, too: that is the cluster's v_cm.
    Returns a vec2."""
    todo("the weighted mean of the cluster's points, each weighing m / shares (a point shared by n clusters "
         "counts 1/n in each)")
    return vec2(0.0)


@ti.func
def moment_matrix(first, count, members: ti.template(), m: ti.template(), shares: ti.template(),
                  x: ti.template(), x_cm, x0: ti.template(), rest_cm):
    """Exercise 2. The moment matrix of the cluster (its points and weights w_i as in
    centre_of_mass), with the current offsets p_i = x_i − x_cm and the rest offsets
    q_i = x0_i − x0_cm (x0_cm = rest_cm):

        A_pq = Σ w_i p_i q_iᵀ

    (p qᵀ is the outer product: a mat2 with entry [r, c] = p[r] q[c]). Returns a mat2."""
    todo("the cluster's moment matrix: a weighted sum of outer products of current and rest offsets from the "
         "centres, p first, then q")
    return mat2(0.0)


@ti.func
def optimal_rotation(a_pq):
    """Exercise 3. The rotation R that maximises tr(Rᵀ A_pq), i.e. best maps the rest offsets q
    onto the current p: the rotation factor of the polar decomposition A_pq = R S. In 2D it is
    closed form,

        R = [[c, −s], [s, c]],   (c, s) ∝ (A00 + A11, A10 − A01),   c² + s² = 1,

    and always a proper rotation (det R = +1), also where det A_pq < 0 (a mirrored cloud: the
    polar factor would be a reflection, and the body would flip inside out). A_pq = 0 (every point
    on one spot) has no best rotation: return the identity then. Returns a mat2 (rows listed)."""
    todo("the 2D polar decomposition: the rotation angle from the antisymmetric and symmetric parts of A; "
         "identity when both vanish")
    return mat2([[1.0, 0.0], [0.0, 1.0]])


@ti.func
def goal_position(t, q, x_cm):
    """Exercise 4. The goal of a point with rest offset q in a cluster whose goal matrix is T
    (R for rigid goals, β A + (1 − β) R for linear ones):

        g = T q + x_cm

    The rest shape, rotated (and deformed) by T and placed at the cluster's centre of mass.
    Returns a vec2."""
    todo("the rest offset mapped by the goal matrix, placed at the current centre of mass")
    return q


@ti.func
def goal_pull_velocity(v, x, g, alpha: float, dt: float, gravity: float):
    """Exercise 5. The new velocity of a point at x with velocity v and goal g: the shape-matching
    pull (Müller et al.'s eq. 3) plus gravity, pointing down:

        v' = v + α (g − x) / dt + dt (0, −gravity)

    With x' = x + dt v' a point at rest moves exactly the fraction α of the way to its goal in one
    step, whatever dt. Returns a vec2."""
    todo("the pull towards the goal is a velocity change over one step (divided by dt), plus gravity's dt·g")
    return v

# The lab's numeric questions (LAB.md): replace each None by your number. The grader compares
# each with the value the lesson computes (within ±2% unless the line says otherwise).
ANSWERS = {
    "largest_alpha":    None,  # the largest α with the pull's eigenvalues on the unit circle, task 5
    "point_stiffness":  None,  # a point's stiffness α m / dt² in the default scene, task 5 (N/m)
}
