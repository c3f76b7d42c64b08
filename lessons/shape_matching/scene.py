"""Shape matching: meshless deformations (Müller, Heidelberger, Teschner & Gross 2005).

"The model is attracted to a rest state" (the lecture). A body is a cloud of points with a rest
shape and no mesh. Every step each cluster of points finds the rotation R (and, in the softer modes,
the linear or quadratic deformation) that best maps its rest shape onto its current points; the
points' goals g_i are the rest shape so placed, and each point is pulled a fraction α of the way
towards its goal:

    v_i += α (g_i - x_i) / dt + dt f_ext / m_i,      x_i += dt v_i.

For α <= 1 this never overshoots, whatever dt: the method is unconditionally stable (README.md has
the analysis). Bodies meet the ground, the walls, a moving plate and each other (points of
different bodies through a uniform grid), with friction; the mouse drags single points.

The lesson's files: formulas.py (the equations), matching.py (the kernels that match clusters and
pull points), contacts.py (the grid and the contacts between bodies), bodies.py (the shapes and
layouts) and this scene.
"""
import math

import numpy as np

import sandbox
from sandbox import Param
from sandbox.types import refill

from . import bodies, contacts, matching
from .formulas import QUADRATIC

vec2 = sandbox.vec2
mat2 = sandbox.mat2

MODES = bodies.MODE_NAMES + ("all",)
LAYOUTS = ("drop", "row", "plate", "pile", "scrambled")
#: Height of the plate when there is none.
NO_PLATE = 1e30


# -- the scene ----------------------------------------------------------------------------------
@sandbox.register("shape_matching")
class ShapeMatching(sandbox.Scene):
    """Meshless deformable bodies: point clouds pulled towards their best-matched rest shapes."""

    PARAMS = (
        Param("layout", "drop", "how the bodies start: drop (a few shapes dropped), row (identical bars "
              "side by side), plate (boxes under a plate), pile (boxes stacked over a box), scrambled "
              "(scrambled, collapsed and mirrored points)", choices=LAYOUTS),
        Param("bodies", 8, "number of bodies", low=1, high=100_000),
        Param("body_size", 0.6, "width of a body", "m", low=0.0, high=100.0, low_open=True),
        Param("mode", "linear", "goals: rigid (R q), linear (β A + (1 - β) R), quadratic (β Ã + (1 - β) R̃, "
              "the 5-term basis), all (bodies take the three in turn)", choices=MODES),
        Param("alpha", 0.3, "stiffness α: the fraction of the way to its goal a point is pulled per substep",
              low=0.0, high=1.0, interactive=True),
        Param("beta", 0.5, "β: the share of the linear or quadratic fit in the goals (0: rigid)",
              low=0.0, high=1.0, interactive=True),
        Param("preserve_area", True, "linear goals use A / sqrt(det A), which keeps the area"),
        Param("clusters", 1, "k: each body is matched as k × k overlapping clusters whose goals are "
              "averaged (1: one cluster per body)", low=1, high=8),
        Param("plasticity", False, "plastic flow of the rest shapes (rigid and linear modes)"),
        Param("c_yield", 0.05, "plasticity: strain |S - I| above which the rest shape flows", low=0.0, high=10.0),
        Param("c_creep", 20.0, "plasticity: rate of the flow", "1/s", low=0.0, high=1e6),
        Param("c_max", 0.6, "plasticity: largest plastic strain |S_p - I|", low=0.0, high=10.0),
        Param("dt", 1 / 300, "seconds per substep", "s", low=0.0, high=1.0, low_open=True),
        Param("substeps", 10, "substeps per frame", low=1, high=100_000),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 1.0, "rate k at which velocities relax to their clusters' rigid motion",
              "1/s", low=0.0, high=1e6, interactive=True),
        Param("mass", 0.01, "mass of each point", "kg", low=0.0, high=1e6, low_open=True),
        Param("radius", 0.025, "radius of a point: the lattice pitch and contact distance are 2r", "m",
              low=0.0, high=10.0, low_open=True),
        Param("friction", 0.5, "Coulomb friction coefficient of every contact", low=0.0, high=10.0,
              interactive=True),
        Param("ground", True, "collide with the ground y = 0"),
        Param("walls", True, "collide with walls at x = ±box_width/2"),
        Param("collisions", True, "collisions between bodies (points of different bodies, uniform grid)"),
        Param("contact_relaxation", 1.0, "ω: the share of each body-body overlap a substep removes (< 1 "
              "calms deep piles)", low=0.0, high=1.0, low_open=True),
        Param("box_width", 3.0, "distance between the walls", "m", low=0.0, high=1e4, low_open=True),
        Param("box_height", 3.0, "height of the box: the view and the collision grid", "m", low=0.0,
              high=1e4, low_open=True),
        Param("squash", 0.6, "plate layout: the share of the body's height the plate presses out",
              low=0.0, high=0.9),
        Param("press_time", 0.5, "plate layout: seconds the plate takes to press; it holds as long, "
              "rises as long and is withdrawn", "s", low=0.0, high=100.0, low_open=True),
    )
    PRESETS = {
        "default": {},
        "modes": dict(layout="row", bodies=3, mode="all", body_size=1.0, alpha=0.2, beta=0.8, damping=3.0,
                      preserve_area=False, box_width=4.5, box_height=2.5),
        "squash": dict(layout="plate", bodies=1, body_size=0.8, collisions=False, alpha=0.5, beta=0.3,
                       damping=20.0, box_height=1.5),
        "pile": dict(layout="pile", bodies=200, body_size=0.32, radius=0.02, box_width=6.0, box_height=8.0,
                     dt=1 / 600, alpha=0.3, beta=0.3, substeps=20, contact_relaxation=0.7),
        "extreme": dict(layout="scrambled", bodies=12, mode="all", alpha=1.0, dt=0.05, substeps=1,
                        beta=0.5, preserve_area=False),
        "plastic": dict(layout="plate", bodies=1, body_size=0.8, collisions=False, alpha=0.5, beta=0.3,
                        damping=20.0, box_height=1.5, plasticity=True, clusters=3),
    }
    PRESET_DOCS = {
        "default": "a few jelly shapes (box, disc, triangle, L, ring) dropped on the ground",
        "modes": "the same bar dropped in rigid, linear and quadratic mode side by side",
        "squash": "a box squashed flat by a plate and released: it recovers its rest shape",
        "pile": "200 boxes of 64 points each falling into a box",
        "extreme": "scrambled, collapsed and mirrored bodies, α = 1, dt = 0.05 s (15× the default): nothing explodes",
        "plastic": "the squash with plastic clusters: the dent stays",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "Σ m α |g - x|² / (2 dt²): the potential of the pull (exact for one rigid cluster) (J)",
        "energy.total": "kinetic + potential + elastic (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "angular_momentum": "Σ m x × v about the origin (kg m²/s)",
        "shape.rms_error": "RMS over the points of |g - x| / s, s the RMS radius of the point's rest body",
        "shape.rest_rms_error": "the same against the original rest shape of each body, rigidly fitted",
        "penetration.max": "deepest overlap of a point with the ground, walls, plate or another body (m)",
        "rotation.max_error": "max over clusters of |RᵀR - I| and |det R - 1| (0: R is a rotation)",
    }
    grab_radius = 0.1

    # -- parameters ---------------------------------------------------------------------------
    def validate(self, p):
        spacing = 2 * p.radius
        fewest = min(len(bodies.shape_points(s, p.body_size, spacing)) for s in set(bodies.layout_shapes(p)))
        if fewest < 3:
            raise sandbox.ParamError(
                f"body_size={p.body_size:g} with radius={p.radius:g} gives bodies of {fewest} point(s); "
                f"a body needs at least 3 (points lie 2·radius apart)")
        if p.plasticity and p.mode in ("quadratic", "all"):
            raise sandbox.ParamError(f"plasticity=True is not allowed with mode={p.mode}; "
                                     "plasticity works with mode rigid or linear")
        if p.layout == "plate" and not p.ground:
            raise sandbox.ParamError("layout=plate needs ground=True: the plate presses against the ground")
        if p.layout == "plate" and bodies.column_count(p.box_width, p.body_size, p.bodies) < p.bodies:
            raise sandbox.ParamError(f"bodies={p.bodies} do not fit side by side under the plate in "
                                     f"box_width={p.box_width:g}; layout=plate needs box_width >= "
                                     f"{1.3 * p.body_size * p.bodies:g}")

    @property
    def energy_growth(self):
        # From rest at α = 1 the pull alone trades elastic for kinetic energy with a peak of 2× the
        # start; a pressing plate does work on the body, so then only finiteness is checked.
        return None if self.p.layout == "plate" else 1.5

    @property
    def view(self):
        w = self.p.box_width / 2
        return (-w - 0.05, -0.05 * self.p.box_height, w + 0.05, self.p.box_height)

    # -- model --------------------------------------------------------------------------------
    def build(self):
        p = self.p
        rng = np.random.default_rng(sandbox.settings()["seed"])
        placed = bodies.place(p, rng)
        modes = bodies.body_modes(p, len(placed))
        rest = np.concatenate([r for r, _, _ in placed])
        self.initial_x = np.concatenate([x for _, x, _ in placed])
        self.initial_v = np.concatenate([v for _, _, v in placed])
        counts = np.array([len(r) for r, _, _ in placed])
        self.body_first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        body = np.repeat(np.arange(len(placed)), counts)
        n = len(rest)
        mass = np.full(n, p.mass)

        # Clusters (point indices), their modes, and each point's list of clusters.
        clusters, cluster_modes = [], []
        for b, first in enumerate(self.body_first):
            for c in bodies.clusters_of(rest[first:first + counts[b]], p.clusters):
                clusters.append(c + first)
                cluster_modes.append(modes[b])
        shares = np.bincount(np.concatenate(clusters), minlength=n)
        point_clusters = [[] for _ in range(n)]
        for c, members in enumerate(clusters):
            for i in members:
                point_clusters[i].append(c)
        self.quadratic = QUADRATIC in cluster_modes
        data = [bodies.rest_matrices(rest, mass, members, shares, self.quadratic) for members in clusters]

        fl = sandbox.runtime.np_float()
        nc = len(clusters)
        self.n_points, self.n_clusters = n, nc

        def upload(name, values, dtype="float"):
            values = np.asarray(values)
            arr = self.array(name, values.shape[:1] + (values.shape[1:] if dtype == "float" else ()), dtype)
            arr.from_numpy(values.astype(np.int32 if dtype.startswith("i") else fl))
            return arr

        # State.
        self.x = self.array("x", n, "vec2")
        self.v = self.array("v", n, "vec2")
        # Model: rest shape, masses, clusters (both directions of the membership relation).
        self.x0 = upload("x0", rest, "vec2")
        self.m = upload("m", mass)
        self.shares = upload("shares", shares, "int")
        self.point_first = upload("point_first", np.concatenate([[0], np.cumsum(shares)[:-1]]), "int")
        self.point_clusters = upload("point_clusters", np.concatenate(point_clusters), "int")
        self.members = upload("members", np.concatenate(clusters), "int")
        sizes = np.array([len(c) for c in clusters])
        self.member_first = upload("member_first", np.concatenate([[0], np.cumsum(sizes)[:-1]]), "int")
        self.member_count = upload("member_count", sizes, "int")
        self.cluster_mode = upload("cluster_mode", cluster_modes, "int")
        self.rest_cm = upload("rest_cm", [d[0] for d in data], "vec2")
        self.a_qq = upload("a_qq", [d[1] for d in data], "mat2")
        if self.quadratic:
            self.q2_mean = upload("q2_mean", [d[2] for d in data])
            self.at_qq = upload("at_qq", [d[3] for d in data])
            self.quad = self.array("quad", (nc, 2, 3))
        if p.plasticity:
            self.plastic_state = self.array("plastic_state", nc, "mat2")
        # Per-cluster results of the matching.
        self.cm = self.array("cm", nc, "vec2")
        self.linear = self.array("linear", nc, "mat2")
        self.rot = self.array("rot", nc, "mat2")
        self.vcm = self.array("vcm", nc, "vec2")
        self.omega = self.array("omega", nc)
        # Measurements.
        self.goal_x = self.array("goals", n, "vec2")
        self.depth = self.array("depth", n)
        # Per-body ranges: every substep runs body by body (advance_bodies).
        self.body_point_first = upload("body_point_first", self.body_first, "int")
        self.body_point_count = upload("body_point_count", counts, "int")
        body_clusters = np.bincount([body[c[0]] for c in clusters], minlength=len(placed))
        self.body_cluster_first = upload("body_cluster_first", np.concatenate([[0], np.cumsum(body_clusters)[:-1]]),
                                         "int")
        self.body_cluster_count = upload("body_cluster_count", body_clusters, "int")
        self.plate_track = self.array("plate_track", (p.substeps, 2))
        self.kernels = matching.kernels(self.quadratic, p.plasticity)
        self.bodies_pack = matching.bodies_pack(self.quadratic, p.plasticity)(
            **{name: getattr(self, name) for name in matching.body_arrays(self.quadratic, p.plasticity)})
        # Body-body contacts need a predicted state and the grid (cells of 2r over the box).
        if p.collisions:
            cell = 2 * p.radius
            nx, ny = max(1, math.ceil(p.box_width / cell)), max(1, math.ceil(p.box_height / cell))
            self.body = upload("body", body, "int")
            self.x_pred = self.array("x_pred", n, "vec2")
            self.v_pred = self.array("v_pred", n, "vec2")
            self.point_cell = self.array("point_cell", n, "int")
            self.cell_count = self.array("cell_count", nx * ny, "int")
            self.cell_start = self.array("cell_start", nx * ny + 1, "int")
            self.sorted_points = self.array("sorted_points", n, "int")
            self.contacts_pack = contacts.Contacts(
                body=self.body, m=self.m, point_cell=self.point_cell, cell_count=self.cell_count,
                cell_start=self.cell_start, order=self.sorted_points, x0=-p.box_width / 2, y0=0.0, h=cell, nx=nx,
                ny=ny)
        # For the rest-shape error, in NumPy: each body's rest offsets and squared RMS radius.
        self.rest_offsets = rest - np.repeat(np.add.reduceat(rest, self.body_first) / counts[:, None], counts, axis=0)
        self.body_size2 = np.repeat(np.add.reduceat((self.rest_offsets ** 2).sum(axis=1), self.body_first) / counts,
                                    counts)
        self.body_index = body
        self.body_top = float(self.initial_x[:, 1].max() + p.radius)

    def initialize(self):
        fl = sandbox.runtime.np_float()
        self.x.from_numpy(self.initial_x.astype(fl))
        self.v.from_numpy(self.initial_v.astype(fl))
        if self.p.plasticity:
            self.plastic_state.from_numpy(np.tile(np.eye(2), (self.n_clusters, 1, 1)).astype(fl))

    # -- stepping -----------------------------------------------------------------------------
    def plate(self, t):
        """The height and velocity of the plate's underside at time t: it presses down over
        press_time, holds as long, rises back as slowly (so the body gives back the energy of the
        squash to the plate rather than leaping) and is then withdrawn (NO_PLATE)."""
        p = self.p
        T = p.press_time
        if p.layout != "plate" or p.squash == 0.0 or t >= 3 * T:
            return NO_PLATE, 0.0
        depth = p.squash * self.body_top
        if t < T:
            return self.body_top - depth * t / T, -depth / T
        if t < 2 * T:
            return self.body_top - depth, 0.0
        return self.body_top - depth * (3 * T - t) / T, depth / T

    def coefficients(self):
        """The scalar coefficients of the kernels for this frame (the mouse's target included): one
        pack per scene, updated in place."""
        p = self.p
        values = dict(
            beta=p.beta, dt=p.dt, c_yield=p.c_yield, c_creep=p.c_creep, c_max=p.c_max, alpha=p.alpha,
            gravity=p.gravity, damping=p.damping, radius=p.radius, half_width=p.box_width / 2, friction=p.friction,
            relaxation=p.contact_relaxation, drag_index=self.drag_index, drag_x=float(self.drag_target[0]),
            drag_y=float(self.drag_target[1]))
        if getattr(self, "_coefficients", None) is None:
            self._coefficients = matching.Coefficients(**values)
        return refill(self._coefficients, **values)

    def match(self):
        """Match every cluster to the current positions (cm, goal matrices, R, rigid motion), for
        measuring: the plastic state is left as it is."""
        self.kernels.match_clusters(self.bodies_pack, self.x, self.v, self.coefficients(), self.p.preserve_area)

    def sort(self, x):
        """The grid of the points at x (contacts.sort_points)."""
        contacts.sort_points(x, self.contacts_pack)

    def step_bodies(self, first, count, x_out, v_out, k=None):
        """Substeps first .. first + count - 1 of this frame, body by body, into (x_out, v_out)."""
        p = self.p
        self.kernels.advance_bodies(self.bodies_pack, self.x, self.v, x_out, v_out, self.plate_track,
                                    k or self.coefficients(), first, count, p.preserve_area, p.ground, p.walls)

    def collide(self, t, k=None):
        """The predicted state's body-body contacts resolved into the state (x, v)."""
        p = self.p
        plate_y, plate_vy = self.plate(t)
        contacts.collide_bodies(self.x_pred, self.v_pred, self.x, self.v, self.contacts_pack, k or self.coefficients(),
                                plate_y, plate_vy, p.ground, p.walls)

    def substep_with_contacts(self, s, t, k=None):
        """Substep s of the frame (at time t) with body-body contacts: three launches."""
        k = k or self.coefficients()
        self.step_bodies(s, 1, self.x_pred, self.v_pred, k)
        self.sort(self.x_pred)
        self.collide(t, k)

    def advance(self):
        p = self.p
        times = self.time + p.dt * np.arange(p.substeps)
        self.plate_track.from_numpy(np.array([self.plate(t) for t in times], dtype=sandbox.runtime.np_float()))
        k = self.coefficients()
        if p.collisions:
            for s, t in enumerate(times):
                self.substep_with_contacts(s, t, k)
        else:
            self.step_bodies(0, p.substeps, self.x, self.v, k)  # the whole frame in one launch
        return p.substeps * p.dt

    # -- measuring ----------------------------------------------------------------------------
    def goals(self):
        """The goal positions g (N, 2) of the current state, and each point's deepest penetration."""
        p = self.p
        self.match()
        self.kernels.measure_points(self.bodies_pack, self.x, self.goal_x, self.depth, self.coefficients(),
                                    self.plate(self.time)[0], p.ground, p.walls)
        if p.collisions:
            self.sort(self.x)
            contacts.deepest_overlap(self.x, self.depth, self.contacts_pack, p.radius)
        return self.goal_x.to_numpy().astype(np.float64)

    def rotations(self):
        """R of every cluster for the current state, (C, 2, 2)."""
        self.match()
        return self.rot.to_numpy().astype(np.float64)

    def rest_fit_error(self, x):
        """Per point |x - (R q + x_cm)| against each body's original rest shape q, R and x_cm the
        best rigid fit (the same closed-form R as the kernels), (N,)."""
        counts = np.diff(np.append(self.body_first, len(x)))
        x_cm = np.repeat(np.add.reduceat(x, self.body_first) / counts[:, None], counts, axis=0)
        p, q = x - x_cm, self.rest_offsets
        a = np.add.reduceat(p[:, :, None] * q[:, None, :], self.body_first)
        c, s = a[:, 0, 0] + a[:, 1, 1], a[:, 1, 0] - a[:, 0, 1]
        n = np.hypot(c, s)
        c, s = np.where(n > 0, c / np.where(n > 0, n, 1), 1.0), np.where(n > 0, s / np.where(n > 0, n, 1), 0.0)
        c, s = np.repeat(c, counts), np.repeat(s, counts)
        fitted = np.stack([c * q[:, 0] - s * q[:, 1], s * q[:, 0] + c * q[:, 1]], axis=1)
        return np.linalg.norm(p - fitted, axis=1)

    def measure(self):
        p = self.p
        g = self.goals()
        x, v = self.x.to_numpy().astype(np.float64), self.v.to_numpy().astype(np.float64)
        m = np.full(len(x), p.mass)
        gap2 = ((g - x) ** 2).sum(axis=1)
        kinetic = 0.5 * m @ (v ** 2).sum(axis=1)
        potential = p.gravity * m @ x[:, 1]
        elastic = 0.5 * p.alpha / p.dt ** 2 * m @ gap2
        r = self.rot.to_numpy().astype(np.float64)
        orth = np.abs(np.einsum("cki,ckj->cij", r, r) - np.eye(2)).max(axis=(1, 2))
        det = np.abs(np.linalg.det(r) - 1.0)
        return {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.total": kinetic + potential + elastic,
            "momentum.x": m @ v[:, 0], "momentum.y": m @ v[:, 1],
            "angular_momentum": m @ (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]),
            "shape.rms_error": math.sqrt(m @ (gap2 / self.body_size2) / m.sum()),
            "shape.rest_rms_error": math.sqrt(m @ (self.rest_fit_error(x) ** 2 / self.body_size2) / m.sum()),
            "penetration.max": float(max(0.0, self.depth.to_numpy().max())),
            "rotation.max_error": float(max(orth.max(), det.max())),
        }

    def energy_scale(self):
        # The work of lifting every point through the box (at 9.81 m/s² at least, so that a scene
        # without gravity can still be dragged about), or the starting energy if that is larger.
        lift = self.p.mass * self.n_points * max(self.p.gravity, 9.81) * self.p.box_height
        return max(abs(self._reference_energy or 0.0), lift)

    def set_state(self, x, v=None):
        """Start again from positions x (N, 2) and velocities v (default: at rest), e.g. a deformed
        shape; the guard measures energy growth from this state."""
        fl = sandbox.runtime.np_float()
        self.x.from_numpy(np.asarray(x, dtype=fl))
        self.v.from_numpy(np.zeros((self.n_points, 2), fl) if v is None else np.asarray(v, dtype=fl))
        self.state_changed()

    def state(self):
        s = {"x": self.x.to_numpy(), "v": self.v.to_numpy()}
        if self.p.plasticity:
            s["plastic_state"] = self.plastic_state.to_numpy()
        return s

    # -- drawing ------------------------------------------------------------------------------
    PALETTE = np.array([(0.85, 0.33, 0.31), (0.22, 0.49, 0.72), (0.30, 0.69, 0.29), (0.60, 0.31, 0.64),
                        (1.00, 0.50, 0.00), (0.65, 0.34, 0.16), (0.97, 0.51, 0.75), (0.20, 0.63, 0.67)])

    def draw(self, canvas):
        p = self.p
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        w = p.box_width / 2
        if p.ground:
            canvas.polygon(np.array([[x0, y0], [x1, y0], [x1, 0.0], [x0, 0.0]]), (0.55, 0.5, 0.45))
        if p.walls:
            canvas.lines(np.array([[-w, 0.0], [w, 0.0]]), np.array([[-w, y1], [w, y1]]), 0.02, (0.3, 0.3, 0.3))
        plate_y, _ = self.plate(self.time)
        if plate_y < NO_PLATE:
            canvas.polygon(np.array([[x0, plate_y], [x1, plate_y], [x1, plate_y + 0.05], [x0, plate_y + 0.05]]),
                           (0.35, 0.35, 0.4))
        colors = self.PALETTE[self.body_index % len(self.PALETTE)]
        canvas.discs(self.x, p.radius, colors)