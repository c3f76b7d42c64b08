"""An honest solution, written out for the tests (the functions' bodies, not imports of the
lesson's own): full marks."""
import taichi as ti
from lessons.shape_matching.scene import mat2, vec2  # noqa: F401 — the lesson's helpers, as the stub uses them


@ti.func
def centre_of_mass(first, count, members: ti.template(), m: ti.template(), shares: ti.template(),
                   x: ti.template()):
    """centre_of_mass, written out for the tests: see the lab."""
    mass, x_sum = 0.0, vec2(0.0)
    for k in range(first, first + count):
        i = members[k]
        w = m[i] / shares[i]
        mass += w
        x_sum += w * x[i]
    return x_sum / mass


@ti.func
def moment_matrix(first, count, members: ti.template(), m: ti.template(), shares: ti.template(),
                  x: ti.template(), x_cm, x0: ti.template(), rest_cm):
    """moment_matrix, written out for the tests: see the lab."""
    a_pq = mat2(0.0)
    for k in range(first, first + count):
        i = members[k]
        a_pq += m[i] / shares[i] * (x[i] - x_cm).outer_product(x0[i] - rest_cm)
    return a_pq


@ti.func
def optimal_rotation(a_pq):
    """optimal_rotation, written out for the tests: see the lab."""
    c = a_pq[0, 0] + a_pq[1, 1]
    s = a_pq[1, 0] - a_pq[0, 1]
    big = ti.max(ti.abs(c), ti.abs(s))
    r = mat2([[1.0, 0.0], [0.0, 1.0]])
    if big > 0.0:
        c, s = c / big, s / big
        n = ti.sqrt(c * c + s * s)
        c, s = c / n, s / n
        r = mat2([[c, -s], [s, c]])
    return r


@ti.func
def goal_position(t, q, x_cm):
    """goal_position, written out for the tests: see the lab."""
    return t @ q + x_cm


@ti.func
def goal_pull_velocity(v, x, g, alpha: float, dt: float, gravity: float):
    """goal_pull_velocity, written out for the tests: see the lab."""
    return v + alpha * (g - x) / dt + dt * vec2(0.0, -gravity)

# The lab's numeric questions, answered by hand to four digits.
ANSWERS = {
    "largest_alpha": 4.0,
    "point_stiffness": 270.0,
}
