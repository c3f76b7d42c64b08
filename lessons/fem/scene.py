"""The finite element method on linear triangles: "break the model down into tetrahedra" (triangles
in 2D). Unlike a mass-spring network, every triangle knows its own area and orientation, so it
cannot be turned inside out without the energy noticing.

Per triangle (rest positions X, current positions x, corners 0, 1, 2):

    D_m = [X₁ − X₀, X₂ − X₀]   (precomputed: D_m⁻¹ and the rest area W = det D_m / 2)
    D_s = [x₁ − x₀, x₂ − x₀]
    F   = D_s D_m⁻¹            the deformation gradient
    P   = P(F)                 the first Piola–Kirchhoff stress of the material (materials.py)
    H   = −W P D_m⁻ᵀ = [f₁ f₂],  f₀ = −f₁ − f₂   the forces on the corners

The forces of the triangles are gathered at each vertex through a vertex → (triangle, corner) list
(no atomic scatter, so a run is bit-identical for any thread count). Two integrators: symplectic
Euler (explicit, stable for dt·ω_max < 2) and implicit Euler with one Newton step per time step,
its linear system assembled in 2×2 blocks and solved by the shared conjugate-gradient solver (sandbox/cg.py).

The triangle's formulas are in elements.py, the materials in materials.py, the contacts in
contacts.py, the kernels in kernels.py and the model's arrays from the mesh in model.py; this
module holds the scene.
"""
import math

import numpy as np

import sandbox
from sandbox import Param, ParamError
from sandbox.cg import BlockSparseMatrix, ConjugateGradient

from . import mesh as meshes
from .kernels import (DAMPING, DRAG_X, DRAG_Y, DT, FRICTION, GRAVITY, LAM, MU, OB_RADIUS, OB_X, OB_Y, PLATE_VY,
                      PLATE_Y, Mesh, State, System, elastic_forces, implicit_finish, implicit_system, measure_terms,
                      symplectic_substep)
from .materials import MATERIALS, lame
from .model import (corner_blocks, linear_stiffness_product, lumped_masses, rest_geometry, shape_gradients,
                    vertex_adjacency, vertex_neighbours)

vec2 = sandbox.vec2
mat2 = sandbox.mat2

INTEGRATORS = ("symplectic_euler", "implicit_euler")
MESHES = ("beam", "disc", "blob", "file")
PINS = ("none", "left")


@sandbox.register("fem")
class Fem(sandbox.Scene):
    """An elastic body of linear triangles: a cantilever, a dropped disc, a crushed block."""

    PARAMS = (
        Param("mesh", "beam", "the body: a rectangular beam, a disc, a blob from an outline, or a file", choices=MESHES),
        Param("nx", 16, "beam: cells along its length", low=1, high=1024),
        Param("ny", 4, "beam: cells across its height", low=1, high=256),
        Param("length", 2.0, "beam: length", "m", low=0.0, high=100.0, low_open=True),
        Param("height", 0.5, "beam: height", "m", low=0.0, high=100.0, low_open=True),
        Param("radius", 0.3, "disc: radius", "m", low=0.0, high=100.0, low_open=True),
        Param("cell", 0.06, "disc and blob: element size", "m", low=0.0, high=100.0, low_open=True),
        Param("outline", "", "blob: polygon 'x,y; x,y; ...' (m), counter-clockwise; empty: a three-lobed blob"),
        Param("mesh_file", "", "file: an .npz with x (N, 2) rest positions (m) and triangles (T, 3)"),
        Param("elevation", 1.5, "height of the body's lowest rest point above the ground", "m", low=-100.0, high=100.0),
        Param("pin", "left", "pinned vertices: none, or those at the left end (a cantilever)", choices=PINS),
        Param("material", "corotated", "hyperelastic material (materials.py)", choices=MATERIALS),
        Param("youngs", 1e6, "Young's modulus E", "Pa", low=0.0, high=1e13, low_open=True, interactive=True),
        Param("poisson", 0.3, "Poisson's ratio ν", low=-1.0, high=0.5, low_open=True, high_open=True,
              interactive=True),
        Param("density", 1000.0, "mass per rest area ρ", "kg/m²", low=0.0, high=1e6, low_open=True),
        Param("integrator", "symplectic_euler", "time integrator", choices=INTEGRATORS),
        Param("dt", 1 / 600, "seconds per substep", "s", low=0.0, high=10.0, low_open=True),
        Param("substeps", 10, "substeps per frame", low=1, high=100_000),
        Param("iterations", 200, "implicit: most conjugate-gradient iterations per step", low=1, high=100_000),
        Param("tolerance", 1e-4, "implicit: CG stops at this relative residual", low=0.0, high=1.0, low_open=True),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 0.0, "mass-proportional drag rate c: a = g − c v", "1/s", low=0.0, high=1e4,
              interactive=True),
        Param("ground", False, "collide with the ground y = 0"),
        Param("friction", 0.5, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0, interactive=True),
        Param("obstacle", False, "collide with a round obstacle"),
        Param("obstacle_x", 0.0, "obstacle centre x", "m", low=-100.0, high=100.0),
        Param("obstacle_y", 0.0, "obstacle centre y", "m", low=-100.0, high=100.0),
        Param("obstacle_radius", 0.2, "obstacle radius", "m", low=0.0, high=100.0, low_open=True),
        Param("plate", False, "a heavy plate comes down on the body, rests, and lifts off"),
        Param("plate_bottom", 0.1, "plate: lowest height it comes down to", "m", low=-100.0, high=100.0),
        Param("plate_speed", 2.0, "plate: speed down and up", "m/s", low=0.0, high=1e4, low_open=True),
        Param("plate_hold", 0.3, "plate: seconds it rests at its lowest", "s", low=0.0, high=1e4),
    )
    PRESETS = {
        "default": {},
        "beam": {},
        "drop": dict(mesh="disc", pin="none", elevation=1.0, ground=True, youngs=2e5, dt=1 / 1200, substeps=20),
        "crush": dict(mesh="beam", nx=8, ny=4, length=1.0, height=0.5, pin="none", elevation=0.0,
                      ground=True, plate=True, material="neo_hookean", youngs=1e5, dt=1 / 2400,
                      substeps=40, plate_bottom=0.02, plate_speed=10.0, plate_hold=0.3, damping=10.0),
        "stiff": dict(youngs=1e9),
        "incompressible": dict(mesh="disc", pin="none", elevation=1.0, ground=True, youngs=2e5, poisson=0.49,
                               dt=1 / 3000, substeps=50),
    }
    PRESET_DOCS = {
        "default": "the cantilever beam (same as beam)",
        "beam": "a cantilever, pinned at its left end, bending under gravity",
        "drop": "an elastic disc dropped on the ground",
        "crush": "a block crushed by a heavy plate until triangles invert, then released: it recovers",
        "stiff": "the beam with E 1000× higher: symplectic Euler is stopped by the guard; "
                 "integrator=implicit_euler is stable",
        "incompressible": "the dropped disc with ν = 0.49: its area barely changes",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J; energies are per metre of depth)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "Σ W Ψ(F) (J)",
        "energy.total": "kinetic + potential + elastic (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "elements.inverted": "triangles with negative signed area",
        "area.rel_error": "(Σ signed area − Σ rest area) / Σ rest area",
        "tip.deflection": "beam: how far the tip (mid-height of the free end) has sunk below its rest height (m)",
        "solver.iterations": "implicit: CG iterations of the last step",
    }
    grab_radius = 0.1

    # -- parameters and mesh ------------------------------------------------------------------
    def validate(self, p):
        X, triangles = self.rest_mesh(p)
        meshes.check_mesh(X, triangles, where=f"mesh={p.mesh}")
        if p.plate and not p.ground:
            raise ParamError("plate=true needs ground=true: the plate crushes the body against the ground")
        self.X, self.triangles = X, meshes.counter_clockwise(X, triangles)

    @staticmethod
    def rest_mesh(p):
        """The rest mesh (X, triangles) of the parameters, lowest point at y = elevation."""
        if p.mesh == "beam":
            X, triangles = meshes.beam(p.length, p.height, p.nx, p.ny)
        elif p.mesh == "disc":
            X, triangles = meshes.disc(p.radius, p.cell)
        elif p.mesh == "blob":
            outline = meshes.parse_outline(p.outline) if p.outline.strip() else meshes.default_outline(1.0)
            X, triangles = meshes.blob(outline, p.cell)
        else:
            if not p.mesh_file:
                raise ParamError("mesh=file needs mesh_file=PATH.npz (arrays x and triangles)")
            X, triangles = meshes.load_npz(p.mesh_file)
            meshes.check_mesh(X, triangles, where=f"mesh_file={p.mesh_file}")
            X = X - [0.0, X[:, 1].min()]
        return X + [0.0, p.elevation], triangles

    @property
    def view(self):
        lo, hi = self.X.min(axis=0), self.X.max(axis=0)
        span = float((hi - lo).max())
        x0, x1 = lo[0] - 0.25 * span, hi[0] + 0.25 * span
        y0 = -0.05 * span if self.p.ground else lo[1] - (0.75 * span if self.p.pin == "left" else 0.25 * span)
        return (x0, y0, x1, max(hi[1] + 0.25 * span, y0 + 0.75 * (x1 - x0)))

    @property
    def energy_growth(self):
        """How far energy.total may rise, in energy_scale units: 0.5, plus for symplectic Euler the
        swing its E legitimately has below the limit, up to (1 + z/2)/(1 − z/2) at z = dt·ω_max (it
        conserves Q = E − (dt/2) ∇U·v, see sandbox/guard.py). The plate and the mouse do work on
        the body: no bound while they can."""
        if self.p.plate or self.drag_index >= 0:
            return None
        if self.p.integrator == "symplectic_euler":
            z = self.p.dt * self.omega_max()
            if z < 2.0:
                return 0.5 + (1 + z / 2) / (1 - z / 2) - 1
        return 0.5

    # -- allocation and state -------------------------------------------------------------------
    def build(self):
        p, X, triangles = self.p, self.X, self.triangles
        n, t = len(X), len(triangles)
        Dm_inv, area = rest_geometry(X, triangles)
        self.rest_area_np, self.grads = area, shape_gradients(Dm_inv)
        self.mass_np = lumped_masses(n, triangles, area, p.density)
        self.pinned_np = (X[:, 0] <= X[:, 0].min() + 1e-9 * max(1.0, np.ptp(X[:, 0]))) if p.pin == "left" \
            else np.zeros(n, bool)
        start, codes = vertex_adjacency(n, triangles)
        f = sandbox.runtime.np_float()
        self.x, self.v = self.array("x", n, "vec2"), self.array("v", n, "vec2")
        self.tri = self.array("triangles", t, "ivec3")
        self.rest_inverse, self.rest_area = self.array("rest_inverse", t, "mat2"), self.array("rest_area", t)
        self.mass, self.pinned = self.array("mass", n), self.array("pinned", n, "int")
        self.adjacency_start, self.adjacency = self.array("adjacency_start", n + 1, "int"), self.array("adjacency", 3 * t, "int")
        self.element_terms, self.vertex_terms = self.array("element_terms", (t, 2)), self.array("vertex_terms", (n, 2))
        self.tri.from_numpy(triangles.astype(np.int32))
        self.rest_inverse.from_numpy(Dm_inv.astype(f))
        self.rest_area.from_numpy(area.astype(f))
        self.mass.from_numpy(self.mass_np.astype(f))
        self.pinned.from_numpy(self.pinned_np.astype(np.int32))
        self.adjacency_start.from_numpy(start)
        self.adjacency.from_numpy(codes)
        self.mesh = Mesh(triangles=self.tri, rest_inverse=self.rest_inverse, rest_area=self.rest_area,
                         adjacency_start=self.adjacency_start, adjacency=self.adjacency, mass=self.mass,
                         pinned=self.pinned)
        if p.integrator == "symplectic_euler":  # the substep writes new buffers, then they swap
            self.x_next, self.v_next = self.array("x_next", n, "vec2"), self.array("v_next", n, "vec2")
            self.states = {id(self.x): State(x=self.x, v=self.v, x_next=self.x_next, v_next=self.v_next),
                           id(self.x_next): State(x=self.x_next, v=self.v_next, x_next=self.x, v_next=self.v)}
        else:
            self.stiffness = self.array("stiffness", (t, 3, 3), "mat2")
            self.rhs, self.dv = self.array("rhs", n, "vec2"), self.array("dv", n, "vec2")
            neighbour_start, neighbours = vertex_neighbours(n, triangles)
            self.matrix = BlockSparseMatrix.from_neighbours(neighbour_start, neighbours, self.array)
            self.corner_blocks = self.array("corner_blocks", (3 * t, 3), "int")
            self.corner_blocks.from_numpy(corner_blocks(triangles, start, codes, neighbour_start, neighbours))
            self.solver = ConjugateGradient(n, self.array)
            self.system = System(stiffness=self.stiffness, corner_blocks=self.corner_blocks,
                                 row_start=self.matrix.row_start, blocks=self.matrix.blocks, rhs=self.rhs, dv=self.dv)
        self.tip = self.tip_vertex()
        self._omega_max = None

    def tip_vertex(self):
        """The cantilever's tip: the vertex at mid-height of the free end (None unless a pinned beam)."""
        if self.p.mesh != "beam" or self.p.pin != "left":
            return None
        X = self.X
        right = np.flatnonzero(X[:, 0] >= X[:, 0].max() - 1e-9)
        mid = 0.5 * (X[right, 1].min() + X[right, 1].max())
        return int(right[np.argmin(np.abs(X[right, 1] - mid))])

    def initialize(self):
        f = sandbox.runtime.np_float()
        self.x.from_numpy(self.X.astype(f))
        self.v.from_numpy(np.zeros_like(self.X, dtype=f))
        self.iterations = 0
        if self.p.integrator == "implicit_euler":
            self.dv.from_numpy(np.zeros_like(self.X, dtype=f))

    def set_param(self, name, value):
        super().set_param(name, value)
        self._omega_max = None

    # -- the plate's prescribed motion -----------------------------------------------------------
    def plate_motion(self, t):
        """Height and velocity of the plate at time t: down from the body's top at plate_speed to
        plate_bottom, resting plate_hold seconds, then up again and away."""
        p = self.p
        top = float(self.X[:, 1].max())
        travel = max(top - p.plate_bottom, 0.0) / p.plate_speed
        if t < travel:
            return top - p.plate_speed * t, -p.plate_speed
        if t < travel + p.plate_hold:
            return p.plate_bottom, 0.0
        return p.plate_bottom + p.plate_speed * (t - travel - p.plate_hold), p.plate_speed

    # -- integrators ------------------------------------------------------------------------------
    def advance(self):
        p = self.p
        step = self.implicit_step if p.integrator == "implicit_euler" else self.symplectic_step
        t = self.time
        for _ in range(p.substeps):
            step(t)
            t += p.dt
        return p.substeps * p.dt

    def coefficients(self, t):
        """The scalars of the substep from t that the kernels read, at their indices MU, LAM, ...
        (kernels.py)."""
        p = self.p
        c = np.empty(13, dtype=sandbox.runtime.np_float())
        plate_y, plate_vy = self.plate_motion(t + p.dt) if p.plate else (0.0, 0.0)
        c[[MU, LAM]] = lame(p.youngs, p.poisson)
        c[[DT, GRAVITY, DAMPING, FRICTION]] = p.dt, p.gravity, p.damping, p.friction
        c[[OB_X, OB_Y, OB_RADIUS, PLATE_Y, PLATE_VY]] = p.obstacle_x, p.obstacle_y, p.obstacle_radius, plate_y, plate_vy
        c[[DRAG_X, DRAG_Y]] = self.drag_target
        return c

    def symplectic_step(self, t):
        p = self.p
        symplectic_substep(self.states[id(self.x)], self.mesh, self.coefficients(t), self.drag_index,
                           MATERIALS.index(p.material), p.ground, p.obstacle, p.plate)
        self.x, self.x_next, self.v, self.v_next = self.x_next, self.x, self.v_next, self.v

    def implicit_step(self, t):
        p = self.p
        if self.drag_index >= 0:  # the dragged vertex moves to the mouse in this step
            v = self.v.to_numpy()
            v[self.drag_index] = (self.drag_target - self.x.to_numpy()[self.drag_index]) / p.dt
            self.v.from_numpy(v)
        c = self.coefficients(t)
        self.assemble_system(c)
        # Warm start from the last step's Δv: in a steady motion it changes little.
        self.iterations, self.residual = self.solver.solve(self.matrix, self.rhs, self.dv, p.tolerance,
                                                           p.iterations)
        implicit_finish(self.x, self.v, self.dv, self.pinned, c, self.drag_index, p.ground, p.obstacle, p.plate)

    def assemble_system(self, c=None):
        """The implicit step's matrix (self.matrix) and right-hand side (self.rhs) at the current state;
        c: the substep's coefficients (:meth:`coefficients`, by default those of now)."""
        implicit_system(self.x, self.v, self.mesh, self.system, self.coefficients(self.time) if c is None else c,
                        self.drag_index, MATERIALS.index(self.p.material))

    # -- measuring ---------------------------------------------------------------------------------
    def measure(self):
        p = self.p
        mu, lam = lame(p.youngs, p.poisson)
        measure_terms(self.x, self.v, self.mesh, self.element_terms, self.vertex_terms, MATERIALS.index(p.material),
                      mu, lam, p.gravity)
        elem = self.element_terms.to_numpy().astype(np.float64)
        kinetic, potential = self.vertex_terms.to_numpy().astype(np.float64).sum(axis=0)
        elastic = float(elem[:, 0].sum())
        v = self.v.to_numpy().astype(np.float64)
        rest = float(self.rest_area_np.sum())
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.total": kinetic + potential + elastic,
            "momentum.x": float(self.mass_np @ v[:, 0]), "momentum.y": float(self.mass_np @ v[:, 1]),
            "elements.inverted": float(np.count_nonzero(elem[:, 1] < 0)),
            "area.rel_error": (float(elem[:, 1].sum()) - rest) / rest,
        }
        if self.tip is not None:
            out["tip.deflection"] = float(self.X[self.tip, 1] - self.x.to_numpy()[self.tip, 1])
        if p.integrator == "implicit_euler":
            out["solver.iterations"] = float(self.iterations)
        return out

    def elastic_forces(self):
        """The elastic vertex forces of the current positions, (N, 2) (what the integrators use)."""
        mu, lam = lame(self.p.youngs, self.p.poisson)
        if not hasattr(self, "forces"):  # allocated on first use: the integrators do not need it
            self.forces = self.array("forces", len(self.X), "vec2")
        elastic_forces(self.x, self.mesh, self.forces, MATERIALS.index(self.p.material), mu, lam)
        return self.forces.to_numpy().astype(np.float64)

    def omega_max(self):
        """The highest angular frequency of the mesh at rest, ω_max = sqrt(λ_max(M⁻¹ K)) of linear
        elasticity (every material linearises to it), K applied matrix-free to the free vertices:
        a Lanczos estimate (sandbox.guard.lanczos_top), which approaches λ_max from below."""
        if self._omega_max is None:
            mu, lam = lame(self.p.youngs, self.p.poisson)
            free = ~self.pinned_np[:, None]

            def apply(u):
                return -linear_stiffness_product(u, self.triangles, self.grads, self.rest_area_np, mu, lam) \
                    / self.mass_np[:, None] * free

            mass = np.where(self.pinned_np, 0.0, self.mass_np)
            lam_max, _ = sandbox.guard.lanczos_top(apply, mass, steps=60)
            self._omega_max = math.sqrt(max(lam_max, 0.0))
        return self._omega_max

    def stability_limit(self):
        if self.p.integrator != "symplectic_euler":
            return None
        return sandbox.guard.Limit(self.p.dt * self.omega_max(), 2.0, "Lanczos estimate, linear elasticity at rest",
                                   needs="symplectic Euler needs dt·ω_max < 2")

    def energy_scale(self):
        # The energy the body holds at the start, measured from the ground, or its weight times
        # its size where that is small.
        size = float(np.ptp(self.X, axis=0).max())
        weight = float(self.mass_np.sum()) * max(self.p.gravity, 1e-9) * size
        return max(abs(self._reference_energy or 0.0), weight, 1e-12)

    def state(self):
        return {"x": self.x.to_numpy(), "v": self.v.to_numpy()}

    def draw(self, canvas):
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        if self.p.ground:
            canvas.polygon(np.array([[x0 - 1, y0 - 1], [x1 + 1, y0 - 1], [x1 + 1, 0.0], [x0 - 1, 0.0]]),
                           (0.55, 0.5, 0.45))
        if self.p.obstacle:
            canvas.discs(np.array([[self.p.obstacle_x, self.p.obstacle_y]]), self.p.obstacle_radius, (0.45, 0.45, 0.5))
        x = self.x.to_numpy().astype(np.float64)
        corners = x[self.triangles]
        area = 0.5 * np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        ratio = np.clip(area / self.rest_area_np, 0.0, 2.0)[:, None]
        # Blue where compressed, orange where stretched, red where inverted.
        colors = np.where(ratio < 1, (1 - ratio) * [0.2, 0.4, 0.9] + ratio * [0.85, 0.85, 0.8],
                          (2 - ratio) * [0.85, 0.85, 0.8] + (ratio - 1) * [0.95, 0.6, 0.2])
        colors[area < 0] = [0.9, 0.1, 0.1]
        t = len(self.triangles)
        canvas.polygons(corners.reshape(-1, 2), np.arange(t) * 3, np.full(t, 3), colors)
        edges = np.concatenate([self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]])
        edges = np.unique(np.sort(edges, axis=1), axis=0)
        canvas.segments(x, edges, 0.004 * (x1 - x0), (0.25, 0.25, 0.3))
        if self.pinned_np.any():
            canvas.discs(x, 0.01 * (x1 - x0), (0.1, 0.1, 0.1), indices=np.flatnonzero(self.pinned_np).astype(np.int32))
        if self.p.plate:
            plate_y, _ = self.plate_motion(self.time)
            canvas.polygon(np.array([[x0 - 1, plate_y], [x1 + 1, plate_y], [x1 + 1, plate_y + 0.1 * (y1 - y0)],
                                     [x0 - 1, plate_y + 0.1 * (y1 - y0)]]), (0.35, 0.35, 0.4))
