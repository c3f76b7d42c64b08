"""Ragdoll animation: point masses, distance and angle constraints, Verlet integration and
collision detection by projection — the lecture's constraint system (Jakobsen 2001).

Per substep (UpdateParticles, UpdateSticks, UpdateForces of the slides):
  1. position Verlet moves every particle:        verlet_step
  2. ``iterations`` times: distance constraints    stick_correction
                           angle constraints       angle_correction
                           collisions              collide
     either "in parallel" as the lecture asks — every constraint proposes candidates from the
     same old positions and each point moves to the mean of its candidates (Jacobi) — or one
     constraint after the other (Gauss–Seidel, the variant the lecture warns about).

  3. with several bodies (body_contacts): the particles of different bodies push each other
     apart — sandbox.grid's uniform grid, built each substep; each particle lists its partners
     from the 3 × 3 cells around it; ``contact_passes`` Jacobi passes with split masses project
     them:                                         contact_correction
     Where bodies close in fast, each substep of the frame is split into parts short enough that
     no pair closes in by more than half the smallest reach in one: contact_parts, rescaled_previous

Where bodies do not touch (one body, or body_contacts off) the outermost loop of the kernel runs
over bodies in parallel and each body does all its substeps inside: one kernel launch per frame.
Where they do, each substep is a launch: the bodies in parallel, then the grid, the search and
the contact passes over all particles. The results are bit-identical for any number of threads.

The lesson's files: formulas.py (the equations), solver.py (the substep's kernels), contacts.py
(the contacts between bodies), model.py (the bodies' tables) and this scene.
"""
import math

import numpy as np
import taichi as ti

import sandbox
from sandbox import Param, ParamError
from sandbox.types import refill

from . import contacts, model, solver

vec2 = sandbox.vec2
vec3 = sandbox.vec3

SOLVERS = ("jacobi", "gauss_seidel")
BODIES = ("ragdoll", "rope")


@sandbox.register("ragdoll")
class Ragdoll(sandbox.Scene):
    """The lecture's Verlet ragdoll (or a crowd of them, or a rope) on stairs, walls and obstacles."""

    PARAMS = (
        Param("solver", "jacobi", "distance/angle constraints in parallel (jacobi: each point moves "
              "to the mean of its candidates) or one after the other (gauss_seidel)", choices=SOLVERS),
        Param("iterations", 8, "constraint iterations per substep", low=1, high=10_000, interactive=True),
        Param("dt", 1 / 600, "seconds per substep", "s", low=0.0, high=0.1, low_open=True),
        Param("substeps", 20, "substeps per frame", low=1, high=10_000),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 0.0, "velocity damping rate: x' = (2 - c)x - (1 - c)x* + a dt², c = damping·dt",
              "1/s", low=0.0, high=100.0, interactive=True),
        Param("friction", 0.8, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0,
              interactive=True),
        Param("body", "ragdoll", "what is simulated: ragdolls or one rope", choices=BODIES),
        Param("ragdolls", 1, "number of ragdolls, in a grid", low=1, high=100_000),
        Param("body_contacts", True, "particles of different bodies push each other apart (with "
              "more than one body: a grid search and one kernel launch per substep)"),
        Param("contact_scale", 1.0, "body contacts: particles of different bodies stay "
              "contact_scale·(r_i + r_j) apart", low=0.0, high=10.0, low_open=True),
        Param("contact_passes", 2, "body contacts: Jacobi passes over the contacts per substep", low=1,
              high=16),
        Param("contact_split", 64, "body contacts: most parts a substep is split into when bodies "
              "approach each other by more than half the smallest reach in one (1: never split)",
              low=1, high=1024),
        Param("scale", 0.0125, "metres per unit of the slide's coordinates (0.0125: 1.74 m tall)", "m",
              low=0.0, high=1.0, low_open=True),
        Param("mass", 1.0, "mass of each particle (the slide's 1), the ragdoll's head excepted", "kg",
              low=0.0, high=1e6, low_open=True),
        Param("head_mass", 1.0, "mass of the ragdoll's head", "kg", low=0.0, high=1e9, low_open=True),
        Param("min_stretch", 1.0, "minimum distance of every joint, in rest lengths", low=0.0, high=100.0),
        Param("max_stretch", 1.0, "maximum distance of every joint, in rest lengths", low=0.0,
              high=100.0, low_open=True),
        Param("extra_joints", "", "more joints between the slide's particles a..k, e.g. 'b-j,f-k'"),
        Param("angle_constraints", True, "keep the angle of each chain (neck, shoulders, elbows, hips, "
              "knees) within its rest angle ± angle_limit"),
        Param("angle_limit", 0.5, "how far a chain may bend from its rest angle (π for the straight ones)",
              "rad", low=0.0, high=math.pi),
        Param("links", 100, "rope: number of links", low=1, high=1_000_000),
        Param("link_length", 0.05, "rope: rest length of a link", "m", low=0.0, high=10.0, low_open=True),
        Param("rope_radius", 0.02, "rope: particle radius", "m", low=0.0, high=1.0, low_open=True),
        Param("pin", True, "rope: pin its first particle in place"),
        Param("start_x", 0.0, "ragdoll: centre of the (first) ragdoll; rope: its first particle", "m",
              low=-1e4, high=1e4),
        Param("start_y", 0.001, "ragdoll: height of the (first) ragdoll's soles; rope: its height", "m",
              low=-1e4, high=1e4),
        Param("tilt", 0.0, "ragdoll: initial rotation, counter-clockwise (0: upright)", "rad", low=-3.2,
              high=3.2),
        Param("speed", 0.0, "initial speed", "m/s", low=0.0, high=1e4),
        Param("launch_angle", 0.0, "direction of the initial velocity from the +x axis", "rad",
              low=-3.2, high=3.2),
        Param("jitter", 0.0, "random velocity added to each ragdoll, uniform ±jitter per axis (seeded)",
              "m/s", low=0.0, high=1e3),
        Param("ground", True, "collide with the ground y = 0"),
        Param("walls", True, "collide with walls at x = ±box_width/2"),
        Param("box_width", 8.0, "distance between the walls; the stairs start at the left one", "m",
              low=0.1, high=1e5),
        Param("stairs", 0, "number of steps, descending to the right from the left wall", low=0,
              high=100_000),
        Param("step_height", 0.3, "height of a step", "m", low=0.0, high=100.0, low_open=True),
        Param("step_depth", 0.6, "depth of a step", "m", low=0.0, high=100.0, low_open=True),
        Param("obstacles", "", "circular obstacles 'x,y,r;x,y,r'", "m"),
    )
    PRESETS = {
        "default": dict(stairs=6, start_x=-3.3, start_y=2.6, speed=1.5, launch_angle=0.3,
                        obstacles="2.2,0.35,0.35"),
        "limp": dict(angle_constraints=False, tilt=0.05, box_width=4.0),
        "standing": dict(angle_limit=0.15, tilt=0.05, box_width=4.0),
        "heavy_head": dict(stairs=6, start_x=-3.3, start_y=2.6, speed=1.5, launch_angle=0.3,
                           head_mass=1000.0, obstacles="2.2,0.35,0.35"),
        "thrown": dict(start_x=-2.5, start_y=0.6, speed=50.0, launch_angle=0.1, box_width=8.0),
        "crowd": dict(ragdolls=1000, box_width=100.0, stairs=50, step_height=0.3, step_depth=2.0,
                      start_x=-40.0, start_y=16.0, jitter=2.0),
        "rope": dict(body="rope", links=100, link_length=0.05, min_stretch=0.0, iterations=16,
                     walls=False, start_x=-2.5, start_y=5.0, obstacles="0.5,2.5,0.5"),
    }
    PRESET_DOCS = {
        "default": "the lecture's ragdoll dropped on stairs, with a round obstacle at the bottom",
        "limp": "released on the ground, tilted 0.05 rad, without angle constraints: a pile of spaghetti",
        "standing": "the same with tight angle constraints (±0.15 rad): it can almost stand by itself",
        "heavy_head": "the default drop with a head 1000 times heavier than a hand",
        "thrown": "launched at 50 m/s into a wall: no tunnelling, no explosion",
        "crowd": "1,000 ragdolls (11,000 particles, 10,000 sticks) raining on a staircase and piling up "
                 "on each other",
        "rope": "a pinned rope of 100 max-distance links swinging onto an obstacle",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 with Verlet's v = (x - x*)/dt (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.total": "kinetic + potential (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "contact.count": "pairs of particles of different bodies that touch (body_contacts)",
        "contact.max_overlap": "deepest overlap of two particles of different bodies, "
                               "contact_scale·(r_i + r_j) - |x_i - x_j| (m; body_contacts)",
        "constraint.max_rel_error": "max over joints of the distance outside [d_min, d_max], over the rest length",
        "constraint.rms_rel_error": "root mean square of the same",
        "angle.max_violation": "max over chains of the radians outside rest angle ± angle_limit",
        "penetration.max": "deepest particle inside a surface, counting its radius (m)",
    }
    energy_growth = 0.5
    grab_radius = 0.3

    # -- set-up --
    def validate(self, p):
        if p.min_stretch > p.max_stretch:
            raise ParamError(f"min_stretch={p.min_stretch:g} is above max_stretch={p.max_stretch:g}: "
                             "a joint's minimum distance may not exceed its maximum")
        if p.body == "rope" and (p.extra_joints or p.ragdolls != 1):
            raise ParamError("extra_joints and ragdolls apply to body=ragdoll only; the rope is one chain")
        model.parse_joints(p.extra_joints)
        model.parse_obstacles(p.obstacles)
        if p.stairs and p.stairs * p.step_depth > p.box_width * (1 + 1e-12):
            raise ParamError(f"stairs={p.stairs} of step_depth={p.step_depth:g} m do not fit between the "
                             f"walls (box_width={p.box_width:g} m); allowed: stairs·step_depth <= box_width")

    def build(self):
        p = self.p
        self.bodies = b = model.build_bodies(p, sandbox.settings()["seed"])
        n, ns, na = len(b.x), len(b.sticks), len(b.chains)
        self.x = self.array("x", n, "vec2")
        self.x_prev = self.array("x_prev", n, "vec2")
        self.v0 = self.array("v0", n, "vec2")
        self.mass = self.array("mass", n)
        self.inv_mass = self.array("inv_mass", n)
        self.radius = self.array("radius", n)
        self.body_start = self.array("body_start", b.n_bodies + 1, "int")
        self.sticks = self.array("sticks", (ns, 2), "int")
        self.rest = self.array("rest", ns)
        self.stick_limits = self.array("stick_limits", (ns, 2))
        self.stick_start = self.array("stick_start", b.n_bodies + 1, "int")
        self.particle_terms = self.array("particle_terms", (n, 3))
        self.stick_terms = self.array("stick_terms", ns)
        if p.solver == "jacobi":
            start, entries = model.incidence(n, b.sticks)
            self.stick_inc_start = self.array("stick_inc_start", n + 1, "int")
            self.stick_inc = self.array("stick_inc", entries.shape, "int")
            self.stick_delta = self.array("stick_delta", (ns, 2), "vec2")
            self.stick_active = self.array("stick_active", ns, "int")
            self.share = self.array("share", n, "int")
            self.stick_inc_start.from_numpy(start.astype(np.int32))
            self.stick_inc.from_numpy(entries.astype(np.int32))
        if p.angle_constraints and na:
            self.chains = self.array("chains", (na, 3), "int")
            self.chain_limits = self.array("chain_limits", (na, 5))
            self.chain_start = self.array("chain_start", b.n_bodies + 1, "int")
            self.chain_terms = self.array("chain_terms", na)
            self.chains.from_numpy(b.chains.astype(np.int32))
            self.chain_limits.from_numpy(b.chain_limits.astype(self.np_float))
            self.chain_start.from_numpy(b.chain_start.astype(np.int32))
            if p.solver == "jacobi":
                start, entries = model.incidence(n, b.chains)
                self.chain_inc_start = self.array("chain_inc_start", n + 1, "int")
                self.chain_inc = self.array("chain_inc", entries.shape, "int")
                self.chain_delta = self.array("chain_delta", (na, 3), "vec2")
                self.chain_active = self.array("chain_active", na, "int")
                self.chain_inc_start.from_numpy(start.astype(np.int32))
                self.chain_inc.from_numpy(entries.astype(np.int32))
        if self.contacts_on:
            cells = max(64, 4 * n)  # at most this many cells: the grid coarsens to fit (contact_grid)
            self.body_of = self.array("body_of", n, "int")
            self.point_cell = self.array("point_cell", n, "int")
            self.cell_count = self.array("cell_count", cells, "int")
            self.cell_start = self.array("cell_start", cells + 1, "int")
            self.order = self.array("order", n, "int")
            self.partners = self.array("partners", (n, contacts.MOST_PARTNERS + 1), "int")
            self.contact_share = self.array("contact_share", n, "int")
            self.contact_delta = self.array("contact_delta", n, "vec2")
            self.contact_terms = self.array("contact_terms", (n, 2))
            self.body_of.from_numpy(np.repeat(np.arange(b.n_bodies), np.diff(b.body_start)).astype(np.int32))
        circles = model.parse_obstacles(p.obstacles)
        if len(circles):
            self.circles = self.array("circles", len(circles), "vec3")
            self.circles.from_numpy(circles.astype(self.np_float))
        for name, values in (("v0", b.v), ("mass", b.mass), ("inv_mass", b.inv_mass), ("radius", b.radius),
                             ("rest", b.rest), ("stick_limits", b.stick_limits)):
            getattr(self, name).from_numpy(values.astype(self.np_float))
        for name, values in (("body_start", b.body_start), ("sticks", b.sticks), ("stick_start", b.stick_start)):
            getattr(self, name).from_numpy(values.astype(np.int32))
        jacobi, obstacles = p.solver == "jacobi", hasattr(self, "circles")
        self.layout = solver.Layout(jacobi=jacobi, angles=self.angles_on, obstacles=obstacles, ground=p.ground,
                                    walls=p.walls, contact_passes=p.contact_passes)
        self.kernels = solver.kernels(self.layout)
        self.contact_kernels = contacts.kernels(self.layout) if self.contacts_on else None
        self.bodies_pack = solver.bodies_pack(jacobi, self.angles_on, obstacles)(
            **{name: getattr(self, name) for name in solver.body_arrays(jacobi, self.angles_on, obstacles)})
        measures = solver.MEASURE_ARRAYS + (("chain_terms",) if self.angles_on else ())
        self.measures_pack = solver.measures_pack(self.angles_on)(**{name: getattr(self, name) for name in measures})

    @property
    def np_float(self):
        return sandbox.runtime.np_float()

    @property
    def contacts_on(self):
        """Body contacts are projected: switched on and more than one body."""
        return self.p.body_contacts and self.bodies.n_bodies > 1

    @property
    def reach(self):
        """The largest reach s (r_i + r_j) of a contact: the grid's cells are at least this wide."""
        return float(2.0 * self.p.contact_scale * self.bodies.radius.max())

    @property
    def angles_on(self):
        return self.p.angle_constraints and len(self.bodies.chains) > 0

    def initialize(self):
        self.x.from_numpy(self.bodies.x.astype(self.np_float))
        solver.start_verlet(self.x, self.v0, self.x_prev, self.p.dt, self.p.gravity)

    def load_state(self, x, x_prev=None):
        """Put the particles at ``x`` (N, 2), with previous positions ``x_prev`` (default: at rest);
        the guard then measures energy growth from this state."""
        x = np.asarray(x, dtype=self.np_float)
        self.x.from_numpy(x)
        self.x_prev.from_numpy(x if x_prev is None else np.asarray(x_prev, dtype=self.np_float))
        self.state_changed()

    # -- stepping --
    def coefficients(self, dt=None):
        """The scalar coefficients of the kernels for this frame (the mouse's target included), for
        substeps of dt (default: the parameter's): one pack per scene, updated in place."""
        p = self.p
        values = dict(
            iterations=p.iterations, dt=p.dt if dt is None else dt, gravity=p.gravity, damping=p.damping,
            friction=p.friction, half_width=p.box_width / 2, n_steps=p.stairs, step_depth=p.step_depth,
            step_height=p.step_height, drag_index=self.drag_index, drag_x=float(self.drag_target[0]),
            drag_y=float(self.drag_target[1]), contact_scale=p.contact_scale)
        if getattr(self, "_coefficients", None) is None:
            self._coefficients = solver.Coefficients(**values)
        return refill(self._coefficients, **values)

    def contact_grid(self, x, margin=0.0):
        """The Contacts pack for particles at x (N, 2) that move at most ``margin`` before the next
        call: a grid over their bounding box grown by margin and a cell, of cells the reach wide,
        or wider where that would take more cells than the arrays hold (the grid clamps what lies
        outside into its edge cells, so any box is correct; a tight one is fast)."""
        h = self.reach
        lo, hi = x.min(axis=0) - margin - h, x.max(axis=0) + margin + h
        size = hi - lo
        cells = self.cell_count.shape[0]
        h = max(h, float(np.sqrt(size[0] * size[1] / cells)))
        while math.ceil(size[0] / h) * math.ceil(size[1] / h) > cells:
            h *= 1.05
        geometry = dict(x0=float(lo[0]), y0=float(lo[1]), h=h, nx=max(1, math.ceil(size[0] / h)),
                        ny=max(1, math.ceil(size[1] / h)))
        if getattr(self, "_contacts", None) is None:
            self._contacts = contacts.Contacts(
                body_of=self.body_of, point_cell=self.point_cell, cell_count=self.cell_count,
                cell_start=self.cell_start, order=self.order, partners=self.partners,
                contact_share=self.contact_share, contact_delta=self.contact_delta, **geometry)
        return refill(self._contacts, **geometry)

    def advance(self):
        p = self.p
        if self.contacts_on:
            x, x_prev = self.x.to_numpy().astype(np.float64), self.x_prev.to_numpy().astype(np.float64)
            parts = self.contact_parts(x, x_prev)
            frame = p.substeps * p.dt
            travel = (float(np.linalg.norm(x - x_prev, axis=1).max()) / p.dt + p.gravity * frame) * frame
            g = self.contact_grid(x, travel)
            substeps = p.substeps * parts
            k = self.coefficients(p.dt / parts)
            if parts > 1:
                solver.rescale_verlet(self.x, self.x_prev, 1.0 / parts)
            for step in range(substeps):
                self.contact_kernels.advance_with_contacts(self.bodies_pack, g, k, substeps - step)
            if parts > 1:
                solver.rescale_verlet(self.x, self.x_prev, float(parts))
            return p.substeps * p.dt
        self.kernels.advance_bodies(self.bodies_pack, self.coefficients(), p.substeps)
        return p.substeps * p.dt

    def approach_speed(self, x=None, x_prev=None):
        """A bound on how fast two particles can close in on each other this frame: the diagonal
        of the box that holds every particle's velocity (|v_i - v_j| can be no larger; the held
        hand counted at the speed that takes it to the mouse in one frame), plus g T_frame, as
        much as gravity can add between a body the ground has stopped and one still falling."""
        p = self.p
        if x is None:
            x, x_prev = self.x.to_numpy().astype(np.float64), self.x_prev.to_numpy().astype(np.float64)
        v = (x - x_prev) / p.dt
        frame = p.substeps * p.dt
        if self.drag_index >= 0:
            v[self.drag_index] = (self.drag_target - x[self.drag_index]) / frame
        return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)) + p.gravity * frame)

    def contact_parts(self, x=None, x_prev=None):
        """Parts each substep of this frame is split into, so that no two particles close in by
        more than half the smallest reach in one part: ⌈2 u dt / min reach⌉, at most contact_split.
        That keeps one part's overlaps shallow enough for the passes, and no disc can cross
        another between two searches."""
        p = self.p
        smallest_reach = 2.0 * p.contact_scale * float(self.bodies.radius.min())
        need = math.ceil(2.0 * self.approach_speed(x, x_prev) * p.dt / smallest_reach)
        return int(min(max(need, 1), p.contact_split))

    # -- measuring --
    def measure(self):
        p = self.p
        self.kernels.measure_terms(self.bodies_pack, self.measures_pack, self.coefficients())
        terms = self.particle_terms.to_numpy().astype(np.float64)
        errors = self.stick_terms.to_numpy().astype(np.float64)
        x, x_prev = self.x.to_numpy().astype(np.float64), self.x_prev.to_numpy().astype(np.float64)
        momentum = self.bodies.mass @ ((x - x_prev) / p.dt)
        kinetic, potential = terms[:, 0].sum(), terms[:, 1].sum()
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.total": kinetic + potential,
            "momentum.x": momentum[0], "momentum.y": momentum[1],
            "constraint.max_rel_error": errors.max(initial=0.0),
            "constraint.rms_rel_error": math.sqrt(np.mean(errors ** 2)) if len(errors) else 0.0,
            "penetration.max": terms[:, 2].max(initial=0.0),
        }
        if self.angles_on:
            out["angle.max_violation"] = self.chain_terms.to_numpy().astype(np.float64).max()
        if self.contacts_on:
            self._survey(contacts.MEASURE, self.partners)
            terms = self.contact_terms.to_numpy().astype(np.float64)
            out["contact.count"] = terms[:, 0].sum() / 2
            out["contact.max_overlap"] = terms[:, 1].max(initial=0.0)
        return out

    def _survey(self, mode, listing):
        x = self.x.to_numpy().astype(np.float64)
        self.contact_kernels.survey_contacts(self.bodies_pack, self.contact_grid(x), self.contact_terms, listing,
                                             self.p.contact_scale, mode)

    def contact_pairs(self, most=32):
        """The touching pairs (i, j), i < j, of particles of different bodies as the grid finds
        them, sorted, (P, 2); at most ``most`` partners a particle (tests, inspection)."""
        if not self.contacts_on:
            return np.zeros((0, 2), dtype=np.int64)
        n = len(self.bodies.x)
        listing = ti.ndarray(dtype=ti.i32, shape=(n, most + 1))
        self._survey(contacts.LIST, listing)
        partners = listing.to_numpy()
        pairs = [(i, j) for i in range(n) for j in partners[i, 1:1 + min(partners[i, 0], most)] if i < j]
        return np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2)

    def energy_scale(self):
        """The energy the mouse can give the bodies: lifting all of them through the view's height H
        and sweeping them across it in one frame, Σm (g H + (H / T_frame)² / 2). Energy growing past
        this is not the mouse's doing but an explosion."""
        x0, y0, x1, y1 = self.view
        height, frame = y1 - y0, self.p.substeps * self.p.dt
        return float(self.bodies.mass.sum() * (max(self.p.gravity, 1.0) * height + 0.5 * (height / frame) ** 2))

    def stability_limit(self):
        x, x_prev = self.x.to_numpy(), self.x_prev.to_numpy()
        step = float(np.linalg.norm(x - x_prev, axis=1).max())
        r = float(self.bodies.radius.min())
        return (f"largest move per substep |x - x*| = {step:.3g} m against the smallest particle radius "
                f"{r:.3g} m ({'below' if step <= r else 'above'}: thin surfaces could be stepped through)")

    def state(self):
        x, x_prev = self.x.to_numpy(), self.x_prev.to_numpy()
        return {"x": x, "x_prev": x_prev, "v": (x - x_prev) / self.p.dt}

    # -- drawing --
    @property
    def view(self):
        w = self.p.box_width / 2
        top = max(1.5 * w, float(self.bodies.x[:, 1].max()) + 1.0, self.p.stairs * self.p.step_height + 1.0)
        if self.p.body == "rope":
            span = self.p.links * self.p.link_length
            return (self.p.start_x - 0.2 * span, self.p.start_y - 1.1 * span,
                    self.p.start_x + 1.2 * span, self.p.start_y + 0.2 * span)
        return (-w, -0.05 * top, w, top)

    def draw(self, canvas):
        p = self.p
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        solid = (0.55, 0.5, 0.45)
        if p.ground:
            canvas.polygon(np.array([[x0 - 1, y0 - 1], [x1 + 1, y0 - 1], [x1 + 1, 0.0], [x0 - 1, 0.0]]), solid)
        if p.stairs:
            left = -p.box_width / 2
            k = np.arange(p.stairs)
            edges = left + np.stack([k, k + 1], axis=1).reshape(-1) * p.step_depth   # each step's two x
            tops = np.repeat((p.stairs - k) * p.step_height, 2)
            canvas.polygon(np.vstack([[left, 0.0], np.stack([edges, tops], axis=1),
                                      [edges[-1], 0.0]]), solid)
        if hasattr(self, "circles"):
            c = model.parse_obstacles(p.obstacles)
            canvas.discs(c[:, :2], c[:, 2], solid)
        if p.walls:
            w = p.box_width / 2
            canvas.lines(np.array([[-w, 0.0], [w, 0.0]]), np.array([[-w, y1], [w, y1]]), 0.02 * (y1 - y0) / 8,
                         (0.3, 0.3, 0.3))
        x = self.x.to_numpy()
        width = float(self.bodies.radius.min()) * 1.2
        canvas.segments(x, self.bodies.sticks.astype(np.int32), width, (0.2, 0.2, 0.25))
        canvas.discs(x, self.bodies.radius, (0.15, 0.35, 0.75))
