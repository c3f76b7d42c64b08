"""Pre-generated deformations: "common in games (e.g. Midtown Madness). A pure design question.
Unrealistic!" (the lecture).

Nothing here is simulated. A body is an outline of N vertices with a small library of deformation
targets authored in advance (dents front, rear, left and right, a squash, a bend, the keyframes of
a wobble), and its shape in a frame is a blend of them:

    x_i = x_rest,i + Σ_k w_k (x_k,i - x_rest,i).

Each target is authored with a per-vertex mask m_k that keeps it local: x_k = x_rest + m_k D_k,
with D_k the target's raw displacement field. As games store blend shapes, the library keeps the
offsets δ_k = x_k - x_rest = m_k D_k, so that a weight 1 gives x_rest + δ_k = x_k exactly. Games drive the weights w_k by triggers: when the
body hits a wall, the dent nearest the contact point gains ``damage_per_hit`` of weight (clamped
at 1), and the wobble plays as a keyframed loop. The body's path is scripted in closed form (a
straight line reflected by the walls), not integrated: there is no integrator, no force, no mass
and no constraint, and a frame costs the same N·K blend terms however many impacts came before.

Directions in the body frame: front +x, left +y (a car seen from above; the jelly is seen from the
side, so its "left" is its top).
"""
import math

import numpy as np
import taichi as ti

import sandbox
from sandbox import Param, ParamError

vec2 = sandbox.vec2

BODIES = ("car", "jelly")
#: The library's targets; "wobble" stands for the ``wobble_frames`` keyframes of the loop.
TARGETS = ("dent_front", "dent_rear", "dent_left", "dent_right", "squash", "bend", "wobble")
DENT_FRONT, DENT_REAR, DENT_LEFT, DENT_RIGHT, SQUASH, BEND, WOBBLE = range(len(TARGETS))
#: Targets with a weight slider (the wobble frames are driven by the loop, scaled by ``wobble``).
SLIDER_TARGETS = TARGETS[:WOBBLE]
#: The arena's walls by outward normal, in the order of the hit counts.
WALLS = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))
#: (half length, half width, superellipse exponent) of each body's rest outline.
SHAPES = {"car": (2.0, 0.9, 8.0), "jelly": (0.6, 0.5, 10.0)}


# -- formulas -----------------------------------------------------------------------------------
@ti.func
def mask_falloff(r: float, radius: float):
    """m(r) = (1 - (r/R)²)² for r < R, else 0: the mask of a dent at distance r from its centre.
    m(0) = 1, and m and its slope vanish at r = R, so a dent has a smooth rim and no vertex
    beyond R moves at all."""
    m = 0.0
    if r < radius:
        q = 1.0 - (r / radius) ** 2
        m = q * q
    return m


@ti.func
def dent_site(side: int, half):
    """The centre c and outward normal n of dent ``side`` (front, rear, left, right): the middle
    of that side of the body's rest bounding box of half extents ``half``."""
    n = vec2(1.0, 0.0)
    if side == DENT_REAR:
        n = vec2(-1.0, 0.0)
    elif side == DENT_LEFT:
        n = vec2(0.0, 1.0)
    elif side == DENT_RIGHT:
        n = vec2(0.0, -1.0)
    return n * half, n


@ti.func
def nearest_dent(p, half):
    """The dent (0 front, 1 rear, 2 left, 3 right) whose centre c_s is nearest the contact point
    p (body frame): argmin_s |p - c_s|; the first one on a tie."""
    best, best_d = 0, float(1e30)
    for side in range(4):
        c, _ = dent_site(side, half)
        d = (p - c).norm()
        if d < best_d:
            best, best_d = side, d
    return best


@ti.func
def target_offset(kind: int, phase: float, p, half, depth: float, radius: float, squash: float,
                  bend: float, amplitude: float):
    """The authored mask m and raw displacement D of one target at rest vertex p; the target is
    x_k = p + m D. With s = (p.y + h_y)/(2 h_y) the height above the base (0..1):

        dent:   m = mask_falloff(|p - c|, R),  D = -depth n      (pushed in around the side's centre)
        squash: m = 1,  D = (p.x (1/(1-a) - 1), -a (p.y + h_y))   (flattened onto its base, area kept)
        bend:   m = 1,  D = (0, b (1 - (p.x/h_x)²))               (the middle pushed sideways)
        wobble: m = 1,  D = A (sin φ s² + cos φ p.x s / (2 h_x), -cos φ s / 2)   (keyframe at phase φ)
    """
    m = 1.0
    d = vec2(0.0, 0.0)
    s = (p.y + half.y) / (2.0 * half.y)
    if kind <= DENT_RIGHT:
        c, n = dent_site(kind, half)
        m = mask_falloff((p - c).norm(), radius)
        d = -depth * n
    elif kind == SQUASH:
        d = vec2(p.x * (1.0 / (1.0 - squash) - 1.0), -squash * (p.y + half.y))
    elif kind == BEND:
        d = vec2(0.0, bend * (1.0 - (p.x / half.x) ** 2))
    else:
        d = amplitude * vec2(ti.sin(phase) * s * s + ti.cos(phase) * p.x * s / (2.0 * half.x),
                             -0.5 * ti.cos(phase) * s)
    return m, d


@ti.func
def add_target(x, offset, w: float):
    """One term of the blend: x + w δ_k, with δ_k = x_k - x_rest the target's offset. Summed over
    the targets from x = x_rest it gives x_rest + Σ_k w_k (x_k - x_rest)."""
    return x + w * offset


@ti.func
def add_damage(w: float, gain: float):
    """w' = min(w + gain, 1): a hit adds ``gain`` to a dent's weight; damage never passes the
    authored target."""
    return ti.min(w + gain, 1.0)


@ti.func
def wobble_keyframes(t: float, period: float, frames: int):
    """The wobble loop at time t: keyframes a and b = (a + 1) mod F and the fraction f in [0, 1)
    between them, with phase = F (t/T - floor(t/T)), a = floor(phase), f = phase - a. The loop
    shows (1 - f) of frame a and f of frame b: linear interpolation between keyframes."""
    phase = frames * (t / period - ti.floor(t / period))
    a = ti.min(int(ti.floor(phase)), frames - 1)
    return a, (a + 1) % frames, phase - a


# -- kernels ------------------------------------------------------------------------------------
@ti.kernel
def author_targets(rest: ti.types.ndarray(), kind: ti.types.ndarray(), phase: ti.types.ndarray(),
                   mask: ti.types.ndarray(), offsets: ti.types.ndarray(), half_x: float, half_y: float,
                   depth: float, radius: float, squash: float, bend: float, amplitude: float):
    """The library, made once: the mask m_k and offset δ_k = m_k D_k of every target k at every
    vertex i."""
    for k, i in mask:
        m, d = target_offset(kind[k], phase[k], rest[i], vec2(half_x, half_y), depth, radius,
                             squash, bend, amplitude)
        mask[k, i] = m
        offsets[k, i] = m * d


# The blend's arrays, in two argument packs made once in build: the target library (rest shape,
# each target's kind and offsets δ_k,i) and the bodies' state (the sliders' weights, the damage,
# the weights, the frame's hits and contact points, the blended shapes and the term counts).
Library = ti.types.argpack(rest=ti.types.ndarray(), kind=ti.types.ndarray(), offsets=ti.types.ndarray())
Bodies = ti.types.argpack(base=ti.types.ndarray(), damage=ti.types.ndarray(), weight=ti.types.ndarray(),
                          hits=ti.types.ndarray(), contact=ti.types.ndarray(), x_local=ti.types.ndarray(),
                          terms=ti.types.ndarray())


@ti.kernel
def trigger_and_blend(lib: Library, bodies: Bodies, half_x: float, half_y: float, gain: float,
                      wobble_first: int, wobble_frames: int, wobble: float, t: float, period: float):
    """One frame: each hit adds damage to the dent nearest its contact point; the weights are the
    sliders' plus the damage (clamped to 1), and the wobble loop's two keyframes; then every
    vertex of every body is blended over all K targets."""
    half = vec2(half_x, half_y)
    n_targets = lib.offsets.shape[0]
    for b in range(bodies.weight.shape[0]):
        for wall in range(4):
            if bodies.hits[b, wall] > 0:
                side = nearest_dent(bodies.contact[b, wall], half)
                for k in range(n_targets):
                    if lib.kind[k] == side:  # a dent the library lacks: nothing happens
                        for _ in range(bodies.hits[b, wall]):
                            bodies.damage[b, k] = add_damage(bodies.damage[b, k], gain)
        for k in range(n_targets):
            bodies.weight[b, k] = ti.min(bodies.base[k] + bodies.damage[b, k], 1.0)
        if wobble_frames > 0:
            fa, fb, f = wobble_keyframes(t, period, wobble_frames)
            bodies.weight[b, wobble_first + fa] = wobble * (1.0 - f)
            bodies.weight[b, wobble_first + fb] = wobble * f
    for b, i in bodies.x_local:
        x = lib.rest[i]
        for k in range(n_targets):
            x = add_target(x, lib.offsets[k, i], bodies.weight[b, k])
        bodies.x_local[b, i] = x
        bodies.terms[b, i] = n_targets


# -- the library and the scripted path (NumPy: run once, or a few scalars per frame) -------------
def rest_outline(body, n):
    """The rest outline: n vertices on the superellipse |x/a|^p + |y/b|^p = 1 at angles 2πi/n
    (a rounded rectangle; vertex 0 is the middle of the front)."""
    a, b, power = SHAPES[body]
    theta = 2.0 * np.pi * np.arange(n) / n
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([a * np.sign(c) * np.abs(c) ** (2 / power), b * np.sign(s) * np.abs(s) ** (2 / power)], axis=1)


def library(p):
    """The targets the parameters ask for, in order: [(name, kind, phase)]."""
    names = TARGETS if p.targets == "all" else tuple(t.strip() for t in p.targets.split(","))
    out = []
    for name in names:
        if name == "wobble":
            out += [(f"wobble_{f}", WOBBLE, 2 * np.pi * f / p.wobble_frames) for f in range(p.wobble_frames)]
        else:
            out.append((name, TARGETS.index(name), 0.0))
    return out


def rotation(angle):
    """The 2 × 2 rotation by ``angle`` (radians, counter-clockwise)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


class Path:
    """A body's scripted path: x(t) = x0 + v t, reflected by the walls of its lane (or stopped at
    the first wall without ``bounce``), in closed form. Walls are met by the rest outline, turned
    by the fixed heading; the game's collision shape does not dent. Per axis, u is the centre's
    coordinate from the low end of its span, unfolded (it runs on through the walls)."""

    def __init__(self, outline, heading, speed, angle, lane, start, bounce):
        self.turn = rotation(heading)
        world = outline @ self.turn.T
        normals = np.array(WALLS)
        support = world @ normals.T                      # (N, 4): reach of each vertex towards each wall
        reach = support.max(axis=0)
        # Contact points in the body frame: the vertices that reach furthest towards each wall.
        near = support >= reach - 1e-9 * np.abs(reach).max()
        self.contact = np.stack([outline[near[:, w]].mean(axis=0) for w in range(4)])
        (x_lo, y_lo), (x_hi, y_hi) = lane
        self.lo = np.array([x_lo + reach[2], y_lo + reach[3]])
        self.span = np.array([x_hi - reach[0], y_hi - reach[1]]) - self.lo
        self.u0 = np.asarray(start, dtype=np.float64) - self.lo
        self.v = speed * np.array([math.cos(angle), math.sin(angle)])
        self.bounce = bounce
        with np.errstate(divide="ignore", invalid="ignore"):
            to_wall = np.where(self.v > 0, (self.span - self.u0) / self.v,
                               np.where(self.v < 0, self.u0 / -self.v, np.inf))
        self.to_wall = to_wall                           # seconds to each axis's first wall
        self.t_stop = np.inf if bounce else to_wall.min()

    def fits(self):
        """Whether the body fits its lane and starts inside it."""
        return bool(np.all(self.span > 0) and np.all(self.u0 >= 0) and np.all(self.u0 <= self.span))

    def centre(self, t):
        """The body's centre at time t: each axis a triangle wave between its two walls."""
        if not self.bounce:
            return self.lo + self.u0 + self.v * min(t, self.t_stop)
        u = self.u0 + self.v * t
        return self.lo + self.span - np.abs(np.mod(u, 2 * self.span) - self.span)

    def hits(self, t):
        """Walls met in (0, t], per wall (+x, +y, -x, -y): the centre meets a wall each time u
        passes a multiple m of the span, the high wall for odd m and the low one for even m."""
        out = np.zeros(4, dtype=np.int64)
        for axis in range(2):
            v = self.v[axis]
            if v == 0:
                continue
            if not self.bounce:
                if t >= self.t_stop and self.to_wall[axis] == self.t_stop:
                    out[axis if v > 0 else axis + 2] = 1
                continue
            a, b = self.u0[axis] / self.span[axis], (self.u0[axis] + v * t) / self.span[axis]
            if v > 0:   # multiples in (a, b]
                total, even = math.floor(b) - math.floor(a), math.floor(b / 2) - math.floor(a / 2)
            else:       # multiples in [b, a)
                total, even = math.ceil(a) - math.ceil(b), math.ceil(a / 2) - math.ceil(b / 2)
            out[axis] += total - even
            out[axis + 2] += even
        return out


@sandbox.register("pregenerated")
class Pregenerated(sandbox.Scene):
    """Pre-generated deformations, the games approach: authored targets blended by weights."""

    PARAMS = (
        Param("body", "car", "the outline: a car seen from above, or a jelly block from the side",
              choices=BODIES),
        Param("vertices", 96, "vertices of the outline", low=8, high=100_000),
        Param("targets", "all", "targets in the library: all, or a comma-separated list of "
              + ", ".join(TARGETS)),
        Param("dent_depth", 0.35, "how far a dent pushes in at its centre", "m", low=0.0, high=10.0),
        Param("dent_radius", 0.9, "radius R of a dent's mask", "m", low=0.0, high=10.0, low_open=True),
        Param("squash", 0.3, "the squash target's flattening a", low=0.0, high=0.9),
        Param("bend", 0.4, "the bend target's sideways push at the middle", "m", low=-10.0, high=10.0),
        Param("wobble_frames", 4, "keyframes of the wobble loop", low=2, high=64),
        Param("wobble_amplitude", 0.15, "the wobble keyframes' amplitude A", "m", low=0.0, high=10.0),
        Param("wobble_period", 1.2, "seconds per loop of the wobble", "s", low=0.0, low_open=True,
              high=1000.0),
        Param("wobble", 0.0, "weight of the wobble loop", low=0.0, high=1.0, interactive=True),
        *(Param(f"w_{name}", 0.0, f"weight of {name} set by hand (hits add to it)", low=0.0, high=1.0,
                interactive=True) for name in SLIDER_TARGETS),
        Param("damage_per_hit", 0.34, "weight a hit adds to the dent nearest its contact point",
              low=0.0, high=1.0),
        Param("cars", 1, "bodies, one lane each (the second uses the *_b path parameters)", low=1, high=2),
        Param("speed", 8.0, "speed of the body's scripted path", "m/s", low=0.0, high=1000.0),
        Param("angle", 0.6, "direction of the path from +x", "rad", low=-7.0, high=7.0),
        Param("heading", 0.0, "the body's fixed orientation from +x", "rad", low=-7.0, high=7.0),
        Param("speed_b", 3.0, "speed of the second body", "m/s", low=0.0, high=1000.0),
        Param("angle_b", 0.1, "path direction of the second body", "rad", low=-7.0, high=7.0),
        Param("heading_b", 0.3, "orientation of the second body", "rad", low=-7.0, high=7.0),
        Param("start_x", 0.0, "start of the bodies' centres (x; y: middle of the lane, or on the "
              "floor for the jelly)", "m", low=-1000.0, high=1000.0),
        Param("bounce", True, "drive on after a hit (reflected) or stop at the first wall"),
        Param("arena_width", 12.0, "distance between the left and right walls", "m", low=0.0,
              low_open=True, high=1000.0),
        Param("arena_height", 8.0, "distance between the bottom and top walls", "m", low=0.0,
              low_open=True, high=1000.0),
        Param("dt", 1 / 30, "seconds per frame (one blend per frame; nothing is integrated)", "s",
              low=0.0, low_open=True, high=10.0),
    )
    PRESETS = {
        "default": {},
        "jelly": dict(body="jelly", speed=0.0, wobble=1.0, arena_width=4.0, arena_height=2.5,
                      wobble_amplitude=0.2),
        "same_dent": dict(cars=2, speed=12.0, angle=0.0, heading=0.0, speed_b=3.0, angle_b=0.1,
                          heading_b=0.3, start_x=-3.0, bounce=False, damage_per_hit=0.6,
                          arena_height=10.0),
    }
    PRESET_DOCS = {
        "default": "a car driving into the walls of a car park, dented where it hits",
        "jelly": "a jelly block wobbling in a keyframed loop",
        "same_dent": "a fast head-on crash and a slow one at an angle: the very same dent (unrealistic!)",
    }
    METRICS = {
        "time": "simulated seconds",
        "targets.active": "targets with a weight above 0 (all bodies)",
        "weight.max": "the largest weight (clamped at 1)",
        "impacts": "walls hit so far (all bodies)",
        "cost.terms": "blend terms evaluated this frame: bodies × vertices × targets, whatever the impacts",
        "shape.max_offset": "the largest |x - x_rest| of any vertex (m)",
    }

    @property
    def view(self):
        margin = 0.05 * max(self.p.arena_width, self.p.arena_height)
        w = self.p.arena_width / 2
        return (-w - margin, -margin, w + margin, self.p.arena_height + margin)

    # -- set-up ----------------------------------------------------------------------------------
    def validate(self, p):
        if p.targets != "all":
            names = [t.strip() for t in p.targets.split(",")]
            for name in names:
                if name not in TARGETS:
                    raise ParamError(f"targets={p.targets!r}: {name!r} is not a target; targets: "
                                     + ", ".join(TARGETS) + " (or all)")
            if len(set(names)) != len(names):
                raise ParamError(f"targets={p.targets!r} names a target twice")
        present = {name for name, _, _ in library(p)}
        for name in SLIDER_TARGETS:
            if p[f"w_{name}"] > 0 and name not in present:
                raise ParamError(f"w_{name}={p[f'w_{name}']:g} weighs a target that targets={p.targets!r} "
                                 "does not author; add it or set the weight to 0")
        if p.wobble > 0 and not any(name.startswith("wobble_") for name in present):
            raise ParamError(f"wobble={p.wobble:g} plays a loop that targets={p.targets!r} does not author")
        for b, path in enumerate(self.paths(p)):
            if not path.fits():
                raise ParamError(f"the arena ({p.arena_width:g} × {p.arena_height:g} m, lane {b + 1} of "
                                 f"{p.cars}) is too small for the {p.body} starting at start_x={p.start_x:g}")

    @staticmethod
    def paths(p):
        outline = rest_outline(p.body, p.vertices)
        w, lane_h = p.arena_width / 2, p.arena_height / p.cars
        floor = -outline[:, 1].min()
        out = []
        for b, (speed, angle, heading) in enumerate([(p.speed, p.angle, p.heading),
                                                     (p.speed_b, p.angle_b, p.heading_b)][:p.cars]):
            lane = ((-w, b * lane_h), (w, (b + 1) * lane_h))
            start_y = b * lane_h + (floor if p.body == "jelly" else lane_h / 2)
            out.append(Path(outline, heading, speed, angle, lane, (p.start_x, start_y), p.bounce))
        return out

    def build(self):
        p = self.p
        self.names = [name for name, _, _ in library(p)]
        k, n = len(self.names), p.vertices
        self.rest = self.array("rest", n, "vec2")
        self.kind = self.array("kind", k, "int")
        self.phase = self.array("phase", k)
        self.mask = self.array("mask", (k, n))
        self.offsets = self.array("offsets", (k, n), "vec2")
        self.base = self.array("base", k)
        self.damage = self.array("damage", (p.cars, k))
        self.weight = self.array("weight", (p.cars, k))
        self.hit_counts = self.array("hits", (p.cars, 4), "int")
        self.contact = self.array("contact", (p.cars, 4), "vec2")
        self.x_local = self.array("x_local", (p.cars, n), "vec2")
        self.terms = self.array("terms", (p.cars, n), "int")
        self.library = Library(rest=self.rest, kind=self.kind, offsets=self.offsets)
        self.bodies = Bodies(base=self.base, damage=self.damage, weight=self.weight, hits=self.hit_counts,
                             contact=self.contact, x_local=self.x_local, terms=self.terms)

    def initialize(self):
        p, f = self.p, sandbox.runtime.np_float()
        lib = library(p)
        outline = rest_outline(p.body, p.vertices)
        self.half = np.abs(outline).max(axis=0)
        self.path = self.paths(p)
        self.rest.from_numpy(outline.astype(f))
        self.kind.from_numpy(np.array([kind for _, kind, _ in lib], dtype=np.int32))
        self.phase.from_numpy(np.array([phase for _, _, phase in lib], dtype=f))
        author_targets(self.rest, self.kind, self.phase, self.mask, self.offsets, *self.half,
                       p.dent_depth, p.dent_radius, p.squash, p.bend, p.wobble_amplitude)
        self.contact.from_numpy(np.stack([path.contact for path in self.path]).astype(f))
        self.damage.from_numpy(np.zeros((p.cars, len(lib)), dtype=f))
        self.impacts = 0
        self.blend(self.time, np.zeros((p.cars, 4), dtype=np.int32))

    # -- a frame ---------------------------------------------------------------------------------
    def blend(self, t, hits):
        """Apply ``hits`` (bodies × walls) and blend the shapes of time t: one kernel launch."""
        p = self.p
        self.base.from_numpy(np.array([p[f"w_{name}"] if name in SLIDER_TARGETS else 0.0
                                       for name in self.names], dtype=sandbox.runtime.np_float()))
        self.hit_counts.from_numpy(hits.astype(np.int32))
        wobbles = [i for i, name in enumerate(self.names) if name.startswith("wobble_")]
        trigger_and_blend(self.library, self.bodies, *self.half, p.damage_per_hit, wobbles[0] if wobbles else 0,
                          len(wobbles), p.wobble, t, p.wobble_period)
        self.impacts += int(hits.sum())

    def advance(self):
        t0, t1 = self.time, self.time + self.p.dt
        hits = np.stack([path.hits(t1) - path.hits(t0) for path in self.path])
        self.blend(t1, hits)
        return self.p.dt

    def slam(self, wall=0):
        """Slam every body into a wall now (0 +x, 1 +y, 2 -x, 3 -y), as a game's crash trigger."""
        hits = np.zeros((self.p.cars, 4), dtype=np.int32)
        hits[:, wall] = 1
        self.blend(self.time, hits)
        self.state_changed(rebase_energy=False)

    #: The keys :meth:`key` answers: c crashes the car(s) nose first into the wall ahead.
    KEYS = "c: crash into the wall ahead"

    def key(self, key):
        """The window's key c slams the car(s) nose first into the wall ahead."""
        if key == "c":
            self.slam(0)
            return True
        return False

    # -- what is seen and measured ------------------------------------------------------------
    def measure(self):
        w = self.weight.to_numpy().astype(np.float64)
        offset = self.x_local.to_numpy().astype(np.float64) - self.rest.to_numpy().astype(np.float64)[None]
        return {"targets.active": float(np.count_nonzero(w > 0)), "weight.max": float(w.max(initial=0.0)),
                "impacts": float(self.impacts), "cost.terms": float(self.terms.to_numpy().sum()),
                "shape.max_offset": float(np.linalg.norm(offset, axis=2).max())}

    def world(self, local):
        """Body-frame points (bodies × N × 2) placed at the bodies' centres and headings now."""
        return np.stack([local[b] @ path.turn.T + path.centre(self.time) for b, path in enumerate(self.path)])

    def state(self):
        local = self.x_local.to_numpy()
        return {"x": self.world(local).reshape(-1, 2), "x_local": local, "weight": self.weight.to_numpy(),
                "damage": self.damage.to_numpy()}

    def draw(self, canvas):
        p = self.p
        canvas.clear((0.95, 0.95, 0.93))
        w, h = p.arena_width / 2, p.arena_height
        corners = np.array([[w, 0.0], [w, h], [-w, h], [-w, 0.0]])
        canvas.segments(corners, np.array([[0, 1], [1, 2], [2, 3], [3, 0]]), 0.04 * max(w, 1.0), (0.35, 0.35, 0.38))
        for b in range(1, p.cars):  # lane markings
            y = b * h / p.cars
            canvas.lines(np.array([[-w, y]]), np.array([[w, y]]), 0.02, (0.7, 0.7, 0.7))
        n = p.vertices
        shapes = self.world(self.x_local.to_numpy().astype(np.float64))
        colour = (0.8, 0.15, 0.12) if p.body == "car" else (0.3, 0.75, 0.25)
        starts, counts = np.arange(p.cars) * n, np.full(p.cars, n)
        canvas.polygons(shapes.reshape(-1, 2), starts, counts, colour)
        if p.body == "car":  # glass and roof: the body's own shape shrunk, so they dent with it
            local = self.x_local.to_numpy().astype(np.float64)
            for scale, shift, tint in ((0.62, -0.2, (0.62, 0.74, 0.82)), (0.45, -0.33, colour)):
                canvas.polygons(self.world(scale * local + [shift, 0.0]).reshape(-1, 2), starts, counts, tint)
        ring = np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)
        rest = self.world(np.repeat(self.rest.to_numpy().astype(np.float64)[None], p.cars, axis=0))
        for b in range(p.cars):  # the rest outline, faint: where the dent is
            canvas.segments(rest[b], ring, 0.015, (0.45, 0.45, 0.45))
        # Scratches where the dents' masks and weights meet: Σ_dents w_k m_k at each vertex.
        dents = [k for k, name in enumerate(self.names) if name.startswith("dent_")]
        scratched = self.weight.to_numpy()[:, dents] @ self.mask.to_numpy()[dents]
        where = np.flatnonzero(scratched.reshape(-1) > 0.05).astype(np.int32)
        if len(where):
            canvas.discs(shapes.reshape(-1, 2), 0.06, (0.3, 0.07, 0.05), indices=where)
