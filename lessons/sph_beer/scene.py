"""SPH — the iPhone beer glass: a glass of beer with a foam head and rising bubbles that sloshes as
the phone tilts (the lecture's "Implicit modelling, point-based animation" and "Smoothed Particle
Hydrodynamics").

Each particle is a volume of beer smeared over a disc of radius h (smoothing.py); their sum is the
density field, whose pressure, gravity and viscosity move the particles (the formulas in
formulas.py, the solvers' kernels in wcsph.py and position_based.py). Neighbours come from a uniform
grid rebuilt each substep by a counting sort (neighbours.py). The picture is the same smoothing
turned into an implicit surface: the level set c(x) = 1/2 of the volume fraction (surface.py).
"""
import math

import numpy as np

import sandbox
from sandbox import Param
from sandbox.progress import Progress

from . import bubbles, metrics, neighbours, position_based, surface, wcsph
from .formulas import BEER, FOAM

SOLVERS = ("wcsph", "pbf", "pbf_gs", "ddr")
LAYOUTS = ("glass", "column", "pour")

#: Density error measured as compression, as SPlisHSPlasH does: the free surface is short of
#: neighbours (ρ < ρ0) by the kernel's truncation, which no pressure solver can or should fix.
DENSITY_ERROR = ("max(ρ/ρ0 - 1, 0), ρ summed with the solver's kernel (WCSPH: Wendland C2, the others: poly6) "
                 "including the glass's share")

#: Courant number above which WCSPH is unstable (Becker & Teschner: dt <= 0.4 h / c_s).
CFL_LIMIT = 0.4

#: Settling frames of the position-based presets (the `settle` parameter) and the time constant τ
#: the velocities are damped with in them, v ← exp(-dt/τ) v a substep (0.9 at the default 1/120 s):
#: about critical for the beer's slowest mode, its bounce of about a second (BeerGlass.settle).
SETTLE_FRAMES = 15
SETTLE_TIME = 0.08
#: The glass presets' steps: 6 substeps a frame of one Gauss-Seidel sweep each. At the solvers'
#: defaults, 4 substeps x 2 sweeps, pbf_gs's sloshed glass rings (tests/test_sph_beer.py holds the
#: sloshed glass calm at these steps); more substeps of one sweep cost about the same work a frame,
#: and the compression they leave falls like g dt² (README, "Stability").
GLASS_STEPS = dict(substeps=6, iterations=1)

#: How far one press of an arrow key tilts the glass (5°).
TILT_STEP = math.radians(5.0)

#: Colours of the picture.
AMBER = ((1.00, 0.80, 0.28), (0.96, 0.62, 0.12), (0.82, 0.42, 0.05), (0.55, 0.22, 0.02))
FOAM_WHITE = ((0.93, 0.90, 0.82), (1.0, 0.99, 0.96))
BACKGROUND = (0.10, 0.11, 0.14)


@sandbox.register("sph_beer")
class BeerGlass(sandbox.Scene):
    """A glass of beer in 2D SPH: WCSPH or position based fluids (Jacobi or Gauss-Seidel).

    The default glass is 3 m tall: what holds a glass of thousands of particles together at a
    position-based solver's few substeps per frame is g dt² << h (README, "why dt is limited"),
    and a phone's glass in metres would need a hundred substeps. The WCSPH presets use small boxes."""

    PARAMS = (
        Param("solver", "pbf_gs", "pressure solver: wcsph (Tait, CFL-adaptive dt), pbf (position based "
              "fluids, Jacobi), pbf_gs (the same constraints, Gauss-Seidel sweeps), ddr (Clavet's double "
              "density relaxation)", choices=SOLVERS),
        Param("n_particles", 6000, "SPH particles (beer and foam), all poured in for layout=pour",
              low=1, high=2_000_000),
        Param("h", 2.5, "kernel support radius h in particle spacings Δx (h/Δx)", "Δx", low=0.0,
              high=6.0, low_open=True),
        Param("rest_density", 1000.0, "rest density ρ0 of the beer", "kg/m²", low=0.0, high=1e5,
              low_open=True),
        Param("sound_speed", 60.0, "WCSPH speed of sound c_s (stiffness B = ρ0 c_s²/7)", "m/s",
              low=0.0, high=1e4, low_open=True),
        Param("viscosity", 2.0, "WCSPH dynamic viscosity μ (Müller's viscosity force)", "Pa·s",
              low=0.0, high=1e4),
        Param("shepard", False, "WCSPH: Shepard-normalise the summed density each substep, ρ_i / Σ_j V_j W_ij, "
              "before the pressure is taken from it (evens out the row-to-row pressure noise)"),
        Param("xsph", 0.05, "XSPH velocity smoothing c of the position-based solvers", low=0.0, high=1.0,
              interactive=True),
        Param("frame_time", 1 / 30, "simulated seconds per frame", "s", low=0.0, high=1.0, low_open=True),
        Param("adaptive", True, "WCSPH: adapt dt to the CFL and force limits each substep"),
        Param("cfl", 0.4, "WCSPH Courant number λ: dt = λ h/(c_s + v_max)", low=0.0, high=100.0,
              low_open=True),
        Param("dt", 1 / 30, "WCSPH substep when not adaptive, its upper bound when adaptive", "s",
              low=0.0, high=1.0, low_open=True),
        Param("substeps", 4, "position-based solvers: substeps per frame (dt = frame_time/substeps)",
              low=1, high=10_000),
        Param("iterations", 2, "position-based solvers: constraint iterations (sweeps) per substep", low=1,
              high=1000),
        Param("omega", 0.5, "pbf: Jacobi under-relaxation ω of the corrections",
              low=0.0, high=2.0, low_open=True),
        Param("relaxation", 1.0, "PBF constraint relaxation ε (in units of 1/h²)", low=0.0, high=1e6,
              low_open=True),
        Param("ddr_stiffness", 0.05, "ddr: stiffness κ of P = k (ρ - ρ0), k = κ h/dt² (a density excess "
              "of 1 pushes a pair κ h apart in a substep)", low=0.0, high=100.0, low_open=True),
        Param("ddr_near_stiffness", 0.05, "ddr: near stiffness κ_near of P_near = k_near ρ_near, "
              "k_near = κ_near h/dt²", low=0.0, high=100.0),
        Param("gravity", 9.81, "gravitational acceleration", "m/s²", low=0.0, high=1000.0, interactive=True),
        Param("tilt", 0.0, "tilt of the phone: gravity turns by this angle", "rad", low=-1.6, high=1.6,
              interactive=True),
        Param("slosh", 0.0, "amplitude of an animated tilt θ(t) = tilt + slosh sin(2π t/T)", "rad",
              low=0.0, high=1.6, interactive=True),
        Param("slosh_period", 4.0, "period T of the animated tilt", "s", low=0.0, high=100.0,
              low_open=True, interactive=True),
        Param("walls", True, "the glass is there (off: free space, for conservation tests)"),
        Param("glass_height", 3.0, "height of the glass (closed at its rim, like a phone's screen)", "m",
              low=0.0, high=100.0, low_open=True),
        Param("glass_bottom", 1.5, "inner width of the glass at its bottom", "m", low=0.0, high=100.0,
              low_open=True),
        Param("glass_top", 2.1, "inner width of the glass at its rim", "m", low=0.0, high=100.0,
              low_open=True),
        Param("layout", "glass", "initial beer: glass (filled to `fill`), column (a block `column` of "
              "the width, for dam breaks), pour (poured in from a tap)", choices=LAYOUTS),
        Param("fill", 0.7, "height of the beer (all of it poured, for pour) as a fraction of the glass",
              low=0.0, high=1.0, low_open=True),
        Param("column", 1.0, "layout=column: width of the block as a fraction of the bottom", low=0.0,
              high=1.0, low_open=True),
        Param("compression", 1.0, "initial density as a multiple of ρ0 (particles placed closer)",
              low=1.0, high=10.0),
        Param("settle", 0, "position-based solvers, layout=glass: frames of substeps run before t = 0 "
              "(gravity straight down, the velocities damped with a time constant of 0.08 s, then "
              "cleared) from a lattice squeezed as the solver squeezes the beer, so the beer starts "
              "settled and at rest; 0: the square lattice at the rest spacing", "frames", low=0, high=1000),
        Param("foam", 0.0, "fraction of the beer column that starts as foam (the head)", low=0.0, high=1.0),
        Param("foam_weight", 0.3, "density of the foam as a fraction of the beer's (foam is mostly air)",
              low=0.0, high=1.0, low_open=True),
        Param("foam_life", 20.0, "mean life of a foam particle before it collapses into beer", "s",
              low=0.0, high=1e6, low_open=True),
        Param("pour_foam", 0.3, "layout=pour: fraction of the poured particles that foam", low=0.0, high=1.0),
        Param("pour_speed", 3.0, "layout=pour: speed of the beer leaving the tap", "m/s", low=0.0,
              high=100.0, low_open=True),
        Param("tap_width", 5, "layout=pour: particles side by side in the stream", low=1, high=100),
        Param("bubbles", 0, "rising bubbles (tracers that ride the beer)", low=0, high=100_000),
        Param("bubble_radius", 0.02, "radius of a new bubble", "m", low=0.0, high=1.0, low_open=True),
        Param("bubble_rise", 0.4, "rise speed of a bubble through the beer", "m/s", low=0.0, high=10.0),
        Param("bubble_growth", 0.01, "growth of a bubble's radius", "m/s", low=0.0, high=1.0),
    )
    PRESETS = {
        # settle: the solver's beer at rest is compressed; from the rest lattice it would fall into
        # that compression and bounce. See settle().
        "default": dict(foam=0.14, slosh=0.3, bubbles=60, settle=SETTLE_FRAMES, **GLASS_STEPS),
        "pour": dict(layout="pour", fill=0.65, n_particles=5000, bubbles=40, **GLASS_STEPS),
        "dam_break": dict(solver="wcsph", layout="column", column=0.4, fill=0.6, n_particles=1800,
                          glass_bottom=0.5, glass_top=0.5, glass_height=0.5, sound_speed=30.0),
        "still": dict(solver="wcsph", layout="column", column=1.0, fill=0.5, n_particles=2400, h=3.0,
                      viscosity=10.0, glass_bottom=0.3, glass_top=0.3, glass_height=0.4, sound_speed=25.0),
        "compressed": dict(solver="wcsph", compression=3.0, fill=0.5, n_particles=1500,
                           glass_bottom=0.3, glass_top=0.4, glass_height=0.5, sound_speed=25.0),
        "shake": dict(foam=0.14, slosh=0.9, slosh_period=1.5, bubbles=30, settle=SETTLE_FRAMES, **GLASS_STEPS),
        # 24 substeps of one sweep: the compression grows like g dt² D/h², and this glass has several
        # times the default's rows, so fewer substeps let the settling beer crush and spray back up,
        # and two sweeps a substep leave it ringing.
        "large": dict(n_particles=80_000, substeps=24, iterations=1, foam=0.14, slosh=0.3, bubbles=200,
                      bubble_radius=0.008, settle=SETTLE_FRAMES),
    }
    PRESET_DOCS = {
        "default": "a glass of beer with a foam head and bubbles, sloshed back and forth (PBF)",
        "pour": "beer poured from a tap into the empty glass, foaming up (PBF)",
        "dam_break": "a column of water collapsing in a box: the standard SPH test (WCSPH)",
        "still": "a column at rest in a box: hydrostatic pressure p = ρ0 g d (WCSPH)",
        "compressed": "particles placed at 3× the rest density: must relax without leaking (WCSPH)",
        "shake": "violent tilting, ±0.9 rad every 1.5 s: no particle may leave (PBF)",
        "large": "the default glass with 80,000 particles (PBF, 24 substeps a frame)",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J/m)",
        "energy.potential": "Σ -m g·x, g tilted, from the glass's bottom centre (J/m)",
        "energy.pressure": "Σ m e(ρ), the Tait internal energy (J/m; WCSPH's elastic store)",
        "energy.total": "kinetic + potential + pressure (J/m)",
        "density.max_rel_error": "max over particles of " + DENSITY_ERROR,
        "density.mean_rel_error": "mean over particles of " + DENSITY_ERROR,
        "particles.escaped": "particles outside the glass (must stay 0)",
        "dt": "the last substep (s)",
        "neighbours.mean": "mean number of neighbours within h",
    }
    energy_growth = 3.0
    KEYS = "←/→: tilt the glass"
    #: Far too heavy for the quick report's 24 frames: the compressed start's CFL step is ~1/800 of a
    #: frame (c = c_s (ρ/ρ0)³), and the large glass has 80,000 particles.
    REPORT_QUICK_SKIP = {"compressed", "large"}
    #: The gallery's frames for those two, ~7 and ~35 s (measured 0.2 and 1.1 s a frame at 320 px on
    #: the 2 cores): the compressed beer has relaxed after four frames.
    GALLERY_FRAMES = {"compressed": 30, "large": 30}

    # -- parameters ---------------------------------------------------------------------------
    def validate(self, p):
        if p.glass_top < p.glass_bottom * 0.2:
            raise sandbox.ParamError(f"glass_top={p.glass_top:g} is not allowed for glass_bottom="
                                     f"{p.glass_bottom:g}: the rim must be at least 0.2 of the bottom")
        spacing = self.spacing_for(p)
        need = 2.0 * spacing * max(p.h, 1.0)
        if p.walls and min(p.glass_bottom, p.glass_height * p.fill) < need:
            raise sandbox.ParamError(
                f"glass_bottom={p.glass_bottom:g} m with fill={p.fill:g} of glass_height="
                f"{p.glass_height:g} m is too small for the liquid: {p.n_particles} particles need a "
                f"beer region at least {need:.3g} m across (2 h); allowed: a larger glass or fewer particles")
        if p.layout == "pour" and p.tap_width * spacing > 0.45 * p.glass_bottom:
            raise sandbox.ParamError(f"tap_width={p.tap_width} is not allowed: the stream "
                                     f"({p.tap_width * spacing:.3g} m) must be narrower than 0.45 glass_bottom")

    @staticmethod
    def half_width(p, y):
        """Inner half-width of the glass at height y: w_b/2 + s y, s = (w_t - w_b)/(2H)."""
        return 0.5 * p.glass_bottom + (p.glass_top - p.glass_bottom) / (2.0 * p.glass_height) * y

    @classmethod
    def beer_area(cls, p):
        """Area (m², per metre of depth) of the beer at rest: the region the layout fills."""
        top = p.fill * p.glass_height
        if p.layout == "column":
            return p.column * p.glass_bottom * top
        return top * (cls.half_width(p, 0.0) + cls.half_width(p, top))

    @classmethod
    def spacing_for(cls, p):
        """Rest spacing Δx: n particles of area Δx² fill the beer's region; mass m = ρ0 Δx²."""
        return math.sqrt(cls.beer_area(p) / p.n_particles)

    # -- allocation and initial state -----------------------------------------------------------
    def build(self):
        p = self.p
        self.spacing = self.spacing_for(p)
        self.support = p.h * self.spacing
        self.mass = p.rest_density * self.spacing ** 2
        self.margin = 0.5 * self.spacing
        self.pouring = p.layout == "pour"
        self.settles = p.settle > 0 and p.solver != "wcsph" and p.layout == "glass"
        self.has_foam = p.foam > 0 or (self.pouring and p.pour_foam > 0)
        n = p.n_particles
        self.x = self.array("x", n, "vec2")
        self.v = self.array("v", n, "vec2")
        self.x_next = self.array("x_next", n, "vec2")
        self.v_next = self.array("v_next", n, "vec2")
        self.kind = self.array("kind", n, "int")
        self.rho = self.array("rho", n)
        self.birth = self.array("birth", n if self.pouring else 1)
        self.decay_at = self.array("decay_at", n if self.has_foam else 1)
        position_based_foam = self.has_foam and p.solver != "wcsph"
        self.submerged = self.array("submerged", n if position_based_foam else 1)
        self.shepard_volume = self.array("shepard_volume", n)  # Σ_j V_j W_ij, for shepard (WCSPH, metrics)
        if p.solver == "wcsph":
            self.pressure = self.array("pressure_over_rho2", n)  # q = p/ρ², what the force needs
            self.rho_sorted = self.array("rho_sorted", n)
            self.acceleration = self.array("acceleration", n, "vec2")
        elif p.solver == "pbf":
            self.lam = self.array("lambda", n)
        # The neighbours of each particle within h, listed once a substep: room for twice the
        # π (h/Δx)² of the start's spacing (grow_neighbour_list makes room where a particle has more);
        # WCSPH lists only the later half of each pair.
        room = int((1 if p.solver == "wcsph" else 2) * math.pi * p.h ** 2 * p.compression) + 8
        self.neighbour_list = self.array("neighbour_list", (n, room), "int")
        self.neighbour_count = self.array("neighbour_count", n, "int")
        self.ddr_rest = self.ddr_rest_density(p.h)
        self.stats = self.array("stats", 4)  # max |v|, max |a|, max ρ, max neighbours of the last substep
        # The grid covers the glass and one cell around it; cells of size h.
        reach = max(p.glass_bottom, p.glass_top)
        self.grid_origin = (-0.5 * reach - self.support, -self.support)
        self.nx = int(math.ceil(reach / self.support)) + 3
        self.ny = int(math.ceil(p.glass_height / self.support)) + 3
        # One more cell than the grid: where particles wait before they are poured.
        self.cell_count = self.array("cell_count", self.nx * self.ny + 1, "int")
        self.cell_start = self.array("cell_start", self.nx * self.ny + 2, "int")
        self.order = self.array("order", n, "int")
        self.slot_column = self.array("slot_column", n, "int")
        self.terms = self.array("terms", (n, 7))
        if p.bubbles:
            self.bubble_x = self.array("bubble_x", p.bubbles, "vec2")
            self.bubble_size = self.array("bubble_size", p.bubbles)
            self.bubble_spawn = self.array("bubble_spawn", p.bubbles, "int")
            self.bubble_target = self.array("bubble_target", p.bubbles, "int")

    def initial_conditions(self):
        """Positions, velocities, kinds, pour times and foam decay times, as NumPy arrays."""
        p = self.p
        rng = np.random.default_rng(sandbox.settings()["seed"])
        n = p.n_particles
        v = np.zeros((n, 2))
        birth = np.zeros(n)
        kind = np.full(n, BEER, dtype=np.int32)
        if self.pouring:
            x, v, birth = self.tap(n)
            kind[rng.random(n) < p.pour_foam] = FOAM
        else:
            s = self.spacing / math.sqrt(p.compression)
            x = self.lattice(n, s)
            heads = np.count_nonzero(x[:, 1] > (1.0 - p.foam) * x[:, 1].max()) if p.foam > 0 else 0
            if self.settles:
                x = self.lattice(n, s, (self.settled_squeeze(), x[:, 1].max()))
            # The head: the highest particles, as many as the top `foam` of the rest lattice holds.
            kind[np.argsort(-x[:, 1], kind="stable")[:heads]] = FOAM
        decay_at = birth + rng.exponential(p.foam_life, n)
        return x, v, kind, birth, decay_at

    def lattice(self, n, s, squeeze=(0.0, 0.0)):
        """n points on a lattice filling the layout's region from the bottom up, row by row (the top
        row may be part-filled): s apart in a row, the rows s apart too, or, with squeeze = (β, H),
        s/(1 + c) apart where c = β d, d = H - y_0 the depth of the row's place y_0 in the square
        lattice, whose top row is at H (`squeezed_height`)."""
        p = self.p
        points = []
        row = 0
        while len(points) < n:
            y = self.squeezed_height((row + 0.5) * s, *squeeze)
            if p.layout == "column":
                left = -0.5 * p.glass_bottom
                xs = left + (np.arange(max(int(p.column * p.glass_bottom / s), 1)) + 0.5) * s
            else:
                half = self.half_width(p, y) - 0.5 * s
                k = int(half / s + 0.5)
                xs = (np.arange(-k, k) + 0.5) * s if k > 0 else np.zeros(1)
            points.extend((xi, y) for xi in xs)
            row += 1
            if row * s > 10 * p.glass_height:
                raise sandbox.ParamError(f"n_particles={n} does not fit into the glass")
        return np.array(points[:n], dtype=np.float64)

    @staticmethod
    def squeezed_height(y0, beta, top):
        """Where the lattice's row at y_0 goes when squeezed by c = β d, d = H - y_0 its depth in the
        square lattice (the beer above it; none above H): y = ∫_0^y_0 dy'/(1 + β max(H - y', 0))
        = ln((1 + β H)/(1 + β (H - y_0)))/β below H, and y_0 - H more above it."""
        if beta <= 0.0:
            return y0
        below = min(y0, top)
        return math.log((1.0 + beta * top) / (1.0 + beta * (top - below))) / beta + max(y0 - top, 0.0)

    def settled_squeeze(self):
        """β of the squeezed lattice the settling starts from: c = β d with β = 2 g dt²/(n h²), n
        the sweeps a substep, the compression the sweeps leave at depth d where each substep they
        must lift the beer by the g dt² that gravity moved it (README, "Stability": it grows like
        g dt² D/h²), each sweep by a part that grows with the compression."""
        p = self.p
        dt = p.frame_time / p.substeps
        return 2.0 * p.gravity * dt * dt / (p.iterations * self.support ** 2)

    def settle(self):
        """The settled start: `settle` frames of the frame's own substeps before t = 0, with gravity
        straight down (the phone upright, no slosh) and the velocities damped after each substep,
        v ← exp(-dt/τ) v, τ = SETTLE_TIME, then cleared. The beer at rest is the solver's fixed
        point, where the sweeps lift each particle by what gravity moved it in the substep, so it is
        compressed: a start at the rest spacing falls into that and bounces, and rings on. The
        squeezed lattice starts near the fixed point (`settled_squeeze`); the damped substeps take up the
        rest, the slowest mode last (its period is about a second, so a start from the rest lattice
        would need a second or more of them).
        The clock runs from -settle frames to 0, so no foam collapses before the start."""
        p = self.p
        dt = p.frame_time / p.substeps
        count = p.settle * p.substeps
        progress = Progress("sph_beer: settling the beer")  # `large` takes a while; a bar on terminals only
        for k in range(count):
            self.time = -(count - k) * dt
            self.position_based_substep(dt, gravity=(0.0, -p.gravity))
            position_based.damp(self.v, math.exp(-dt / SETTLE_TIME))
            progress(k + 1, count)
        self.v.fill(0.0)
        self.time = 0.0

    def tap(self, n):
        """The stream from a tap near the rim, left of the centre: rows of tap_width particles
        leaving at pour_speed, one row every Δx/pour_speed seconds."""
        p = self.p
        s = self.spacing
        rows = np.arange(n) // p.tap_width
        cols = np.arange(n) % p.tap_width
        x = np.stack([-0.22 * p.glass_bottom + (cols - 0.5 * (p.tap_width - 1)) * s,
                      np.full(n, p.glass_height - 2.0 * s)], axis=1)
        v = np.tile([0.0, -p.pour_speed], (n, 1))
        return x, v, rows * s / p.pour_speed

    def initialize(self):
        x, v, kind, birth, decay_at = self.initial_conditions()
        self.initial_birth = birth
        f = sandbox.runtime.np_float()
        self.x.from_numpy(x.astype(f))
        self.v.from_numpy(v.astype(f))
        self.kind.from_numpy(kind)
        if self.pouring:
            self.birth.from_numpy(birth.astype(f))
        if self.has_foam:
            self.decay_at.from_numpy(decay_at.astype(f))
        self.submerged.fill(0.0)  # the foam's beer fraction, set by each substep: none left from a run
        if self.settles:
            self.settle()
        self.last_dt = 0.0
        if self.p.bubbles:
            rng = np.random.default_rng(sandbox.settings()["seed"] + 1)
            m = self.p.bubbles
            top = 0.6 * self.p.fill * self.p.glass_height * (0.0 if self.pouring else 1.0)
            bx = np.stack([rng.uniform(-0.8, 0.8, m) * 0.5 * self.p.glass_bottom,
                           rng.uniform(0.0, 1.0, m) * top + 2 * self.p.bubble_radius], axis=1)
            self.bubble_x.from_numpy(bx.astype(f))
            self.bubble_size.from_numpy((self.p.bubble_radius * rng.uniform(1.0, 2.0, m)).astype(f))
            self.bubble_spawn.from_numpy(np.zeros(m, dtype=np.int32))
        # The first substep's limits: the initial speeds and densities (a compressed start is stiff).
        self.measure()
        speed = np.linalg.norm(v, axis=1).max() if len(v) else 0.0
        self.maxima = (float(speed), 0.0, float(self.rho.to_numpy().max()), 0.0)
        self.stats.from_numpy(np.array(self.maxima, f))

    # -- the pieces of a substep ---------------------------------------------------------------------
    def gravity_vector(self, t):
        """g(t) = g (sin θ, -cos θ), θ = tilt + slosh sin(2π t/T): the phone's tilt turns gravity."""
        p = self.p
        theta = p.tilt + p.slosh * math.sin(2.0 * math.pi * t / p.slosh_period)
        return p.gravity * math.sin(theta), -p.gravity * math.cos(theta)

    def glass(self):
        p = self.p
        return (p.walls, 0.5 * p.glass_bottom, (p.glass_top - p.glass_bottom) / (2.0 * p.glass_height),
                p.glass_height)

    def grid(self):
        """The arguments that locate the grid: cell starts, order, origin and size."""
        return (self.cell_start, self.order, self.grid_origin[0], self.grid_origin[1], self.nx, self.ny)

    def active(self):
        return (self.birth, self.pouring, self.time)

    def active_count(self):
        """Particles poured in so far (all of them, when nothing is poured)."""
        if not self.pouring:
            return self.p.n_particles
        return int(np.count_nonzero(self.initial_birth <= self.time))

    def rebuild_grid(self, x):
        neighbours.build_grid(x, *self.active(), self.cell_count, self.cell_start, self.order,
                              self.slot_column, self.grid_origin[0], self.grid_origin[1], self.support,
                              self.nx, self.ny)

    def drag(self):
        return (self.drag_index, float(self.drag_target[0]), float(self.drag_target[1]))

    def wcsph_limit(self):
        """The largest stable substep, from the last substep's maxima:
        dt = min(λ h/(c + v_max), 0.25 sqrt(h/a_max), 0.125 h² ρ0/μ), where c = c_s (ρ_max/ρ0)³ is
        the Tait sound speed at the densest particle (c² = dp/dρ), c_s at rest."""
        p = self.p
        v_max, a_max, rho_max, _ = self.maxima
        h = self.support
        limit = p.cfl * h / (self.sound_speed_at(rho_max) + v_max)
        if a_max > 0:
            limit = min(limit, 0.25 * math.sqrt(h / a_max))
        if p.viscosity > 0:
            limit = min(limit, 0.125 * h * h * p.rest_density / p.viscosity)
        return limit

    def sound_speed_at(self, rho):
        """c = c_s (ρ/ρ0)^((γ-1)/2), γ = 7, never below c_s."""
        return self.p.sound_speed * max(rho / self.p.rest_density, 1.0) ** 3

    def wcsph_substep(self, dt):
        p = self.p
        gx, gy = self.gravity_vector(self.time)
        maxima = wcsph.wcsph_substep(self.x, self.v, self.kind, *self.active(), self.cell_count,
                                     self.cell_start, self.order, self.slot_column, self.grid_origin[0],
                                     self.grid_origin[1], self.nx, self.ny,
                                     self.neighbour_list, self.neighbour_count, self.rho, self.rho_sorted,
                                     self.pressure, self.x_next, self.v_next, self.acceleration, self.stats,
                                     self.decay_at, self.has_foam, p.shepard, self.shepard_volume, dt, gx, gy,
                                     p.foam_weight, self.mass, self.support, p.rest_density,
                                     p.sound_speed, p.viscosity, self.margin, *self.glass(), *self.drag())
        self.maxima = tuple(float(value) for value in maxima)
        most = int(self.maxima[3])
        if most > self.neighbour_list.shape[1]:  # gathered from the cells this time; room for next
            self.grow_neighbour_list(most)

    def grow_neighbour_list(self, most):
        """Room for twice ``most`` neighbours a particle."""
        self.neighbour_list = self.reallocate("neighbour_list", (self.p.n_particles, 2 * most), "int")

    @staticmethod
    def ddr_rest_density(h):
        """ρ0 of double density relaxation: Σ_j (1 - r_j/h)² over a square lattice at the rest
        spacing, h in spacings (the particle itself left out, as in Clavet et al.)."""
        k = np.arange(-int(h) - 1, int(h) + 2)
        r = np.hypot(*np.meshgrid(k, k)).ravel() / h
        r = r[(r > 0) & (r < 1)]
        return float(((1 - r) ** 2).sum())

    def list_neighbours(self, x):
        """Each particle's neighbours within h, into self.neighbour_list / neighbour_count: the
        position-based solvers list them once a substep and every iteration loops over the list.
        The list grows (and is made again) if a particle has more neighbours than it holds."""
        while True:
            most = neighbours.list_neighbours(x, *self.active(), self.cell_start, self.order,
                                              self.grid_origin[0], self.grid_origin[1], self.support,
                                              self.nx, self.ny, self.neighbour_list, self.neighbour_count)
            if most <= self.neighbour_list.shape[1]:
                return
            self.grow_neighbour_list(most)

    def position_based_substep(self, dt, gravity=None):
        """One substep of pbf, pbf_gs or ddr, under g(t) or the given (gx, gy)."""
        p = self.p
        gx, gy = gravity or self.gravity_vector(self.time)
        walls = self.glass()
        position_based.predict(self.x, self.v, self.kind, *self.active(), self.x_next, self.submerged, self.has_foam,
                        dt, gx, gy, p.foam_weight,
                        self.margin, *walls, *self.drag())
        self.rebuild_grid(self.x_next)
        self.list_neighbours(self.x_next)
        lists = (self.neighbour_list, self.neighbour_count)
        # x_next holds x*; each iteration reads it and writes the corrected x* into the spare buffer.
        pred, spare = self.x_next, self.v_next
        for sweep in range(p.iterations):
            if p.solver == "pbf":
                position_based.pbf_lambda(pred, *self.active(), *lists, self.rho, self.lam, self.mass,
                                   self.support, p.rest_density, p.relaxation, *walls)
                position_based.pbf_project(pred, *self.active(), *lists, self.lam, spare, self.mass,
                                    self.support, p.rest_density, p.omega, self.margin, *walls)
                pred, spare = spare, pred
            elif p.solver == "ddr":
                stiff = self.support / dt ** 2  # k = κ h/dt²
                position_based.ddr_sweep(pred, self.cell_start, self.order, self.slot_column, *lists, sweep % 2,
                                  self.nx, self.ny, self.rho, self.support, dt, self.ddr_rest,
                                  p.ddr_stiffness * stiff, p.ddr_near_stiffness * stiff, self.margin, *walls)
            else:
                position_based.pbf_sweep(pred, self.cell_start, self.order, self.slot_column, *lists, sweep % 2,
                                  self.nx, self.ny, self.rho, self.mass, self.support, p.rest_density,
                                  p.relaxation, self.margin, *walls)
        position_based.finish_step(self.x, self.v, self.kind, *self.active(), *lists, pred, spare, self.stats,
                            self.decay_at, self.submerged, self.has_foam, dt, self.mass, self.support,
                            p.rest_density, p.xsph)
        self.x_next, self.v_next = pred, spare

    def advance(self):
        p = self.p
        start = self.time
        remaining = p.frame_time
        while remaining > 1e-9 * p.frame_time:
            if p.solver == "wcsph":
                dt = min(self.wcsph_limit(), p.dt) if p.adaptive else p.dt
                # Split what is left of the frame evenly rather than leave a sliver of a step.
                dt = remaining if dt >= remaining else remaining / 2 if 2 * dt >= remaining else dt
                self.wcsph_substep(dt)
            else:
                dt = p.frame_time / p.substeps
                self.position_based_substep(dt)
            self.last_dt = dt
            self.time += dt
            remaining -= dt
        if p.bubbles:
            gx, gy = self.gravity_vector(self.time)
            _, hb, slope, height = self.glass()
            bubbles.advance_bubbles(self.bubble_x, self.bubble_size, self.bubble_spawn, self.bubble_target,
                                    self.x, self.v, self.kind, self.decay_at, self.has_foam,
                                    *self.active(), self.frame, *self.grid(), p.frame_time, gx, gy,
                                    self.mass, self.support, p.rest_density, p.foam_life, p.bubble_rise,
                                    p.bubble_growth, p.bubble_radius, hb, slope, height)
        self.time = start  # the base class adds the frame's time
        return p.frame_time

    def key(self, key):
        """The arrow keys tilt the phone by TILT_STEP, within the tilt's range: ← turns gravity
        towards -x (the beer runs left), → towards +x. Turning gravity moves the potential
        energy's zero, so the guard measures energy growth from the new tilt."""
        if key not in ("left", "right"):
            return False
        spec = next(q for q in self.PARAMS if q.name == "tilt")
        step = -TILT_STEP if key == "left" else TILT_STEP
        self.set_param("tilt", min(max(self.p.tilt + step, spec.low), spec.high))
        self.state_changed()
        return True

    # -- what is measured and shown ------------------------------------------------------------------
    def measure(self):
        p = self.p
        self.rebuild_grid(self.x)
        gx, gy = self.gravity_vector(self.time)
        metrics.measure_terms(self.x, self.v, *self.active(), *self.grid(), self.rho, self.terms, gx, gy,
                              self.mass, self.support, p.rest_density, p.sound_speed, *self.glass(),
                              p.solver == "wcsph", p.solver == "wcsph" and p.shepard,
                              self.shepard_volume)
        terms = self.terms.to_numpy().astype(np.float64)
        active = terms[:, 6] > 0
        kinetic, potential, internal = terms[:, :3].sum(axis=0)
        if p.solver != "wcsph":
            internal = 0.0  # the position-based solvers have no equation of state
        count = max(int(active.sum()), 1)
        return {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.pressure": internal,
            "energy.total": kinetic + potential + internal,
            "density.max_rel_error": float(terms[active, 3].max()) if active.any() else 0.0,
            "density.mean_rel_error": float(terms[active, 3].sum() / count),
            "particles.escaped": float(terms[:, 5].sum()),
            "dt": self.last_dt,
            "neighbours.mean": float(terms[active, 4].sum() / count),
        }

    def stability_limit(self):
        if self.p.solver != "wcsph":
            return None
        v_max, _, rho_max, _ = self.maxima
        courant = self.last_dt * (self.sound_speed_at(rho_max) + v_max) / self.support
        sign = ">" if courant > CFL_LIMIT else "<="
        return f"CFL number dt·(c + v_max)/h = {courant:.3g} {sign} {CFL_LIMIT} (Becker & Teschner)"

    def energy_scale(self):
        """M (g H + u²/2): the energy of lifting all the beer by the glass's height, plus what the
        sloshing tilt can give it: tilted by θ for half a period T/2, gravity's pull along the glass
        accelerates the beer to u = g sin θ T/2 (the tilt does work on the beer; without it the
        shaken glass would be stopped for the energy it is driven to)."""
        p = self.p
        g = max(p.gravity, 1e-3)
        u = g * math.sin(min(p.slosh, math.pi / 2)) * p.slosh_period / 2
        return self.mass * p.n_particles * (g * p.glass_height + u * u / 2)

    def state(self):
        s = {"x": self.x.to_numpy(), "v": self.v.to_numpy(), "kind": self.kind.to_numpy(),
             "rho": self.rho.to_numpy()}
        if self.p.bubbles:
            s["bubble_x"] = self.bubble_x.to_numpy()
            s["bubble_size"] = self.bubble_size.to_numpy()
        return s

    @property
    def view(self):
        p = self.p
        w = 0.5 * max(p.glass_top, p.glass_bottom)
        pad = 0.12 * max(p.glass_height, 2 * w)
        return (-w - pad, -pad, w + pad, p.glass_height + pad)

    def glass_outline(self):
        """Corners of the glass, counter-clockwise from the bottom left."""
        p = self.p
        return np.array([[-0.5 * p.glass_bottom, 0.0], [0.5 * p.glass_bottom, 0.0],
                         [0.5 * p.glass_top, p.glass_height], [-0.5 * p.glass_top, p.glass_height]])

    def draw(self, canvas):
        p = self.p
        canvas.clear(BACKGROUND)
        x0, y0, x1, _ = self.view
        wall = 0.04 * p.glass_bottom
        corners = self.glass_outline()
        # The table, the glass's thick bottom and the inside of the glass.
        canvas.polygon(np.array([[x0, y0], [x1, y0], [x1, -wall], [x0, -wall]]), (0.30, 0.20, 0.13))
        canvas.polygon(np.array([[-0.5 * p.glass_bottom - wall, -wall], [0.5 * p.glass_bottom + wall, -wall],
                                 [0.5 * p.glass_bottom, 0.0], [-0.5 * p.glass_bottom, 0.0]]), (0.55, 0.6, 0.65))
        canvas.polygon(corners, (0.15, 0.17, 0.21))
        self.draw_liquid(canvas)
        if p.bubbles:
            canvas.rings(self.bubble_x, self.bubble_size, 0.35 * p.bubble_radius, (1.0, 0.93, 0.7))
        # The glass walls, with a highlight inside the left one.
        canvas.lines(corners[[0, 1]], corners[[3, 2]], wall, (0.72, 0.78, 0.84))
        shine = corners[[0, 3]] * [0.8, 1.0] + [[0, 0.1 * p.glass_height], [0, -0.1 * p.glass_height]]
        canvas.lines(shine[:1], shine[1:], 0.4 * wall, (0.85, 0.9, 0.95))

    def draw_liquid(self, canvas):
        """The beer and the foam as level sets c(x) = 1/2 of their volume fractions on a grid of
        nodes Δx/1.5 apart. Depth shading without moving the surface: the beer's values are remapped
        to v = 1/2 + (c - 1/2)(1 + 3 D), D in [0, 1] the depth below the surface along g, so v = 1/2
        exactly where c = 1/2 and the deep beer shows darker."""
        p = self.p
        self.rebuild_grid(self.x)
        cell = self.spacing / 1.5
        x0, y0, x1, y1 = self.view
        shape = (int((x1 - x0) / cell) + 2, int((y1 - y0) / cell) + 2)
        beer = np.zeros(shape, sandbox.runtime.np_float())
        foam = np.zeros_like(beer)
        surface.liquid_field(self.x, self.kind, *self.active(), *self.grid(), beer, foam, x0, y0, cell,
                             self.mass, self.support, p.rest_density)
        gx, gy = self.gravity_vector(self.time)
        down = np.array([gx, gy]) / max(math.hypot(gx, gy), 1e-12)
        x = self.x.to_numpy()
        kind = self.kind.to_numpy()
        active = slice(None) if not self.pouring else self.birth.to_numpy() <= self.time
        depth_of = x[active] @ down
        if depth_of.size:
            top, bottom = depth_of.min(), depth_of.max()
            u, w = np.meshgrid(x0 + np.arange(shape[0]) * cell, y0 + np.arange(shape[1]) * cell, indexing="ij")
            depth = np.clip(((u * down[0] + w * down[1]) - top) / max(bottom - top, 1e-12), 0.0, 1.0)
            shaded = 0.5 + (beer - 0.5) * (1.0 + 3.0 * depth)
            canvas.scalar_field(shaded, (x0, y0), cell, np.array(AMBER), vmin=0.5, vmax=2.5, iso=0.5,
                                iso_color=(1.0, 0.85, 0.45))
        if (kind == FOAM).any():
            canvas.scalar_field(foam, (x0, y0), cell, np.array(FOAM_WHITE), vmin=0.5, vmax=1.0, iso=0.5,
                                iso_color=(0.97, 0.95, 0.9))
