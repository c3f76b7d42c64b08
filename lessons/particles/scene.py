"""Point masses — "mass + position + previous position" — under gravity and air drag, bouncing on
the ground and the walls with restitution and friction.

The smallest lesson of the sandbox and the one every other builds on: three integrators side by
side on the simplest force there is, so that their errors can be measured against the analytic
projectile (see README.md and study.py).
"""
import numpy as np
import taichi as ti

import sandbox
from sandbox import Param
from sandbox.mechanics import kinetic_energy, potential_energy

vec2 = sandbox.vec2

INTEGRATORS = ("explicit_euler", "symplectic_euler", "verlet")
EXPLICIT_EULER, SYMPLECTIC_EULER, VERLET = range(3)


# -- formulas ---------------------------------------------------------------------------------
@ti.func
def acceleration(v, gravity: float, damping: float):
    """a = g - k v: gravity (0, -g) plus linear air drag of rate k (1/s)."""
    return vec2(0.0, -gravity) - damping * v


@ti.func
def explicit_euler_step(x, v, dt: float, gravity: float, damping: float):
    """x' = x + dt v;  v' = v + dt a(v)  (both from the old state)."""
    return x + dt * v, v + dt * acceleration(v, gravity, damping)


@ti.func
def symplectic_euler_step(x, v, dt: float, gravity: float, damping: float):
    """v' = v + dt a(v);  x' = x + dt v'  (the new velocity moves the point)."""
    v_new = v + dt * acceleration(v, gravity, damping)
    return x + dt * v_new, v_new


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    """Position Verlet, x' = 2x - x* + a dt², with the drag on the central velocity
    (x' - x*)/(2 dt) so it stays second order: x' = (2x - (1 - c) x* + g dt²) / (1 + c), c = k dt/2.
    With k = 0 it is the lecture's x' = 2x - x* + a dt² (the slide writes a·dt: a dt dropped)."""
    c = 0.5 * damping * dt
    return (2.0 * x - (1.0 - c) * x_prev + vec2(0.0, -gravity) * dt * dt) / (1.0 + c)


@ti.func
def verlet_velocity(x, x_prev, dt: float, gravity: float, damping: float):
    """v = (x - x*)/dt + a dt/2: exact for constant acceleration, second order with drag."""
    v_back = (x - x_prev) / dt
    return v_back + 0.5 * dt * acceleration(v_back, gravity, damping)


@ti.func
def collide(x, v, radius: float, half_width: float, restitution: float, friction: float,
            ground: ti.template(), walls: ti.template()):
    """Project a point of radius r out of the ground (y >= r) and the walls (|x| <= w/2 - r).
    Its normal velocity v_n < 0 becomes -e v_n; the tangential velocity loses at most
    μ (1 + e) |v_n| (Coulomb friction on the contact impulse) and never changes sign."""
    if ti.static(ground):
        if x.y < radius:
            x.y = radius
            if v.y < 0.0:
                impulse = (1.0 + restitution) * -v.y
                v.y = restitution * -v.y
                v.x = ti.math.sign(v.x) * ti.max(ti.abs(v.x) - friction * impulse, 0.0)
    if ti.static(walls):
        for side in ti.static((-1.0, 1.0)):
            if side * x.x > half_width - radius:
                x.x = side * (half_width - radius)
                if side * v.x > 0.0:
                    impulse = (1.0 + restitution) * side * v.x
                    v.x = -restitution * v.x
                    v.y = ti.math.sign(v.y) * ti.max(ti.abs(v.y) - friction * impulse, 0.0)
    return x, v


# -- kernels: loop over particles, and over the substeps of a frame inside each particle --------
# Particles do not interact, so each one runs all substeps of a frame in registers: one kernel
# launch per frame however many substeps (each launch has a fixed cost on the CPU backend).
# A kernel takes the particles' arrays as one argument pack (made once, in build) and the frame's
# scalars in one small array (passing floats one by one costs more per launch than reading them).
EulerState = ti.types.argpack(x=ti.types.ndarray(), v=ti.types.ndarray(), birth=ti.types.ndarray())
VerletState = ti.types.argpack(x=ti.types.ndarray(), x_prev=ti.types.ndarray(), v=ti.types.ndarray(),
                               birth=ti.types.ndarray())
# The frame's scalars, by their index in the coefficient array (Particles.coefficients fills it).
T0, DT, GRAVITY, DAMPING, RADIUS, HALF_WIDTH, RESTITUTION, FRICTION, DRAG_X, DRAG_Y = range(10)


@ti.kernel
def advance_euler(s: EulerState, c: ti.types.ndarray(), substeps: int, drag_index: int,
                  integrator: ti.template(), ground: ti.template(), walls: ti.template()):
    for i in s.x:
        dt, gravity, damping = c[DT], c[GRAVITY], c[DAMPING]
        xi, vi = s.x[i], s.v[i]
        for k in range(substeps):
            if c[T0] + k * dt >= s.birth[i]:
                if i == drag_index:
                    target = vec2(c[DRAG_X], c[DRAG_Y])
                    xi, vi = target, (target - xi) / dt
                else:
                    if ti.static(integrator == EXPLICIT_EULER):
                        xi, vi = explicit_euler_step(xi, vi, dt, gravity, damping)
                    else:
                        xi, vi = symplectic_euler_step(xi, vi, dt, gravity, damping)
                    xi, vi = collide(xi, vi, c[RADIUS], c[HALF_WIDTH], c[RESTITUTION], c[FRICTION], ground, walls)
        s.x[i], s.v[i] = xi, vi


@ti.kernel
def advance_verlet(s: VerletState, c: ti.types.ndarray(), substeps: int, drag_index: int,
                   ground: ti.template(), walls: ti.template()):
    for i in s.x:
        dt, gravity, damping = c[DT], c[GRAVITY], c[DAMPING]
        xi, xp, vi = s.x[i], s.x_prev[i], s.v[i]
        for k in range(substeps):
            if c[T0] + k * dt >= s.birth[i]:
                x_new = verlet_step(xi, xp, dt, gravity, damping)
                if i == drag_index:
                    x_new = vec2(c[DRAG_X], c[DRAG_Y])
                vi = verlet_velocity(x_new, xi, dt, gravity, damping)
                # A collision changes the velocity: re-derive x* from the collided velocity.
                x_hit, v_hit = collide(x_new, vi, c[RADIUS], c[HALF_WIDTH], c[RESTITUTION], c[FRICTION], ground,
                                       walls)
                if (x_hit - x_new).norm() > 0.0 or (v_hit - vi).norm() > 0.0:
                    vi = v_hit
                    xi = x_hit - dt * v_hit + 0.5 * dt * dt * acceleration(v_hit, gravity, damping)
                xp, xi = xi, x_hit
        s.x[i], s.x_prev[i], s.v[i] = xi, xp, vi


@ti.kernel
def start_verlet(x: ti.types.ndarray(), v: ti.types.ndarray(), x_prev: ti.types.ndarray(),
                 dt: float, gravity: float, damping: float):
    """x* = x0 - v0 dt + a0 dt²/2: Verlet then follows x0 + v0 t + a t²/2 exactly."""
    for i in x:
        x_prev[i] = x[i] - dt * v[i] + 0.5 * dt * dt * acceleration(v[i], gravity, damping)


@ti.kernel
def energies(x: ti.types.ndarray(), v: ti.types.ndarray(), m: ti.types.ndarray(),
             out: ti.types.ndarray(), gravity: float):
    for i in x:
        out[i, 0] = kinetic_energy(m[i], v[i])
        out[i, 1] = potential_energy(m[i], x[i], gravity)


@sandbox.register("particles")
class Particles(sandbox.Scene):
    """Point masses launched from a nozzle (a fountain) or as projectiles."""

    PARAMS = (
        Param("n_particles", 2000, "number of point masses", low=1, high=2_000_000),
        Param("integrator", "verlet", "time integrator", choices=INTEGRATORS),
        Param("dt", 1 / 300, "seconds per substep", "s", low=0.0, high=0.1, low_open=True),
        Param("substeps", 10, "substeps per frame", low=1, high=10_000),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 0.0, "linear air drag rate k: a = g - k v", "1/s", low=0.0, high=1e4,
              interactive=True),
        Param("mass", 1.0, "mass of each particle", "kg", low=0.0, high=1e6, low_open=True),
        Param("radius", 0.02, "particle radius (collisions and drawing)", "m", low=0.0, high=1.0,
              low_open=True),
        Param("restitution", 0.6, "bounce: normal velocity kept after a contact", low=0.0, high=1.0,
              interactive=True),
        Param("friction", 0.2, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0,
              interactive=True),
        Param("ground", True, "collide with the ground y = 0"),
        Param("walls", True, "collide with walls at x = ±box_width/2"),
        Param("box_width", 4.0, "distance between the walls", "m", low=0.1, high=1000.0),
        Param("height", 0.1, "height of the launch point above y = 0", "m", low=-100.0, high=100.0),
        Param("speed", 6.0, "launch speed", "m/s", low=0.0, high=1000.0),
        Param("spread", 0.2, "launch directions: ±spread around the mean angle", "rad", low=0.0, high=3.2),
        Param("angle", 1.5707963267948966, "mean launch angle from the +x axis", "rad", low=-3.2, high=3.2),
        Param("emit_rate", 800.0, "particles launched per second (0: all at t = 0)", "1/s", low=0.0,
              high=1e9),
    )
    PRESETS = {
        "default": {},
        "projectile": dict(n_particles=9, walls=False, ground=False, emit_rate=0.0, speed=8.0, height=0.0,
                           angle=0.7853981633974483, spread=0.6, substeps=10, dt=1 / 300),
    }
    PRESET_DOCS = {
        "default": "a fountain: particles launched upwards from a nozzle, bouncing in a box",
        "projectile": "nine projectiles from the origin at angles 0.19–1.39 rad, no walls, no ground",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.total": "kinetic + potential (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "particles.active": "particles launched so far",
        "particles.escaped": "particles outside the box (must stay 0)",
    }
    energy_growth = 0.5
    grab_radius = 0.2
    RENDER_BENCH = True  # the smallest scene: `sandbox bench core` times its whole render

    @property
    def view(self):
        if self.p.walls:
            w = self.p.box_width / 2
            return (-w, 0.0, w, max(2 * w, self.p.speed ** 2 / (2 * max(self.p.gravity, 1e-9))) * 0.75)
        return (-1.0, -4.0, 7.0, 4.0)

    def validate(self, p):
        # A particle wider than the box fits nowhere: the walls would push it out on both sides.
        if p.walls and 2 * p.radius >= p.box_width:
            raise sandbox.ParamError(
                f"radius={p.radius:g} m with box_width={p.box_width:g} m: a particle must fit between "
                f"the walls; allowed: radius < box_width/2 = {p.box_width / 2:g} m (or walls=false)")

    def build(self):
        n = self.p.n_particles
        self.x = self.array("x", n, "vec2")
        self.v = self.array("v", n, "vec2")
        self.m = self.array("m", n)
        self.birth = self.array("birth", n)
        if self.p.integrator == "verlet":
            self.x_prev = self.array("x_prev", n, "vec2")
            self.particles = VerletState(x=self.x, x_prev=self.x_prev, v=self.v, birth=self.birth)
        else:
            self.particles = EulerState(x=self.x, v=self.v, birth=self.birth)
        self.energy_terms = self.array("energy_terms", (n, 2))

    def initial_conditions(self):
        """Positions, velocities, masses and launch times of the preset, as NumPy arrays."""
        p = self.p
        n = p.n_particles
        if p.emit_rate > 0:
            rng = np.random.default_rng(sandbox.settings()["seed"])
            angles = p.angle + rng.uniform(-p.spread, p.spread, n)
            speeds = p.speed * rng.uniform(0.85, 1.0, n)
            birth = np.arange(n) / p.emit_rate
        else:
            angles = p.angle + np.linspace(-p.spread, p.spread, n) if n > 1 else np.array([p.angle])
            speeds = np.full(n, p.speed)
            birth = np.zeros(n)
        x0 = np.tile([0.0, p.height], (n, 1))
        v0 = speeds[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        return x0, v0, np.full(n, p.mass), birth

    def initialize(self):
        x0, v0, m, birth = (a.astype(sandbox.runtime.np_float()) for a in self.initial_conditions())
        self.x.from_numpy(x0)
        self.v.from_numpy(v0)
        self.m.from_numpy(m)
        self.birth.from_numpy(birth)
        if self.p.integrator == "verlet":
            start_verlet(self.x, self.v, self.x_prev, self.p.dt, self.p.gravity, self.p.damping)

    def coefficients(self):
        """The frame's scalars the kernels read, at their indices T0, DT, ... (above)."""
        p = self.p
        c = np.empty(10, dtype=sandbox.runtime.np_float())
        c[[T0, DT, GRAVITY, DAMPING, RADIUS, HALF_WIDTH, RESTITUTION, FRICTION]] = \
            self.time, p.dt, p.gravity, p.damping, p.radius, p.box_width / 2, p.restitution, p.friction
        c[[DRAG_X, DRAG_Y]] = self.drag_target
        return c

    def advance(self):
        p = self.p
        if p.integrator == "verlet":
            advance_verlet(self.particles, self.coefficients(), p.substeps, self.drag_index, p.ground,
                           p.walls and True)
        else:
            advance_euler(self.particles, self.coefficients(), p.substeps, self.drag_index,
                          INTEGRATORS.index(p.integrator), p.ground, p.walls and True)
        return p.substeps * p.dt

    def measure(self):
        energies(self.x, self.v, self.m, self.energy_terms, self.p.gravity)
        terms = self.energy_terms.to_numpy().astype(np.float64)
        x, v, m = (a.astype(np.float64) for a in (self.x.to_numpy(), self.v.to_numpy(), self.m.to_numpy()))
        kinetic, potential = terms.sum(axis=0)
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.total": kinetic + potential,
            "momentum.x": float(m @ v[:, 0]), "momentum.y": float(m @ v[:, 1]),
            "particles.active": float(np.count_nonzero(self.birth.to_numpy() <= self.time)),
        }
        if self.p.walls:
            # Compare against the walls with a little slack: a point on the wall is inside.
            w = self.p.box_width / 2 + 1e-6
            outside = (np.abs(x[:, 0]) > w) | (x[:, 1] < -1e-6) if self.p.ground else np.abs(x[:, 0]) > w
            out["particles.escaped"] = float(np.count_nonzero(outside))
        return out

    def stability_limit(self):
        z = self.p.damping * self.p.dt
        if self.p.integrator in ("explicit_euler", "symplectic_euler") and self.p.damping > 0:
            return sandbox.guard.Limit(z, 2.0, "exact: Euler multiplies v by 1 - k·dt a step", name="damping·dt",
                                       needs="Euler on drag is stable for k·dt <= 2", within="<=")
        return None

    def energy_scale(self):
        # What the particles carry at launch, or would carry lifted across the view if that is more.
        x0, y0, x1, y1 = self.view
        lift = self.p.n_particles * self.p.mass * max(self.p.gravity, 1e-3) * (y1 - y0)
        return max(abs(self._reference_energy or 0.0), lift)

    def state(self):
        s = {"x": self.x.to_numpy(), "v": self.v.to_numpy(), "m": self.m.to_numpy(), "birth": self.birth.to_numpy()}
        if self.p.integrator == "verlet":
            s["x_prev"] = self.x_prev.to_numpy()
        return s

    def draw(self, canvas):
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        if self.p.ground:
            canvas.polygon(np.array([[x0, y0], [x1, y0], [x1, 0.0], [x0, 0.0]]) - [[0, 1], [0, 1], [0, 0], [0, 0]],
                           (0.55, 0.5, 0.45))
        if self.p.walls:
            w = self.p.box_width / 2
            canvas.lines(np.array([[-w, 0.0], [w, 0.0]]), np.array([[-w, y1], [w, y1]]), 0.02, (0.3, 0.3, 0.3))
        active = np.flatnonzero(self.birth.to_numpy() <= self.time).astype(np.int32)
        if len(active):
            canvas.discs(self.x, self.p.radius, (0.15, 0.35, 0.75), indices=active)
