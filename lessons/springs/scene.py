"""Mass-spring systems: point masses joined by damped springs — cloth, foam, a chain — and five
time integrators, from explicit Euler to the implicit Euler of Baraff & Witkin (1998).

The lecture's spring, on p from q, d = p - q, d̂ = d/|d|, rest length r:

    f = -k_s (|d| - r) d̂                      (the elastic part; q gets the opposite)
    f = -(k_s (|d| - r) + k_d (v_p - v_q)·d̂) d̂   (with the velocity-dependent damping it asks for)

Forces are gathered per point through an adjacency list (one parallel loop, no float atomics: the
result is bit-identical for any thread count). A substep of explicit or symplectic Euler is one
parallel loop, of velocity Verlet two, of RK4 four, and several substeps share a kernel launch;
implicit Euler is an assembly, a conjugate-gradient solve (sandbox/cg.py) and a finishing loop.
The formulas are in formulas.py, the kernels in integrators.py, the network in network.py; this
module holds the scene. See README.md for the formulas, the stability limits and the presets.
"""
import math

import numpy as np
import taichi as ti

import sandbox
from sandbox import Param, ParamError
from sandbox.cg import BlockSparseMatrix, ConjugateGradient
from sandbox.runtime import np_float

from . import network as topology
from .integrators import (DRAG, DT, FRICTION, GRAVITY, K_D, K_S, MASS, OB_RADIUS, OB_SPEED, OB_STOP, OB_X, OB_Y,
                          T0, UNROLL, EulerState, Model, RK4State, VerletState, accelerations, euler_frame,
                          implicit_assemble, implicit_finish, measure_cells, measure_terms, rk4_frame, set_velocity,
                          spring_forces, stiffness_product, verlet_frame)

vec2 = sandbox.vec2

INTEGRATORS = ("explicit_euler", "symplectic_euler", "verlet", "rk4", "implicit_euler")
#: dt·ω below which each integrator is stable on an undamped spring (REFERENCES.md); explicit
#: Euler is stable for no dt, implicit Euler for every dt.
#: Lanczos steps per estimate of ω_max (the top of a cloth's spectrum is clustered; warm starts help).
LANCZOS_STEPS = 60
STABILITY_LIMITS = {"explicit_euler": 0.0, "symplectic_euler": 2.0, "verlet": 2.0, "rk4": 2.0 * math.sqrt(2.0)}


@sandbox.register("springs")
class Springs(sandbox.Scene):
    """A mass-spring network (a grid by default) under gravity, with pins, ground and obstacle.

    ``sandbox.load("springs", preset, network=Network(...), **params)`` simulates a network of
    one's own instead of the grid (see lessons/springs/network.py); it is checked like the
    parameters, before anything is allocated.
    """

    PARAMS = (
        Param("nx", 32, "grid points along x (a chain when ny = 1)", low=1, high=2048),
        Param("ny", 32, "grid points along y", low=1, high=2048),
        Param("spacing", 1 / 31, "rest distance between grid neighbours", "m", low=0.0, high=100.0, low_open=True),
        Param("origin_x", -0.5, "x of the grid's bottom-left point before rotation", "m", low=-1e3, high=1e3),
        Param("origin_y", 0.6, "y of the grid's bottom-left point before rotation", "m", low=-1e3, high=1e3),
        Param("angle", 0.0, "rotation of the grid about its centre", "rad", low=-7.0, high=7.0),
        Param("structural", True, "springs to the right and upper neighbours"),
        Param("shear", True, "springs along both diagonals of every cell"),
        Param("bend", True, "springs two grid steps out along rows and columns"),
        Param("pin", "top_corners", "which points are fixed", choices=topology.PINS),
        Param("integrator", "symplectic_euler", "time integrator", choices=INTEGRATORS),
        Param("dt", 1 / 2400, "seconds per substep", "s", low=0.0, high=1.0, low_open=True),
        Param("substeps", 40, "substeps per frame", low=1, high=100_000),
        Param("k_s", 500.0, "spring stiffness", "N/m", low=0.0, high=1e12, interactive=True),
        Param("k_d", 0.02, "spring damping along the spring", "N s/m", low=0.0, high=1e9, interactive=True),
        Param("mass", 0.002, "mass of each point", "kg", low=0.0, high=1e9, low_open=True),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1e4, interactive=True),
        Param("drag", 0.1, "air drag rate c: a = g - c v", "1/s", low=0.0, high=1e6, interactive=True),
        Param("ground", True, "collide with the ground y = 0"),
        Param("friction", 0.5, "Coulomb friction of the ground", low=0.0, high=100.0, interactive=True),
        Param("obstacle", False, "a disc that comes down from above and pushes the points away"),
        Param("obstacle_x", 0.0, "disc centre x", "m", low=-1e3, high=1e3),
        Param("obstacle_y", 2.0, "disc centre y at t = 0", "m", low=-1e3, high=1e3),
        Param("obstacle_radius", 0.3, "disc radius", "m", low=0.0, high=1e3, low_open=True),
        Param("obstacle_speed", 0.0, "downward speed of the disc", "m/s", low=0.0, high=1e3),
        Param("obstacle_stop", 0.0, "the disc's centre stops at this height", "m", low=-1e3, high=1e3),
        Param("mode", 0, "start a chain (ny = 1) in its n-th longitudinal normal mode (0: at rest)", low=0,
              high=10_000),
        Param("amplitude", 0.01, "displacement amplitude of that mode", "m", low=0.0, high=100.0),
        Param("cg_tolerance", 1e-4, "implicit Euler: CG stops at |r| <= tol |b|", low=0.0, high=1.0, low_open=True,
              interactive=True),
        Param("cg_max_iterations", 200, "implicit Euler: CG iteration cap", low=1, high=100_000, interactive=True),
        Param("cg_warm_start", True, "implicit Euler: start CG from the previous substep's Δv", interactive=True),
        Param("serial_points", 256, "networks of at most this many points run a whole frame in one single-threaded "
              "kernel launch (explicit methods; the result is bit-identical)", low=0, high=10**9),
    )
    _jelly = dict(nx=12, ny=12, spacing=0.05, origin_x=-0.275, origin_y=0.35, angle=0.35, pin="none",
                  k_s=2000.0, k_d=0.05, mass=0.01, dt=1 / 2400, substeps=40, friction=0.8)
    PRESETS = {
        "default": {},
        "cloth": {},
        "jelly": _jelly,
        "stiff": dict(k_s=50_000.0),
        "inversion": dict(_jelly, angle=0.0, origin_y=0.0, obstacle=True, obstacle_y=1.2, obstacle_radius=0.35,
                          obstacle_speed=1.0, obstacle_stop=0.38, k_d=0.5, friction=2.0),
        "structural_only": dict(_jelly, shear=False, bend=False),
        "chain": dict(nx=16, ny=1, spacing=0.1, origin_x=-0.75, origin_y=1.0, pin="ends", bend=False, gravity=0.0,
                      drag=0.0,
                      ground=False, k_s=100.0, k_d=0.0, mass=0.01, mode=1, amplitude=0.02, integrator="verlet",
                      dt=1e-3, substeps=10),
        "big_cloth": dict(nx=128, ny=128, spacing=1 / 127, mass=0.002 / 16, dt=1 / 12000, substeps=200),
    }
    PRESET_DOCS = {
        "default": "the cloth",
        "cloth": "a 32 × 32 cloth hanging from its two top corners (springs near the pins over-stretch)",
        "jelly": "a 12 × 12 foam block with shear and bend springs dropped on its corner onto the ground",
        "stiff": "the cloth with k_s 100× larger: dt·ω_max far past 2, explicit methods explode, implicit Euler does not",
        "inversion": "the jelly crushed by a heavy disc until cells turn inside out (elements.inverted)",
        "structural_only": "the jelly without shear and bend springs: 'not enough', it shears flat",
        "chain": "16 points fixed at both ends, oscillating in its lowest longitudinal mode "
                 "ω = 2 √(k/m) sin(π / (2 (N - 1)))",
        "big_cloth": "a 128 × 128 cloth (16,384 points, about 97,000 springs)",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "Σ k_s (|d| - r)²/2 over the springs (J)",
        "energy.total": "kinetic + potential + elastic (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "constraint.max_rel_error": "largest spring strain |(|d| - r)/r|",
        "elements.inverted": "cells with negative signed area (turned inside out)",
        "cg.iterations": "implicit Euler: CG iterations per substep, mean over the frame",
        "cg.residual": "implicit Euler: largest relative CG residual |b - A Δv|/|b| of the frame",
    }
    grab_radius = 0.1
    REPORT_QUICK_SKIP = ("big_cloth",)  # 200 substeps of 16,384 points a frame

    def __init__(self, scene="default", network=None, **overrides):
        self._custom_network = network
        super().__init__(scene, **overrides)

    # -- setting up ---------------------------------------------------------------------------
    def make_network(self, p):
        """The network the parameters (or the ``network=`` given at load) describe, checked."""
        if self._custom_network is not None:
            return self._custom_network.check()
        return topology.grid(p.nx, p.ny, p.spacing, (p.origin_x, p.origin_y), p.angle, p.structural, p.shear,
                             p.bend, p.pin).check()

    def validate(self, p):
        net = self.make_network(p)
        if p.mode > 0:
            if self._custom_network is not None or p.ny != 1 or p.pin not in ("none", "ends"):
                raise ParamError(f"mode={p.mode} needs a chain: ny = 1 (got {p.ny}) and pin none or ends "
                                 f"(got {p.pin!r})")
            modes = p.nx - 2 if p.pin == "ends" else p.nx - 1  # free points; a free chain also translates
            if p.mode > modes:
                raise ParamError(f"mode={p.mode} is not a mode of a chain of {p.nx} points with pin={p.pin}; "
                                 f"allowed: 1..{modes}")
        if len(net.pinned) == len(net.points):
            raise ParamError(f"pin={p.pin!r} fixes every point; nothing could move")
        self.network = net

    def build(self):
        net, n, m = self.network, len(self.network.points), len(self.network.springs)
        self.n_points, self.n_springs = n, m
        self.x = self.array("x", n, "vec2")
        self.v = self.array("v", n, "vec2")
        self.kinematic = self.array("kinematic", n, "int")
        self.springs = self.array("springs", m, "ivec2")
        self.rest = self.array("rest", m)
        start, other, spring = net.adjacency()
        self.adj_start = self.array("adj_start", n + 1, "int")
        self.adj_other = self.array("adj_other", 2 * m, "int")
        self.adj_rest = self.array("adj_rest", 2 * m)
        integrator = self.p.integrator
        self.model = Model(kinematic=self.kinematic, adj_start=self.adj_start, adj_other=self.adj_other,
                           adj_rest=self.adj_rest)
        if integrator in ("explicit_euler", "symplectic_euler"):  # ping-pong buffers
            self.x_next = self.array("x_next", n, "vec2")
            self.v_next = self.array("v_next", n, "vec2")
            # One pack for each way round: an odd number of substeps in a launch swaps the roles.
            self.euler_states = {id(self.x): EulerState(x=self.x, v=self.v, x_next=self.x_next, v_next=self.v_next),
                                 id(self.x_next): EulerState(x=self.x_next, v=self.v_next, x_next=self.x,
                                                             v_next=self.v)}
        elif integrator == "verlet":
            self.a = self.array("a", n, "vec2")
            self.v_predicted = self.array("v_predicted", n, "vec2")
            self.verlet_state = VerletState(x=self.x, v=self.v, v_predicted=self.v_predicted, a=self.a)
        elif integrator == "rk4":
            buffers = {name: self.array(name, n, "vec2") for name in ("xa", "va", "xb", "vb", "kx", "kv")}
            self.rk4_state = RK4State(x=self.x, v=self.v, **buffers)
        else:
            self.matrix = BlockSparseMatrix.from_neighbours(start, other, self.array)
            self.b = self.array("b", n, "vec2")
            self.dv = self.array("dv", n, "vec2")
            self.cg = ConjugateGradient(n, self.array)
        self.spring_terms = self.array("spring_terms", (m, 2))
        self.point_terms = self.array("point_terms", (n, 2))
        if len(net.cells):
            self.cells = self.array("cells", (len(net.cells), 4), "int")
            self.cell_areas = self.array("cell_areas", len(net.cells))
            self.cells.from_numpy(net.cells.astype(np.int32))
        fl = np_float()
        kinematic = np.zeros(n, np.int32)
        kinematic[net.pinned] = 1
        self.kinematic.from_numpy(kinematic)
        self.springs.from_numpy(net.springs.astype(np.int32))
        self.rest.from_numpy(net.rest.astype(fl))
        self.adj_start.from_numpy(start.astype(np.int32))
        self.adj_other.from_numpy(other.astype(np.int32))
        self.adj_rest.from_numpy(net.rest[spring].astype(fl))
        self._degree = net.stiffness_degree()
        self._omega, self._omega_vector = None, None
        self._omega_x = ti.ndarray(vec2, n)  # the positions ω_max is estimated at

    def initial_positions(self):
        """The rest positions, plus the chain's normal mode u_i along the chain where mode > 0:
        ends fixed, u_i = A sin(n π i/(N - 1)); ends free, u_i = A cos(n π (i + ½)/N)."""
        p, x = self.p, self.network.points.copy()
        if p.mode > 0:
            i, n = np.arange(p.nx), p.nx
            u = np.sin(p.mode * np.pi * i / (n - 1)) if p.pin == "ends" else np.cos(p.mode * np.pi * (i + 0.5) / n)
            x += p.amplitude * u[:, None] * np.array([np.cos(p.angle), np.sin(p.angle)])
        return x

    def mode_frequency(self):
        """ω of the chain's excited mode (rad/s): ends fixed 2 √(k/m) sin(n π/(2 (N - 1))), ends free
        2 √(k/m) sin(n π/(2 N)) (N points, nearest-neighbour springs: with bend springs on, as
        ``sandbox.load("springs", "chain", bend=True)``, the modes are others)."""
        p = self.p
        steps = p.nx - 1 if p.pin == "ends" else p.nx
        return 2.0 * math.sqrt(p.k_s / p.mass) * math.sin(p.mode * math.pi / (2 * steps))

    def initialize(self):
        self._cg_iterations, self._cg_residuals = [], []
        self.set_state(self.initial_positions(), np.zeros((self.n_points, 2)))

    def set_state(self, x, v):
        """Start from positions and velocities (N, 2) of one's own (tests, exercises): the guard
        measures energy growth from this state on."""
        fl = np_float()
        self.x.from_numpy(np.asarray(x, dtype=fl))
        self.v.from_numpy(np.asarray(v, dtype=fl))
        if self.p.integrator == "implicit_euler":
            self.dv.fill(0.0)
        if self.p.integrator == "verlet":
            accelerations(self.x, self.v, self.a, self.model, self.coefficients(self.time), self.drag_index)
        self.state_changed()

    # -- time stepping --------------------------------------------------------------------------
    def coefficients(self, t):
        """The scalars the kernels read, at time t (their indices K_S, K_D, ... are in integrators.py)."""
        p = self.p
        c = np.zeros(13, dtype=np_float())
        c[[K_S, K_D, MASS, GRAVITY, DRAG, FRICTION, DT, T0]] = p.k_s, p.k_d, p.mass, p.gravity, p.drag, \
            p.friction, p.dt, t
        c[[OB_X, OB_Y, OB_SPEED, OB_STOP, OB_RADIUS]] = p.obstacle_x, p.obstacle_y, p.obstacle_speed, \
            p.obstacle_stop, p.obstacle_radius
        return c

    def obstacle_at(self, t):
        """(x, y) of the disc's centre at time t: it comes down at obstacle_speed until obstacle_stop
        (as ``contacts`` computes it in the kernels)."""
        p = self.p
        y = p.obstacle_y - p.obstacle_speed * t
        return p.obstacle_x, (y if y > p.obstacle_stop else min(p.obstacle_y, p.obstacle_stop))

    @property
    def serial(self):
        """Whether whole frames run in one single-threaded launch (small networks, explicit methods)."""
        return self.n_points <= self.p.serial_points and self.p.integrator != "implicit_euler"

    def advance(self):
        p = self.p
        frame_time = p.substeps * p.dt
        if self.drag_index >= 0:  # the grabbed point moves to the target in a straight line this frame
            x = self.x.to_numpy()[self.drag_index]
            vx, vy = (np.asarray(self.drag_target) - x) / frame_time
            set_velocity(self.v, self.drag_index, float(vx), float(vy))
        c = self.coefficients(self.time)
        if self.serial:
            if p.integrator in ("explicit_euler", "symplectic_euler"):
                euler_frame(self.euler_states[id(self.x)], self.model, c, self.drag_index, p.substeps,
                            p.integrator == "symplectic_euler", p.ground, p.obstacle, 1, True)
            elif p.integrator == "verlet":
                verlet_frame(self.verlet_state, self.model, c, self.drag_index, p.substeps, p.ground, p.obstacle, 1,
                             True)
            else:
                rk4_frame(self.rk4_state, self.model, c, self.drag_index, p.substeps, p.ground, p.obstacle, 1, True)
            return frame_time
        if p.integrator == "implicit_euler":
            self._cg_iterations, self._cg_residuals = [], []
            for s in range(p.substeps):
                c[T0] = self.time + s * p.dt
                self.implicit_substep(c)
            return frame_time
        done = 0
        while done < p.substeps:  # UNROLL substeps per launch, then the rest in one launch
            unroll = min(UNROLL[p.integrator], p.substeps - done)
            c[T0] = self.time + done * p.dt
            if p.integrator in ("explicit_euler", "symplectic_euler"):
                euler_frame(self.euler_states[id(self.x)], self.model, c, self.drag_index, 1,
                            p.integrator == "symplectic_euler", p.ground, p.obstacle, unroll, False)
                if unroll % 2:
                    self.x, self.x_next, self.v, self.v_next = self.x_next, self.x, self.v_next, self.v
            elif p.integrator == "verlet":
                verlet_frame(self.verlet_state, self.model, c, self.drag_index, 1, p.ground, p.obstacle, unroll, False)
            else:
                rk4_frame(self.rk4_state, self.model, c, self.drag_index, 1, p.ground, p.obstacle, unroll, False)
            done += unroll
        return frame_time

    def implicit_substep(self, c):
        """One Baraff–Witkin step: assemble, solve A Δv = b by CG from the last Δv, move."""
        p = self.p
        self.assemble_system(c)
        if not p.cg_warm_start:
            self.dv.fill(0.0)
        iterations, residual = self.cg.solve(self.matrix, self.b, self.dv, p.cg_tolerance, p.cg_max_iterations)
        self._cg_iterations.append(iterations)
        self._cg_residuals.append(residual)
        implicit_finish(self.x, self.v, self.dv, self.model, c, self.drag_index, p.ground, p.obstacle)

    def assemble_system(self, c):
        """The implicit step's matrix (self.matrix) and right-hand side (self.b) at the current state;
        c: the coefficients (``coefficients``)."""
        implicit_assemble(self.x, self.v, self.model, self.matrix.blocks, self.b, c, self.drag_index)

    def release(self):
        """Let go of the dragged point; a pinned one stays where the mouse left it."""
        if self.drag_index in self.network.pinned:
            set_velocity(self.v, self.drag_index, 0.0, 0.0)
        super().release()

    # -- measuring -------------------------------------------------------------------------------
    def measure(self):
        p = self.p
        measure_terms(self.x, self.v, self.springs, self.rest, self.spring_terms, self.point_terms, p.k_s, p.mass,
                      p.gravity)
        springs = self.spring_terms.to_numpy().astype(np.float64)
        points = self.point_terms.to_numpy().astype(np.float64)
        v = self.v.to_numpy().astype(np.float64)
        kinetic, potential = points.sum(axis=0)
        elastic = springs[:, 0].sum()
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.total": kinetic + potential + elastic,
            "momentum.x": p.mass * v[:, 0].sum(), "momentum.y": p.mass * v[:, 1].sum(),
            "constraint.max_rel_error": springs[:, 1].max(),
            "elements.inverted": float(np.count_nonzero(self.cell_area_values() < 0.0)),
        }
        if p.integrator == "implicit_euler":
            out["cg.iterations"] = float(np.mean(self._cg_iterations)) if self._cg_iterations else 0.0
            out["cg.residual"] = float(np.max(self._cg_residuals)) if self._cg_residuals else 0.0
        return out

    def cell_area_values(self):
        """Signed area of every cell (m²); empty for networks without cells."""
        if not len(self.network.cells):
            return np.zeros(0)
        measure_cells(self.x, self.cells, self.cell_areas)
        return self.cell_areas.to_numpy().astype(np.float64)

    def forces(self, damping=True):
        """The spring forces on every point at the current state, (N, 2) newtons (without their
        damping part if ``damping`` is False)."""
        out = ti.ndarray(vec2, self.n_points)
        spring_forces(self.x, self.v, out, self.model, self.p.k_s, self.p.k_d if damping else 0.0)
        return out.to_numpy().astype(np.float64)

    def omega_max(self):
        """ω_max = √λ_max(M⁻¹K) at the state the guard's energy reference was taken (the start, or
        the last ``state_changed``), K the springs' stiffness there: a Lanczos estimate (from below,
        warm-started from the last estimate's vector), whose exact value for one spring is √(2 k_s/m).
        Computed when first asked for (the guard asks on its first check), then kept."""
        if self._omega is None:
            n = self.n_points
            u_in, u_out = ti.ndarray(vec2, n), ti.ndarray(vec2, n)
            fl = np_float()

            def apply(u):
                u_in.from_numpy(u.astype(fl))
                stiffness_product(self._omega_x, u_in, u_out, self.model, self.p.k_s, self.p.mass)
                return u_out.to_numpy()

            mass = np.full(n, self.p.mass)
            mass[self.network.pinned] = 0.0
            steps = LANCZOS_STEPS if self._omega_vector is None else LANCZOS_STEPS // 3  # a warm start needs fewer
            lam, self._omega_vector = sandbox.guard.lanczos_top(apply, mass, self._omega_vector, steps=steps)
            self._omega = math.sqrt(max(lam, 0.0))
        return self._omega

    def omega_bound(self):
        """Gershgorin's bound ω_max <= √(k_s/m · max_i Σ_s (1 + [j free])) at rest: exact for one
        spring and close on a chain, far too high on a cloth."""
        return math.sqrt(self.p.k_s / self.p.mass * self._degree)

    def dt_omega(self):
        """z = dt ω_max with the Lanczos estimate of ω_max (:meth:`omega_max`)."""
        return self.p.dt * self.omega_max()

    def state_changed(self, rebase_energy=True):
        if rebase_energy:  # estimated when first needed, from this state (not a later one)
            self._omega = None
            self._omega_x.copy_from(self.x)
        super().state_changed(rebase_energy)

    def set_param(self, name, value):
        super().set_param(name, value)
        if name == "k_s":  # estimated again when needed, at the state the guard last accepted
            self._omega = None
            self._omega_x.copy_from(self.x)

    def stability_limit(self):
        integrator = self.p.integrator
        if integrator == "implicit_euler":
            return None
        z, bound = self.dt_omega(), self.p.dt * self.omega_bound()
        if integrator == "explicit_euler":
            return (f"dt·ω_max = {z:.3g} (Lanczos estimate): explicit Euler multiplies an undamped spring's energy "
                    "by (1 + (dt·ω)²) every step, at any dt (symplectic Euler and Verlet need dt·ω < 2)")
        limit = STABILITY_LIMITS[integrator]
        return sandbox.guard.Limit(z, limit, "Lanczos estimate",
                                   needs=f"{integrator} needs dt·ω < {limit:.3g} on every mode; the Gershgorin bound "
                                         f"√(k_s/m · Σ(1 + [far end free])) gives dt·ω <= {bound:.3g}")

    @property
    def energy_growth(self):
        """How far energy.total may rise (in energy_scale units): 0.5 plus the excursion a stable
        run legitimately has at z = dt·ω_max (the Lanczos estimate) — symplectic Euler conserves
        Q = E − (dt/2) ∇U·v, so E swings by up to (1 + z/2)/(1 - z/2); Verlet's E by up to
        1/(1 - z²/4) (REFERENCES.md). A moving obstacle does work on the body, so there only
        finiteness is checked (None)."""
        if self.p.obstacle and self.p.obstacle_speed > 0:
            return None
        z = self.dt_omega()
        if self.p.integrator == "symplectic_euler" and z < 2.0:
            return 0.5 + (1 + z / 2) / (1 - z / 2) - 1
        if self.p.integrator == "verlet" and z < 2.0:
            return 0.5 + 1 / (1 - z * z / 4) - 1
        return 0.5

    def energy_scale(self):
        # The initial energy, or the weight times the body's height where that is larger.
        x = self.network.points
        height = float(x[:, 1].max() - x[:, 1].min()) if len(x) else 0.0
        weight_height = self.p.mass * len(x) * self.p.gravity * max(height, float(np.abs(x[:, 1]).max()))
        return max(abs(self._reference_energy or 0.0), weight_height, 1e-12)

    def state(self):
        return {"x": self.x.to_numpy(), "v": self.v.to_numpy()}

    # -- drawing ---------------------------------------------------------------------------------
    @property
    def view(self):
        x = self.network.points
        lo, hi = x.min(axis=0), x.max(axis=0)
        if self.p.ground:
            lo[1] = min(lo[1], 0.0)
        if self.p.obstacle:
            r = self.p.obstacle_radius
            lo = np.minimum(lo, [self.p.obstacle_x - r, self.p.obstacle_stop - r])
            hi = np.maximum(hi, [self.p.obstacle_x + r, self.p.obstacle_y + r])
        size = max(hi - lo) * 1.25 + 1e-3
        centre = 0.5 * (lo + hi)
        return (centre[0] - size / 2, centre[1] - size / 2, centre[0] + size / 2, centre[1] + size / 2)

    def draw(self, canvas):
        """Cells light blue, springs from blue (at rest) to red (10 % strain), pins black, and cells
        turned inside out filled red on top."""
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        if self.p.ground:
            canvas.polygon(np.array([[x0, y0], [x1, y0], [x1, 0.0], [x0, 0.0]]), (0.55, 0.5, 0.45))
        x = self.x.to_numpy().astype(np.float64)
        cells = self.network.cells
        if len(cells):
            starts, counts = np.arange(len(cells)) * 4, np.full(len(cells), 4)
            canvas.polygons(x[cells].reshape(-1, 2), starts, counts, (0.8, 0.86, 0.96))
        strain = np.clip(self.spring_strain(x) * 10, 0.0, 1.0)[:, None]
        colors = (1 - strain) * np.array([0.2, 0.3, 0.65]) + strain * np.array([0.85, 0.15, 0.1])
        width = 0.08 * float(self.network.rest.min())
        canvas.segments(x, self.network.springs, width, colors)
        if len(cells):
            inverted = np.flatnonzero(self.cell_area_values() < 0.0)
            if len(inverted):
                canvas.polygons(x[cells[inverted]].reshape(-1, 2), np.arange(len(inverted)) * 4,
                                np.full(len(inverted), 4), (0.9, 0.1, 0.1))
        if len(self.network.pinned):
            canvas.discs(x, 3 * width, (0.1, 0.1, 0.1), indices=self.network.pinned.astype(np.int32))
        if self.p.obstacle:
            canvas.discs(np.array([self.obstacle_at(self.time)]), self.p.obstacle_radius, (0.35, 0.35, 0.4))

    def spring_strain(self, x):
        a, b = self.network.springs.T
        return np.abs(np.linalg.norm(x[a] - x[b], axis=1) / self.network.rest - 1.0)
