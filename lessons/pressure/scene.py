"""The pressure model (Matyka & Ollila 2003): a closed mass-spring shell with an ideal gas inside —
water balloons and cells.

Each balloon is a ring of N point masses joined by springs (and optionally bend springs between
every second point). The gas inside obeys P = nRT / A, A the enclosed area by the shoelace formula;
each edge of length L and outward normal n is pushed by P L n, half to each end. Balloons touch the
ground, the walls, two moving plates and each other (shell points against shell edges) through
penalty springs with Coulomb friction. Integrator: symplectic Euler (see README.md).

Every force is gathered per point — each point sums its own two edges' spring and pressure forces
and its contacts, and the edges a point of another balloon presses on gather that push back from a
per-point contact record — so no float is ever added atomically into the state: runs are
bit-identical across thread counts.

The formulas are in formulas.py, the contact search in contacts.py, the kernels in kernels.py;
this module holds the equilibrium and the scene.
"""
import math

import numpy as np

import sandbox
from sandbox import Param

from .contacts import NEIGHBOUR_CAPACITY
from .kernels import (COEFFICIENTS, Contacts, Shells, add_contact_energies, count_self_intersections, point_energies,
                      substep_apart, substep_kernel)

#: The gas pressure never uses an area below this fraction of the rest area: P stays finite even if
#: a shell were crushed flat or turned inside out (the crush preset shows it never needs to act).
AREA_FLOOR = 1e-6
# -- the equilibrium (README: "The free balloon") ------------------------------------------------
def regular_polygon_area(radius, n_points):
    """A = (N/2) R² sin(2π/N), the area of the regular N-gon of circumradius R."""
    return 0.5 * n_points * radius * radius * math.sin(2 * math.pi / n_points)


def equilibrium_radius(nRT, rest_radius, n_points, k_s, k_bend=0.0):
    """The radius where a free regular N-gon's springs balance its gas:
    R (R - R0) = nRT / (2 N K), K = k_s sin²(π/N) + k_bend sin²(2π/N), so
    R = R0/2 + √(R0²/4 + nRT / (2 N K))  (derived in README.md)."""
    stiffness = k_s * math.sin(math.pi / n_points) ** 2 + k_bend * math.sin(2 * math.pi / n_points) ** 2
    return 0.5 * rest_radius + math.sqrt(0.25 * rest_radius ** 2 + nRT / (2 * n_points * stiffness))


@sandbox.register("pressure")
class Pressure(sandbox.Scene):
    """Balloons: mass-spring shells filled with an ideal gas."""

    PARAMS = (
        Param("n_points", 64, "point masses per shell", low=3, high=100_000),
        Param("n_balloons", 1, "number of balloons", low=1, high=10_000),
        Param("radius", 0.25, "rest radius R0 of a shell: its springs' rest lengths are those of "
              "the regular N-gon of this radius", "m", low=0.0, high=100.0, low_open=True),
        Param("nRT", 5.0, "gas amount times temperature: P = nRT / A", "J", low=0.0, high=1e9,
              interactive=True),
        Param("k_s", 2000.0, "stiffness of each shell spring", "N/m", low=0.0, high=1e12,
              low_open=True, interactive=True),
        Param("k_d", 0.5, "damping of each spring along its length", "N s/m", low=0.0, high=1e9,
              interactive=True),
        Param("k_bend", 0.0, "stiffness of the bend springs between every second point (0: none)",
              "N/m", low=0.0, high=1e12),
        Param("mass", 0.005, "mass of each point", "kg", low=0.0, high=1e6, low_open=True),
        Param("dt", 1 / 1200, "seconds per substep", "s", low=0.0, high=0.1, low_open=True),
        Param("substeps", 20, "substeps per frame", low=1, high=100_000),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("k_contact", 2000.0, "penalty stiffness of every contact", "N/m", low=0.0, high=1e12,
              low_open=True),
        Param("contact_damping", 0.2, "damping of the normal contact velocity", "N s/m", low=0.0,
              high=1e9, interactive=True),
        Param("friction", 0.4, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0,
              interactive=True),
        Param("ground", True, "contact with the ground y = 0"),
        Param("walls", False, "contact with walls at x = ±box_width/2"),
        Param("box_width", 3.0, "distance between the walls", "m", low=0.0, high=1e4, low_open=True),
        Param("balloon_contacts", True, "contacts between balloons (points against edges)"),
        Param("plates", False, "two horizontal plates that close on the balloon and open again"),
        Param("plate_gap", 0.2, "the gap the plates close to", "m", low=-100.0, high=100.0),
        Param("plate_speed", 0.5, "speed of each plate", "m/s", low=0.0, high=100.0, low_open=True),
        Param("plate_hold", 1.0, "seconds the plates stay closed before they open", "s", low=0.0,
              high=1e6),
        Param("inflate_time", 0.0, "seconds over which nRT ramps from inflate_from·nRT to nRT "
              "(0: no ramp)", "s", low=0.0, high=1e6),
        Param("inflate_from", 0.02, "fraction of nRT at the start of the ramp (> 1 deflates)",
              low=0.0, high=1e3),
        Param("start_inflated", True, "start at the equilibrium radius (else at the rest radius)"),
        Param("drop_height", 1.0, "height of the (lowest) balloon centre at the start", "m",
              low=-1e4, high=1e4),
    )
    PRESETS = {
        "default": {},
        "cell": dict(gravity=0.0, ground=False, plates=True, plate_gap=0.2, plate_speed=0.4,
                     plate_hold=0.5, k_bend=300.0, friction=0.2, drop_height=0.0),
        "inflate": dict(inflate_time=3.0, inflate_from=0.02, nRT=12.0, drop_height=0.3),
        "pile": dict(n_balloons=20, nRT=20.0, walls=True, box_width=2.4, drop_height=0.5, friction=0.3),
        "hard": dict(k_s=1e5, nRT=500.0, k_contact=1e5, dt=1 / 4000, substeps=67),
        "crush": dict(gravity=0.0, ground=False, plates=True, plate_gap=0.0, plate_speed=0.3,
                      plate_hold=1e6, drop_height=0.0),
    }
    PRESET_DOCS = {
        "default": "a water balloon dropped on the ground",
        "cell": "a cell with bend stiffness squeezed between two closing plates and released",
        "inflate": "nRT ramped up from 2% to 12 J over 3 s: the balloon blows up on the ground",
        "pile": "20 balloons dropped into a box",
        "hard": "very high pressure and stiffness at a large dt (dt·ω = 2.5 > 1.95): the guard stops it",
        "crush": "plates closing to a zero gap: the gas resists, the area stays positive",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "springs Σ k (|d| - r)²/2 plus contacts Σ k_contact depth²/2 (J)",
        "energy.pressure": "Σ_balloons nRT ln(A0 / A), the work done on the gas (J)",
        "energy.total": "kinetic + potential + elastic + pressure (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "area.rel_error": "max over balloons of |A / A_eq - 1|, A_eq the free equilibrium area for the current nRT",
        "area.min": "smallest enclosed area of any balloon (m²)",
        "shell.self_intersections": "crossing pairs of edges within a shell (a fold; 0 when healthy)",
        "contact.max_depth": "deepest point of any shell inside another shell (m; with balloon contacts)",
        "contact.overflow": "balloons with more overlapping neighbours than the contact search holds (must stay 0)",
    }
    grab_radius = 0.1

    # -- parameters and layout --------------------------------------------------------------
    def validate(self, p):
        if p.k_bend > 0 and p.n_points < 5:
            raise sandbox.ParamError(f"k_bend={p.k_bend:g} needs n_points >= 5 (bend springs join i and "
                                     f"i + 2), not n_points={p.n_points}")
        if p.walls and p.box_width < 2.3 * self.start_radius(p):
            raise sandbox.ParamError(f"box_width={p.box_width:g} m is too narrow for a balloon of radius "
                                     f"{self.start_radius(p):.3g} m; allowed: >= {2.3 * self.start_radius(p):.3g} m")
        if p.plates and p.plate_gap >= 2 * self.start_radius(p):
            raise sandbox.ParamError(f"plate_gap={p.plate_gap:g} m does not squeeze the balloon; allowed: "
                                     f"< its diameter {2 * self.start_radius(p):.3g} m")

    @staticmethod
    def start_radius(p):
        nRT0 = p.nRT * (p.inflate_from if p.inflate_time > 0 else 1.0)
        return equilibrium_radius(nRT0, p.radius, p.n_points, p.k_s, p.k_bend) if p.start_inflated else p.radius

    def gas_amount(self, t):
        """nRT at time t: the ramp nRT (f0 + (1 - f0) min(t / T, 1)), or nRT without one."""
        p = self.p
        if p.inflate_time <= 0:
            return p.nRT
        return p.nRT * (p.inflate_from + (1.0 - p.inflate_from) * min(t / p.inflate_time, 1.0))

    def plate_schedule(self, t):
        """(gap, closing speed of each plate) at time t: close from the balloon's diameter to
        plate_gap at plate_speed, hold for plate_hold, open again to the diameter."""
        p = self.p
        open_gap = 2 * self.start_radius(p)
        travel = (open_gap - p.plate_gap) / (2 * p.plate_speed)
        if t < travel:
            return open_gap - 2 * p.plate_speed * t, p.plate_speed
        if t < travel + p.plate_hold:
            return p.plate_gap, 0.0
        if t < 2 * travel + p.plate_hold:
            return p.plate_gap + 2 * p.plate_speed * (t - travel - p.plate_hold), -p.plate_speed
        return open_gap, 0.0

    def centres(self):
        """Balloon centres: one at (0, drop_height), or rows across the box from drop_height up,
        jittered sideways by the seeded generator."""
        p = self.p
        b = p.n_balloons
        spacing = 2.3 * self.start_radius(p)
        cols = max(1, int(p.box_width // spacing)) if p.walls else max(1, math.ceil(math.sqrt(b)))
        k = np.arange(b)
        row, col = k // cols, k % cols
        x = (col - 0.5 * (cols - 1)) * spacing
        if b > 1:
            rng = np.random.default_rng(sandbox.settings()["seed"])
            x = x + rng.uniform(-0.1, 0.1, b) * self.start_radius(p)
        return np.stack([x, p.drop_height + row * spacing], axis=1)

    @property
    def view(self):
        p = self.p
        r = self.start_radius(p)
        if p.walls:
            w = p.box_width / 2
            top = self.centres()[:, 1].max() + 1.5 * r
            return (-w - 0.1, -0.1, w + 0.1, max(top, p.box_width))
        if p.ground:
            bottom, top = -0.1, max(p.drop_height + 1.5 * r, 2.5 * r)
        else:
            bottom, top = p.drop_height - 1.6 * r, p.drop_height + 1.6 * r
        half = 0.5 * (top - bottom)
        if p.plates:  # a balloon pressed flat is up to π R long
            half = max(half, 1.8 * r)
        return (-half, bottom, half, bottom + 2 * half)

    @property
    def energy_growth(self):
        # Plates, the inflate ramp and the mouse do work on the balloons: no bound while they can.
        return None if (self.p.plates or self.p.inflate_time > 0 or self.drag_index >= 0) else 0.5

    def energy_scale(self):
        return max(self._energy_magnitude, 1e-12)

    def stability_limit(self):
        """Symplectic Euler on a mode ẍ = -ω² x - γ ẋ is stable for dt ω <= √(4 - 2 γ dt), γ = 4 k_d / m
        per kind of spring. A quick first test bounds the stiffest shell mode by Gershgorin,
        ω² <= (4 (k_s + k_bend) + P + k_contact)/m (each point has two springs of each kind, the gas
        couples it to its neighbours by P/2 each, a contact with the ground, a wall or a plate adds
        k_contact), P the highest gas pressure of the run before the last frame measured: nRT over
        the smallest area of the frames before it (held above the kernels' floor). Where that bound
        holds, so does the limit. Where it does not, and the guard checks the energy (so that an
        accepted frame has not blown up), the verdict is the Lanczos estimate λ of ω_max² for the
        shell and its gas at the last frame the guard accepted (:meth:`omega_max`), or where that
        holds ω_max² <= λ + k_contact/m (Weyl): what a contact, touching now or on landing, can add."""
        p = self.p
        z, bound = self.gershgorin(self.smallest_area_before)
        if z <= bound or self._shell_omega is None or self.energy_growth is None:
            return sandbox.guard.Limit(z, bound, "Gershgorin bound, ω² <= (4 (k_s + k_bend) + P + k_contact)/m",
                                       name="dt·ω")
        needs = f"symplectic Euler needs dt·ω_max <= √(4 - 2γ dt); Gershgorin's bound: dt·ω <= {z:.3g}"
        z_shell = p.dt * self._shell_omega
        where = f"of the shell and its gas at frame {self._shell_omega_frame}"
        if z_shell > bound:
            return sandbox.guard.Limit(z_shell, bound, f"Lanczos estimate {where}", needs=needs)
        contact = p.k_contact / p.mass if (p.ground or p.walls or p.plates or self.contacts_on) else 0.0
        return sandbox.guard.Limit(p.dt * math.sqrt(self._shell_omega ** 2 + contact), bound,
                                   f"ω_max² <= λ + k_contact/m, λ the Lanczos estimate {where}, k_contact/m what a "
                                   "contact adds", needs=needs)

    def accepted(self):
        """After a frame the guard let through: where Gershgorin's test fails, estimate ω_max of the
        shell and gas again (warm-started) every 10 frames, or sooner where the pressure in the bound
        has moved by 1%, so that a verdict has an estimate of a recent accepted state."""
        if self.energy_growth is None:  # only finiteness is checked: an accepted state may have blown up
            return
        z, bound = self.gershgorin(self.smallest_area)
        stale = self._shell_omega is None or self.frame - self._shell_omega_frame >= 10 \
            or abs(z / self._shell_omega_z - 1) > 0.01  # the gas pressure has moved since
        if z > bound and stale:
            self._shell_omega, self._shell_omega_frame, self._shell_omega_z = self.omega_max(), self.frame, z

    def gershgorin(self, area):
        """(dt·ω, √(4 - 2γ dt)): Gershgorin's bound on dt·ω_max at the gas pressure nRT/area (area held
        above the kernels' floor), and symplectic Euler's limit with the springs' damping γ."""
        p = self.p
        pressure = self.gas_amount(self.time) / max(area, AREA_FLOOR * self.rest_area)
        omega = math.sqrt((4 * (p.k_s + p.k_bend) + pressure + p.k_contact) / p.mass)
        gamma = 4 * p.k_d * (1 + (p.k_bend > 0)) / p.mass
        return omega * p.dt, math.sqrt(max(4 - 2 * gamma * p.dt, 0.0))

    def state_changed(self, rebase_energy=True):
        super().state_changed(rebase_energy)
        if rebase_energy:
            self._shell_omega = None
            self.accepted()

    def omega_max(self):
        """ω_max = √λ_max(M⁻¹K) of the shells and their gas at the current state, K = -∂f/∂x of
        the spring and gas forces: a Lanczos estimate (from below, warm-started from the last
        estimate's vector), each product K u a central difference of the lesson's own step without
        contacts, f(x ± εu) at zero velocity (so that no damping enters)."""
        n, fl = self.p.n_points * self.p.n_balloons, sandbox.runtime.np_float()
        x0 = self.x.to_numpy().astype(np.float64)
        eps = self.rest * (1e-6 if fl == np.float64 else 1e-3)
        self.write_coefficients(self.time)
        if not hasattr(self, "_probe"):  # a step from (x, 0) into scratch: its velocity is dt f(x, 0)/m
            x, v = self.array("probe_x", n, "vec2"), self.array("probe_v", n, "vec2")
            self._probe = (x, v, Shells(x=x, v=self.array("probe_v0", n, "vec2"),
                                        x_out=self.array("probe_x_out", n, "vec2"), v_out=v, area=self.area,
                                        centre=self.centre, reach=self.reach))
        x, v, probe = self._probe

        def acceleration(y):  # f(y, 0)/m, through one step from v = 0: v' = dt f/m
            x.from_numpy(y.astype(fl))
            substep_apart(probe, self.coefficients, 0, -1, self.p.k_bend > 0, False, False, False)
            return v.to_numpy().astype(np.float64) / self.p.dt

        def apply(u):
            step = eps / max(float(np.abs(u).max()), 1e-300)
            return (acceleration(x0 - step * u) - acceleration(x0 + step * u)) / (2 * step)

        lam, self._omega_vector = sandbox.guard.lanczos_top(apply, np.full(n, self.p.mass), self._omega_vector,
                                                            steps=40 if self._omega_vector is None else 20)
        return math.sqrt(max(lam, 0.0))

    # -- allocation and state ------------------------------------------------------------------
    @property
    def contacts_on(self):
        return self.p.balloon_contacts and self.p.n_balloons > 1

    def build(self):
        p = self.p
        n = p.n_points * p.n_balloons
        self.x = self.array("x", n, "vec2")
        self.v = self.array("v", n, "vec2")
        self.x_new = self.array("x_new", n, "vec2")
        self.v_new = self.array("v_new", n, "vec2")
        self.area = self.array("area", p.n_balloons)
        self.centre = self.array("centre", p.n_balloons, "vec2")
        self.reach = self.array("reach", p.n_balloons)
        if self.contacts_on:
            self.contact_edge = self.array("contact_edge", n, "int")
            self.contact_t = self.array("contact_t", n)
            self.contact_depth = self.array("contact_depth", n)
            self.contact_push = self.array("contact_push", n, "vec2")
            capacity = min(p.n_balloons - 1, NEIGHBOUR_CAPACITY)
            self.neighbours = self.array("neighbours", (p.n_balloons, 1 + capacity), "int")
            self.contacts = Contacts(contact_edge=self.contact_edge, contact_t=self.contact_t,
                                     contact_depth=self.contact_depth, contact_push=self.contact_push,
                                     neighbours=self.neighbours)
        self.coefficients = self.array("coefficients", (p.substeps, len(COEFFICIENTS)))
        self.energy_terms = self.array("energy_terms", (n, 3))
        self.crossings = self.array("crossings", n, "int")
        # One pack for each way round: every substep swaps the state and the state it writes.
        shape = dict(area=self.area, centre=self.centre, reach=self.reach)
        self.shells = {id(self.x): Shells(x=self.x, v=self.v, x_out=self.x_new, v_out=self.v_new, **shape),
                       id(self.x_new): Shells(x=self.x_new, v=self.v_new, x_out=self.x, v_out=self.v, **shape)}
        r = p.radius
        self.rest = 2 * r * math.sin(math.pi / p.n_points)
        self.rest_bend = 2 * r * math.sin(2 * math.pi / p.n_points)
        self.rest_area = regular_polygon_area(r, p.n_points)

    def initial_conditions(self):
        """Positions and velocities: counter-clockwise regular N-gons at rest."""
        p = self.p
        angle = 2 * np.pi * np.arange(p.n_points) / p.n_points
        ring = self.start_radius(p) * np.stack([np.cos(angle), np.sin(angle)], axis=1)
        x = (self.centres()[:, None, :] + ring[None, :, :]).reshape(-1, 2)
        return x, np.zeros_like(x)

    def initialize(self):
        x, v = (a.astype(sandbox.runtime.np_float()) for a in self.initial_conditions())
        self.x.from_numpy(x)
        self.v.from_numpy(v)
        self._energy_magnitude = None
        self.smallest_area = regular_polygon_area(self.start_radius(self.p), self.p.n_points)
        self.smallest_area_before = self.smallest_area
        self._omega_vector = None

    def surfaces(self, t):
        """(plate_low, plate_high, plate_speed) at time t (zeros without plates)."""
        if not self.p.plates:
            return 0.0, 0.0, 0.0
        gap, speed = self.plate_schedule(t)
        c = self.p.drop_height
        return c - 0.5 * gap, c + 0.5 * gap, speed

    def write_coefficients(self, t0):
        """The coefficient table of the frame starting at t0: row s holds the parameters (the
        interactive ones as they are now) and the gas and plates at t0 + s dt."""
        p = self.p
        rows = []
        for s in range(p.substeps):
            t = t0 + s * p.dt
            low, high, speed = self.surfaces(t)
            values = dict(dt=p.dt, mass=p.mass, gravity=p.gravity, nRT=self.gas_amount(t),
                          area_floor=AREA_FLOOR * self.rest_area, rest_area=self.rest_area,
                          rest=self.rest, rest_bend=self.rest_bend, k_s=p.k_s, k_d=p.k_d,
                          k_bend=p.k_bend, k_contact=p.k_contact, contact_damping=p.contact_damping,
                          friction=p.friction, half_width=p.box_width / 2, plate_low=low,
                          plate_high=high, plate_speed=speed, drag_x=float(self.drag_target[0]),
                          drag_y=float(self.drag_target[1]))
            rows.append([values[name] for name in COEFFICIENTS])
        self.coefficients.from_numpy(np.array(rows, dtype=sandbox.runtime.np_float()))

    def step_into(self, s):
        """One symplectic Euler step of the state (x, v) with coefficient row s, into (x_new, v_new)."""
        p = self.p
        if self.contacts_on:
            substep_kernel(self.shells[id(self.x)], self.contacts, self.coefficients, s, self.drag_index,
                           p.k_bend > 0, p.ground, p.walls, p.plates)
        else:
            substep_apart(self.shells[id(self.x)], self.coefficients, s, self.drag_index, p.k_bend > 0, p.ground,
                          p.walls, p.plates)

    def advance(self):
        self.write_coefficients(self.time)
        for s in range(self.p.substeps):
            self.step_into(s)
            self.x, self.x_new = self.x_new, self.x
            self.v, self.v_new = self.v_new, self.v
        return self.p.substeps * self.p.dt

    # -- metrics, state, drawing ---------------------------------------------------------------
    def synchronized_velocity(self):
        """The velocity at the time of the positions. Symplectic Euler is leapfrog: the v that moved
        the points to x_n is v at t_n - dt/2, so v(t_n) = v + (dt/2) f(x_n)/m = (v + v')/2 with v'
        the next step's velocity (computed here into scratch, the state is left alone). With it the
        measured energy error is O(dt²) and bounded; with v itself, free fall alone would show a
        drift of g² dt t / 2 per kilogram. The step also brings areas and contacts up to date."""
        self.write_coefficients(self.time)
        self.step_into(0)
        return 0.5 * (self.v.to_numpy().astype(np.float64) + self.v_new.to_numpy().astype(np.float64))

    def measure(self):
        p = self.p
        v = self.synchronized_velocity()
        nRT = self.gas_amount(self.time)
        point_energies(self.shells[id(self.x)], self.coefficients, self.energy_terms, p.k_bend > 0, p.ground,
                       p.walls, p.plates)
        if self.contacts_on:
            add_contact_energies(self.contacts, self.coefficients, self.energy_terms)
        count_self_intersections(self.x, self.crossings, p.n_points)
        potential, elastic, gas = self.energy_terms.to_numpy().astype(np.float64).sum(axis=0)
        kinetic = 0.5 * p.mass * float((v * v).sum())  # E_k = Σ m |v|² / 2
        area = self.area.to_numpy().astype(np.float64)
        self.smallest_area_before = self.smallest_area  # what stability_limit judges this frame by
        if np.isfinite(area).any():
            self.smallest_area = min(self.smallest_area, float(np.nanmin(area)))
        r_eq = equilibrium_radius(nRT, p.radius, p.n_points, p.k_s, p.k_bend)
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.pressure": gas, "energy.total": kinetic + potential + elastic + gas,
            "momentum.x": p.mass * v[:, 0].sum(), "momentum.y": p.mass * v[:, 1].sum(),
            "area.rel_error": float(np.abs(area / regular_polygon_area(r_eq, p.n_points) - 1).max()),
            "area.min": float(area.min()),
            "shell.self_intersections": float(self.crossings.to_numpy().sum()),
        }
        if self.contacts_on:
            out["contact.max_depth"] = float(self.contact_depth.to_numpy().max())
            capacity = self.neighbours.shape[1] - 1
            out["contact.overflow"] = float(np.count_nonzero(self.neighbours.to_numpy()[:, 0] > capacity))
        if self._energy_magnitude is None:
            self._energy_magnitude = abs(kinetic) + abs(potential) + abs(elastic) + abs(gas) + nRT * p.n_balloons
        return out

    def state(self):
        return {"x": self.x.to_numpy(), "v": self.v.to_numpy()}

    def draw(self, canvas):
        p = self.p
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        if p.ground:
            canvas.polygon(np.array([[x0 - 1, y0 - 1], [x1 + 1, y0 - 1], [x1 + 1, 0.0], [x0 - 1, 0.0]]),
                           (0.55, 0.5, 0.45))
        if p.walls:
            w = p.box_width / 2
            canvas.lines(np.array([[-w, 0.0], [w, 0.0]]), np.array([[-w, y1], [w, y1]]), 0.02, (0.3, 0.3, 0.3))
        if p.plates:
            low, high, _ = self.surfaces(self.time)
            slab = 0.1 * (y1 - y0)
            for a, b in ((low - slab, low), (high, high + slab)):
                canvas.polygon(np.array([[x0 - 1, a], [x1 + 1, a], [x1 + 1, b], [x0 - 1, b]]), (0.45, 0.45, 0.5))
        x = self.x.to_numpy()
        n, b = p.n_points, p.n_balloons
        starts = np.arange(b, dtype=np.int32) * n
        hue = np.linspace(0.0, 1.0, b, endpoint=False)[:, None]
        colors = 0.55 + 0.35 * np.cos(2 * np.pi * (hue + np.array([[0.0, 1 / 3, 2 / 3]])))
        canvas.polygons(x, starts, np.full(b, n, dtype=np.int32), colors)
        ring = np.arange(n * b).reshape(b, n)
        edges = np.stack([ring, np.roll(ring, -1, axis=1)], axis=2).reshape(-1, 2).astype(np.int32)
        canvas.segments(x, edges, 0.008, (0.15, 0.2, 0.35))
