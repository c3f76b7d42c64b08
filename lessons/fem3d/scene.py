"""The finite element method on linear tetrahedra: "break the model down into tetrahedra". Every
tetrahedron knows its rest shape, so its energy notices any deformation of it, including being
turned inside out.

Per tetrahedron (rest positions X, current positions x, corners 0..3):

    D_m = [X₁ − X₀, X₂ − X₀, X₃ − X₀]   (precomputed: D_m⁻¹ and the rest volume V = det D_m / 6)
    D_s = [x₁ − x₀, x₂ − x₀, x₃ − x₀]
    F   = D_s D_m⁻¹                     the deformation gradient
    P   = P(F)                          the first Piola–Kirchhoff stress (materials.py)
    H   = −V P D_m⁻ᵀ = [f₁ f₂ f₃],  f₀ = −f₁ − f₂ − f₃   the forces on the corners

Each substep evaluates H once per tetrahedron into its own slot, then each vertex gathers its
corners' forces through a vertex → (tetrahedron, corner) list (no atomic scatter, so a run is
bit-identical on any number of threads). Symplectic Euler integrates them, stable for
dt·ω_max < 2 with ω_max the mesh's highest frequency (power iteration on M⁻¹K); implicit Euler
solves one linearised step in 3×3 blocks with the shared conjugate-gradient solver.
"""
import math

import numpy as np

import sandbox
from sandbox import Param, ParamError
from sandbox.cg import BlockSparseMatrix, ConjugateGradient
from sandbox.view3d import Camera

from . import mesh as meshes
from .kernels import (AXIS_Y, AXIS_Z, DAMPING, DRAG_X, DRAG_Y, DRAG_Z, DT, FRICTION, GRAVITY, LAM, MU, OB_RADIUS, OB_X,
                      OB_Y, OB_Z, PLATE_VY, PLATE_Y, TWIST_ANGLE, Mesh, State, System, elastic_forces,
                      implicit_finish, implicit_system, measure_terms, symplectic_substep)
from .materials import MATERIALS, lame
from .model import (corner_blocks, linear_stiffness_product, lumped_masses, rest_geometry, shape_gradients,
                    vertex_adjacency, vertex_neighbours)

INTEGRATORS = ("symplectic_euler", "implicit_euler")
PINS = ("none", "left", "ends")


@sandbox.register("fem3d")
class Fem3d(sandbox.Scene):
    """An elastic body of linear tetrahedra: a dropped jelly cube, a cantilever, a twisted bar."""

    PARAMS = (
        Param("nx", 4, "box: cells along x", low=1, high=256),
        Param("ny", 4, "box: cells along y", low=1, high=256),
        Param("nz", 4, "box: cells along z", low=1, high=256),
        Param("length", 0.5, "box: size along x", "m", low=0.0, high=100.0, low_open=True),
        Param("height", 0.5, "box: size along y", "m", low=0.0, high=100.0, low_open=True),
        Param("depth", 0.5, "box: size along z", "m", low=0.0, high=100.0, low_open=True),
        Param("split", 5, "tetrahedra per cubic cell: 5 (mirrored cell to cell) or 6 (around one main diagonal)",
              low=5, high=6),
        Param("elevation", 0.5, "height of the body's lowest rest point above the ground", "m", low=-100.0, high=100.0),
        Param("pin", "none", "pinned vertices: none, the left end x = 0 (a cantilever), or both ends", choices=PINS),
        Param("twist_rate", 0.0, "pin=ends: the ends turn about the bar's axis at ± this rate", "rad/s",
              low=-100.0, high=100.0),
        Param("twist_max", 1.5, "pin=ends: each end turns at most this far", "rad", low=0.0, high=100.0),
        Param("material", "neo_hookean", "hyperelastic material (materials.py)", choices=MATERIALS),
        Param("youngs", 5e4, "Young's modulus E", "Pa", low=0.0, high=1e13, low_open=True, interactive=True),
        Param("poisson", 0.3, "Poisson's ratio ν", low=-1.0, high=0.5, low_open=True, high_open=True,
              interactive=True),
        Param("density", 1000.0, "mass per rest volume ρ", "kg/m³", low=0.0, high=1e6, low_open=True),
        Param("integrator", "symplectic_euler", "time integrator", choices=INTEGRATORS),
        Param("dt", 1 / 1200, "seconds per substep", "s", low=0.0, high=10.0, low_open=True),
        Param("substeps", 20, "substeps per frame", low=1, high=100_000),
        Param("iterations", 200, "implicit: most conjugate-gradient iterations per step", low=1, high=100_000),
        Param("tolerance", 1e-3, "implicit: CG stops at this relative residual", low=0.0, high=1.0, low_open=True),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 1.0, "mass-proportional drag rate c: a = g − c v", "1/s", low=0.0, high=1e4,
              interactive=True),
        Param("ground", True, "collide with the ground y = 0"),
        Param("friction", 0.5, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0, interactive=True),
        Param("obstacle", False, "collide with a fixed sphere"),
        Param("obstacle_x", 0.0, "obstacle centre x", "m", low=-100.0, high=100.0),
        Param("obstacle_y", 0.0, "obstacle centre y", "m", low=-100.0, high=100.0),
        Param("obstacle_z", 0.0, "obstacle centre z", "m", low=-100.0, high=100.0),
        Param("obstacle_radius", 0.2, "obstacle radius", "m", low=0.0, high=100.0, low_open=True),
        Param("plate", False, "a heavy plate comes down on the body, rests, and lifts off"),
        Param("plate_bottom", 0.05, "plate: lowest height it comes down to", "m", low=-100.0, high=100.0),
        Param("plate_speed", 2.0, "plate: speed down and up", "m/s", low=0.0, high=1e4, low_open=True),
        Param("plate_hold", 0.2, "plate: seconds it rests at its lowest", "s", low=0.0, high=1e4),
    )
    BEAM = dict(nx=8, ny=2, nz=2, length=1.0, height=0.125, depth=0.125, pin="left", ground=False,
                elevation=1.0, material="corotated", youngs=1e6, dt=1 / 3000, substeps=50, damping=2.0)
    PRESETS = {
        "default": {},
        "beam": BEAM,
        "twist": dict(nx=8, ny=2, nz=2, length=1.0, height=0.2, depth=0.2, pin="ends", ground=False,
                      elevation=1.0, gravity=0.0, twist_rate=1.5, twist_max=1.5, material="corotated",
                      youngs=1e5, dt=1 / 1200, substeps=20, damping=2.0),
        "crush": dict(split=6, nx=3, ny=3, nz=3, length=0.4, height=0.4, depth=0.4, elevation=0.0, plate=True,
                      material="neo_hookean", youngs=2e4, dt=1 / 1200, substeps=20, plate_bottom=0.01,
                      plate_speed=4.0, plate_hold=0.2, friction=2.0, damping=10.0),
        "stiff": dict(BEAM, youngs=1e9),
        "incompressible": dict(poisson=0.49, dt=1 / 3000, substeps=50),
    }
    PRESET_DOCS = {
        "default": "a jelly cube dropped on the ground, bouncing and settling",
        "beam": "a cantilever, pinned at its left end, bending under gravity",
        "twist": "a bar whose ends are turned in opposite directions about its axis",
        "crush": "a cube crushed by a heavy plate until tetrahedra invert, then released: it recovers",
        "stiff": "the beam with E 1000× higher: symplectic Euler is beyond its limit and the guard stops it; "
                 "integrator=implicit_euler is stable",
        "incompressible": "the jelly cube with ν = 0.49: its volume barely changes; linear tetrahedra "
                          "lock (too stiff in bending) as ν → 1/2",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "Σ V Ψ(F) (J)",
        "energy.total": "kinetic + potential + elastic (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "momentum.z": "Σ m v_z (kg m/s)",
        "elements.inverted": "tetrahedra with negative signed volume",
        "volume.rel_error": "(Σ signed volume − Σ rest volume) / Σ rest volume",
        "tip.deflection": "pin=left: how far the free end's centre has sunk below its rest height (m)",
        "solver.iterations": "implicit: CG iterations of the last step",
    }
    grab_radius = 0.1

    # -- parameters and mesh ------------------------------------------------------------------
    def validate(self, p):
        if p.plate and not p.ground:
            raise ParamError("plate=true needs ground=true: the plate crushes the body against the ground")
        X, tets = meshes.box((p.length, p.height, p.depth), (p.nx, p.ny, p.nz), p.split)
        meshes.check_mesh(X, tets, where="box")
        x0 = -0.5 * p.length if p.pin == "none" else 0.0
        self.X, self.tets = X + [x0, p.elevation, -0.5 * p.depth], tets

    @property
    def bounds(self):
        lo, hi = self.X.min(axis=0), self.X.max(axis=0)
        pad = 0.25 * float((hi - lo).max())
        lo, hi = lo - pad, hi + pad
        if self.p.ground:
            lo[1] = 0.0
        return tuple(lo), tuple(hi)

    @property
    def camera(self):
        return Camera.fit(self.bounds, yaw=0.6, pitch=0.3, margin=0.95)

    @property
    def ground_y(self):
        return 0.0 if self.p.ground else None

    @property
    def energy_growth(self):
        # The plate, the twisting ends and the mouse do work on the body; otherwise energy may not grow.
        moving = self.p.plate or (self.p.pin == "ends" and self.p.twist_rate != 0.0) or self.drag_index >= 0
        return None if moving else 0.5

    # -- allocation and state -------------------------------------------------------------------
    def build(self):
        p, X, tets = self.p, self.X, self.tets
        n, t = len(X), len(tets)
        Dm_inv, volume = rest_geometry(X, tets)
        self.rest_volume_np, self.grads = volume, shape_gradients(Dm_inv)
        self.mass_np = lumped_masses(n, tets, volume, p.density)
        span = max(1.0, float(np.ptp(X[:, 0])))
        left = X[:, 0] <= X[:, 0].min() + 1e-9 * span
        right = X[:, 0] >= X[:, 0].max() - 1e-9 * span
        self.pinned_np = np.zeros(n, np.int32)
        if p.pin in ("left", "ends"):
            self.pinned_np[left] = 1
        if p.pin == "ends":
            self.pinned_np[right] = 2
        self.axis = (float(X[:, 1].min() + 0.5 * p.height), float(X[:, 2].min() + 0.5 * p.depth))
        start, codes = vertex_adjacency(n, tets)
        self.faces, self.face_owner = meshes.boundary_faces(tets)
        f = sandbox.runtime.np_float()
        self.x, self.v = self.array("x", n, "vec3"), self.array("v", n, "vec3")
        self.rest = self.array("rest", n, "vec3")
        self.x_next, self.v_next = self.array("x_next", n, "vec3"), self.array("v_next", n, "vec3")
        self.tet = self.array("tets", t, "ivec4")
        self.rest_inverse, self.rest_volume = self.array("rest_inverse", t, "mat3"), self.array("rest_volume", t)
        self.H = self.array("element_forces", t, "mat3")  # −V P D_m⁻ᵀ of each tetrahedron, per substep
        self.mass, self.pinned = self.array("mass", n), self.array("pinned", n, "int")
        self.adjacency_start, self.adjacency = self.array("adjacency_start", n + 1, "int"), self.array("adjacency", 4 * t, "int")
        self.element_terms, self.vertex_terms = self.array("element_terms", (t, 2)), self.array("vertex_terms", (n, 2))
        self.rest.from_numpy(X.astype(f))
        self.tet.from_numpy(tets.astype(np.int32))
        self.rest_inverse.from_numpy(Dm_inv.astype(f))
        self.rest_volume.from_numpy(volume.astype(f))
        self.mass.from_numpy(self.mass_np.astype(f))
        self.pinned.from_numpy(self.pinned_np)
        self.adjacency_start.from_numpy(start)
        self.adjacency.from_numpy(codes)
        self.mesh = Mesh(rest=self.rest, tets=self.tet, rest_inverse=self.rest_inverse, rest_volume=self.rest_volume,
                         H=self.H, adjacency_start=self.adjacency_start, adjacency=self.adjacency, mass=self.mass,
                         pinned=self.pinned)
        # One pack for each way round: every symplectic substep swaps the state and the one it writes.
        self.states = {id(self.x): State(x=self.x, v=self.v, x_next=self.x_next, v_next=self.v_next),
                       id(self.x_next): State(x=self.x_next, v=self.v_next, x_next=self.x, v_next=self.v)}
        if p.integrator == "implicit_euler":
            self.stiffness = self.array("stiffness", (t, 4, 4), "mat3")
            self.rhs, self.dv = self.array("rhs", n, "vec3"), self.array("dv", n, "vec3")
            neighbour_start, neighbours = vertex_neighbours(n, tets)
            self.matrix = BlockSparseMatrix.from_neighbours(neighbour_start, neighbours, self.array, dim=3)
            self.corner_blocks = self.array("corner_blocks", (4 * t, 4), "int")
            self.corner_blocks.from_numpy(corner_blocks(tets, start, codes, neighbour_start, neighbours))
            self.solver = ConjugateGradient(n, self.array, dim=3)
            self.system = System(stiffness=self.stiffness, corner_blocks=self.corner_blocks,
                                 row_start=self.matrix.row_start, blocks=self.matrix.blocks, rhs=self.rhs, dv=self.dv)
        self.tip = self.tip_vertex()
        self._omega_max = None

    def tip_vertex(self):
        """The cantilever's tip: the vertex nearest the centre of the free end (None unless pin=left)."""
        if self.p.pin != "left":
            return None
        X = self.X
        right = np.flatnonzero(X[:, 0] >= X[:, 0].max() - 1e-9)
        centre = np.array([X[:, 1].min() + 0.5 * self.p.height, X[:, 2].min() + 0.5 * self.p.depth])
        return int(right[np.argmin(np.linalg.norm(X[right][:, 1:] - centre, axis=1))])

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

    # -- prescribed motions ---------------------------------------------------------------------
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

    def twist_angle(self, t):
        """How far each end has turned at time t: twist_rate·t, at most twist_max."""
        p = self.p
        return math.copysign(min(abs(p.twist_rate) * t, p.twist_max), p.twist_rate) if p.pin == "ends" else 0.0

    # -- the integrator ----------------------------------------------------------------------------
    def coefficients(self, t):
        """The scalars of the substep from t that the kernels read, at their indices MU, LAM, ...
        (kernels.py): the contacts and the pins at its end, t + dt."""
        p = self.p
        c = np.empty(18, dtype=sandbox.runtime.np_float())
        plate_y, plate_vy = self.plate_motion(t + p.dt) if p.plate else (0.0, 0.0)
        c[[MU, LAM]] = lame(p.youngs, p.poisson)
        c[[DT, GRAVITY, DAMPING, FRICTION]] = p.dt, p.gravity, p.damping, p.friction
        c[[OB_X, OB_Y, OB_Z, OB_RADIUS, PLATE_Y, PLATE_VY]] = (p.obstacle_x, p.obstacle_y, p.obstacle_z,
                                                               p.obstacle_radius, plate_y, plate_vy)
        c[[TWIST_ANGLE, AXIS_Y, AXIS_Z]] = self.twist_angle(t + p.dt), *self.axis
        c[[DRAG_X, DRAG_Y, DRAG_Z]] = self.drag_target3()
        return c

    def advance(self):
        p = self.p
        material = MATERIALS.index(p.material)
        t = self.time
        for _ in range(p.substeps):
            c = self.coefficients(t)
            if p.integrator == "implicit_euler":
                self.implicit_step(c)
            else:
                symplectic_substep(self.states[id(self.x)], self.mesh, c, self.drag_index, material, p.ground,
                                   p.obstacle, p.plate)
                self.x, self.x_next, self.v, self.v_next = self.x_next, self.x, self.v_next, self.v
            t += p.dt
        return p.substeps * p.dt

    def implicit_step(self, c):
        p = self.p
        implicit_system(self.x, self.v, self.mesh, self.system, c, self.drag_index, MATERIALS.index(p.material))
        # Warm start from the last step's Δv: in a steady motion it changes little.
        self.iterations, self.residual = self.solver.solve(self.matrix, self.rhs, self.dv, p.tolerance, p.iterations)
        implicit_finish(self.x, self.v, self.dv, self.mesh, c, self.drag_index, p.ground, p.obstacle, p.plate)

    def drag_target3(self):
        target = np.zeros(3)
        target[:len(self.drag_target)] = self.drag_target[:3]
        return target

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
        rest = float(self.rest_volume_np.sum())
        momentum = self.mass_np @ v
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.total": kinetic + potential + elastic,
            "momentum.x": float(momentum[0]), "momentum.y": float(momentum[1]), "momentum.z": float(momentum[2]),
            "elements.inverted": float(np.count_nonzero(elem[:, 1] < 0)),
            "volume.rel_error": (float(elem[:, 1].sum()) - rest) / rest,
        }
        if self.tip is not None:
            out["tip.deflection"] = float(self.X[self.tip, 1] - self.x.to_numpy()[self.tip, 1])
        if p.integrator == "implicit_euler":
            out["solver.iterations"] = float(self.iterations)
        return out

    def elastic_forces(self):
        """The elastic vertex forces of the current positions, (N, 3) (what the integrator uses)."""
        mu, lam = lame(self.p.youngs, self.p.poisson)
        if not hasattr(self, "forces"):  # allocated on first use: the integrator does not need it
            self.forces = self.array("forces", len(self.X), "vec3")
        elastic_forces(self.x, self.mesh, self.forces, MATERIALS.index(self.p.material), mu, lam)
        return self.forces.to_numpy().astype(np.float64)

    def free(self):
        """Which vertices move by the forces (not pinned), (N,) bool."""
        return self.pinned_np == 0

    def omega_max(self):
        """The highest angular frequency of the mesh at rest, ω_max = sqrt(λ_max(M⁻¹ K)) of linear
        elasticity (every material linearises to it), by power iteration on the free vertices."""
        if self._omega_max is None:
            mu, lam = lame(self.p.youngs, self.p.poisson)
            free = self.free()[:, None]
            u = np.random.default_rng(0).standard_normal(self.X.shape) * free
            lam_max = 0.0
            for _ in range(300):
                u /= np.linalg.norm(u)
                w = -linear_stiffness_product(u, self.tets, self.grads, self.rest_volume_np, mu, lam) \
                    / self.mass_np[:, None] * free
                lam_max = float(np.vdot(u, w))
                u = w
            self._omega_max = math.sqrt(max(lam_max, 0.0))
        return self._omega_max

    def stability_limit(self):
        if self.p.integrator != "symplectic_euler":
            return None
        z = self.p.dt * self.omega_max()
        return f"dt·ω_max = {z:.3g} {'>' if z > 2 else '<='} 2 (symplectic Euler needs dt·ω_max < 2)"

    def energy_scale(self):
        # The energy the body holds at the start, measured from the ground, or its weight times
        # its size where that is small.
        size = float(np.ptp(self.X, axis=0).max())
        weight = float(self.mass_np.sum()) * max(self.p.gravity, 1e-9) * size
        return max(abs(self._reference_energy or 0.0), weight, 1e-12)

    def state(self):
        return {"x": self.x.to_numpy(), "v": self.v.to_numpy()}

    # -- drawing -------------------------------------------------------------------------------------
    def draw3d(self, view):
        x = self.x.to_numpy().astype(np.float64)
        corners = x[self.tets[self.face_owner]]
        volume = np.linalg.det(np.stack([corners[:, k] - corners[:, 0] for k in (1, 2, 3)], axis=2)) / 6.0
        ratio = np.clip(volume / self.rest_volume_np[self.face_owner], 0.0, 2.0)[:, None]
        # Blue where compressed, orange where stretched, red where inverted (as in the 2D lesson).
        colors = np.where(ratio < 1, (1 - ratio) * [0.2, 0.4, 0.9] + ratio * [0.85, 0.85, 0.8],
                          (2 - ratio) * [0.85, 0.85, 0.8] + (ratio - 1) * [0.95, 0.6, 0.2])
        colors[volume < 0] = [0.9, 0.1, 0.1]
        # Flat shading: the body's edges stay sharp.
        view.triangles(x, self.faces, colors, normals="flat")
        edges = np.unique(np.sort(self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
        view.lines(x, edges, 1.0, (0.25, 0.25, 0.3))
        if self.pinned_np.any():
            size = float(np.ptp(self.X, axis=0).max())
            view.spheres(x[self.pinned_np != 0], 0.012 * size, (0.15, 0.15, 0.15))
        if self.p.obstacle:
            view.spheres([[self.p.obstacle_x, self.p.obstacle_y, self.p.obstacle_z]], self.p.obstacle_radius,
                         (0.45, 0.45, 0.5))
        if self.p.plate:
            # Drawn a little above its contact plane, so that the body's top face stays beneath it.
            plate_y = self.plate_motion(self.time)[0] + 0.01 * float(np.ptp(self.X, axis=0).max())
            lo, hi = self.bounds
            quad = np.array([[lo[0], plate_y, lo[2]], [hi[0], plate_y, lo[2]], [hi[0], plate_y, hi[2]],
                             [lo[0], plate_y, hi[2]]])
            view.triangles(quad, [[0, 1, 2], [0, 2, 3]], (0.35, 0.35, 0.4))
