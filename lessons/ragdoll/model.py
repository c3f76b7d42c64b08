"""The bodies of the lesson as NumPy tables: the lecture's ragdoll, a rope, and a crowd of ragdolls.

Everything here is plain data, built before any Taichi array is allocated: particles (position,
mass, radius), distance constraints (two particles and a [min, max] distance) and angle
constraints (three particles and a [min, max] angle at the middle one), grouped into bodies.
"""
import math
from dataclasses import dataclass

import numpy as np

from sandbox import ParamError

# The slide's NewParticle(x, y, mass, radius): screen coordinates, y pointing down.
LETTERS = "abcdefghijk"
SLIDE_PARTICLES = (
    ("head", 100, 25, 1, 10),      # a
    ("hand", 50, 50, 1, 3),        # b
    ("elbow", 75, 50, 1, 2),       # c
    ("shoulder", 100, 50, 1, 2),   # d
    ("elbow", 125, 50, 1, 2),      # e
    ("hand", 150, 50, 1, 3),       # f
    ("hip", 100, 100, 1, 2),       # g
    ("knee", 90, 125, 1, 2),       # h
    ("knee", 110, 125, 1, 2),      # i
    ("foot", 80, 150, 1, 4),       # j
    ("foot", 120, 150, 1, 4),      # k
)
# The slide's NewJoint calls: head–shoulder, the arms, shoulder–hip, the legs.
SLIDE_JOINTS = ("ad", "bc", "cd", "de", "ef", "dg", "gh", "gi", "hj", "ik")
# Chains of three points whose middle angle stays within angle_limit of its rest angle: the neck,
# the line of the shoulders, the elbows, the hips and the knees. (The slides give no list; these
# are the joints of the figure that are straight at rest, angle π, or nearly so: the hips, whose
# legs the figure spreads by 0.38 rad.)
ANGLE_CHAINS = ("adg", "cde", "bcd", "def", "dgh", "dgi", "ghj", "gik")
HEAD, HANDS = 0, (1, 5)

CROWD_SPACING = (1.8, 2.2)  # metres between neighbouring ragdolls of a crowd, x and y


@dataclass
class Bodies:
    """Particles, constraints and their grouping into independent bodies (ragdolls or a rope)."""
    x: np.ndarray              # (N, 2) initial positions (m)
    v: np.ndarray              # (N, 2) initial velocities (m/s)
    mass: np.ndarray           # (N,) kg
    inv_mass: np.ndarray       # (N,) 1/kg; 0 pins a particle
    radius: np.ndarray         # (N,) m
    body_start: np.ndarray     # (B + 1,) particles of body b: body_start[b] .. body_start[b+1]-1
    sticks: np.ndarray         # (S, 2) particle pairs
    stick_limits: np.ndarray   # (S, 2) [d_min, d_max] (m)
    rest: np.ndarray           # (S,) rest length: the initial distance (m)
    stick_start: np.ndarray    # (B + 1,) sticks of each body
    chains: np.ndarray         # (A, 3) particle triples i–j–k, angle at j
    chain_limits: np.ndarray   # (A, 5) [θ_min, θ_max] (rad) and their angle_cone
    chain_start: np.ndarray    # (B + 1,) chains of each body

    @property
    def n_bodies(self):
        return len(self.body_start) - 1


def parse_joints(text):
    """'a-k,b-f' -> [(0, 10), (1, 5)]: extra joints between the slide's particles a..k."""
    joints = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        ends = item.split("-")
        if len(ends) != 2 or not all(len(e) == 1 and e in LETTERS for e in ends):
            raise ParamError(f"extra_joints={text!r}: {item!r} is not of the form p-q with p, q "
                             f"among the slide's particles {', '.join(LETTERS)}")
        if ends[0] == ends[1]:
            raise ParamError(f"extra_joints={text!r}: {item!r} joins particle {ends[0]} to itself; "
                             "a joint needs two different particles")
        joints.append((LETTERS.index(ends[0]), LETTERS.index(ends[1])))
    return joints


def parse_obstacles(text):
    """'x,y,r;x,y,r' -> (K, 3) array of circular obstacles (m); r must be > 0."""
    rows = []
    for item in filter(None, (s.strip() for s in text.split(";"))):
        try:
            row = [float(t) for t in item.split(",")]
        except ValueError:
            row = []
        if len(row) != 3 or not all(math.isfinite(t) for t in row) or row[2] <= 0:
            raise ParamError(f"obstacles={text!r}: {item!r} is not 'x,y,r' with finite numbers and r > 0 (m)")
        rows.append(row)
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def slide_ragdoll(scale, mass, head_mass):
    """The lecture's 11 particles in metres, y up, centred on x = 0 with the feet's soles at y = 0;
    returns positions (11, 2), masses and radii."""
    table = np.array([row[1:] for row in SLIDE_PARTICLES], dtype=np.float64)
    x = np.stack([table[:, 0] - 100.0, -table[:, 1]], axis=1) * scale
    radius = table[:, 3] * scale
    x[:, 1] -= (x[:, 1] - radius).min()
    masses = table[:, 2] * mass
    masses[HEAD] = head_mass
    return x, masses, radius


def ragdoll_tables(p):
    """One ragdoll's particles and constraints (local indices)."""
    x, m, r = slide_ragdoll(p.scale, p.mass, p.head_mass)
    c, s = math.cos(p.tilt), math.sin(p.tilt)
    x = x @ np.array([[c, s], [-s, c]])           # counter-clockwise by tilt, then lifted to y >= 0
    x[:, 1] -= (x[:, 1] - r).min()
    pairs = [(LETTERS.index(s[0]), LETTERS.index(s[1])) for s in SLIDE_JOINTS] + parse_joints(p.extra_joints)
    chains = [tuple(LETTERS.index(c) for c in chain) for chain in ANGLE_CHAINS] if p.angle_constraints else []
    return x, m, r, pairs, chains


def rope_tables(p):
    """A horizontal chain of p.links links of p.link_length from (start_x, start_y), no angles."""
    n = p.links + 1
    x = np.stack([p.start_x + p.link_length * np.arange(n), np.full(n, p.start_y)], axis=1)
    return x, np.full(n, p.mass), np.full(n, p.rope_radius), [(i, i + 1) for i in range(p.links)], []


def build_bodies(p, seed):
    """The bodies of parameters ``p``: one rope, or ``p.ragdolls`` ragdolls in a grid whose first
    (bottom-left) member stands with its soles at (start_x, start_y)."""
    if p.body == "rope":
        x, m, r, pairs, chains = rope_tables(p)
        offsets = np.zeros((1, 2))
    else:
        x, m, r, pairs, chains = ragdoll_tables(p)
        x = x + [p.start_x, p.start_y]
        cols = math.ceil(math.sqrt(p.ragdolls))
        k = np.arange(p.ragdolls)
        offsets = np.stack([k % cols, k // cols], axis=1) * CROWD_SPACING
    nb, n1 = len(offsets), len(x)
    xs = (x[None] + offsets[:, None]).reshape(-1, 2)
    v0 = np.array([math.cos(p.launch_angle), math.sin(p.launch_angle)]) * p.speed
    if p.jitter > 0:
        jitter = np.random.default_rng(seed).uniform(-p.jitter, p.jitter, (nb, 2))
    else:
        jitter = np.zeros((nb, 2))
    vs = np.repeat(v0 + jitter, n1, axis=0)
    masses = np.tile(m, nb)
    inv = 1.0 / masses
    if p.body == "rope" and p.pin:
        inv[0] = 0.0
        vs[0] = 0.0
    pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    rest = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    chains = np.array(chains, dtype=np.int64).reshape(-1, 3)
    base = np.arange(nb) * n1
    sticks = (pairs[None] + base[:, None, None]).reshape(-1, 2)
    rest = np.tile(rest, nb)
    alpha = p.angle_limit
    rest_angle = np.array([chain_angle(x[i], x[j], x[k]) for i, j, k in chains])
    return Bodies(
        x=xs, v=vs, mass=masses, inv_mass=inv, radius=np.tile(r, nb),
        body_start=np.arange(nb + 1) * n1,
        sticks=sticks, rest=rest,
        stick_limits=np.stack([p.min_stretch * rest, p.max_stretch * rest], axis=1),
        stick_start=np.arange(nb + 1) * len(pairs),
        chains=(chains[None] + base[:, None, None]).reshape(-1, 3),
        chain_limits=np.tile([[t - alpha, t + alpha, *angle_cone(t - alpha, t + alpha)] for t in rest_angle],
                             (nb, 1)).reshape(-1, 5),
        chain_start=np.arange(nb + 1) * len(chains))


def chain_angle(xi, xj, xk):
    """The angle at j from xi - xj counter-clockwise to xk - xj, in [0, 2π) (as the kernels)."""
    u, w = xi - xj, xk - xj
    return math.atan2(u[0] * w[1] - u[1] * w[0], u @ w) % (2 * math.pi)


def angle_cone(theta_min, theta_max):
    """(cos θ_c, sin θ_c, cos h) of the range [θ_min, θ_max]: its centre θ_c and half-width h."""
    centre, half = 0.5 * (theta_min + theta_max), 0.5 * (theta_max - theta_min)
    return math.cos(centre), math.sin(centre), math.cos(half)


def incidence(n, constraints):
    """For each particle, the (constraint, slot) pairs that name it, in constraint order, as CSR:
    start (n + 1,) and entries (K, 2). The Jacobi solver gathers its candidates through this."""
    count, slots = constraints.shape
    c, slot = np.repeat(np.arange(count), slots), np.tile(np.arange(slots), count)
    owner = constraints.reshape(-1)
    order = np.argsort(owner, kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.add.at(start, owner + 1, 1)
    return np.cumsum(start), np.stack([c[order], slot[order]], axis=1)


def mirror_partner():
    """Index of each slide particle's mirror image across the ragdoll's axis (x = 0)."""
    x, _, _ = slide_ragdoll(1.0, 1.0, 1.0)
    return np.array([int(np.argmin(np.linalg.norm(x - [-xi, yi], axis=1))) for xi, yi in x])
