"""The groups the lesson's kernels take their arguments in, so that no kernel takes more than a
dozen: argument packs of the arrays (``ti.types.argpack``; a dataclass cannot hold an ndarray) and
dataclasses of the scalar coefficients (``ti.dataclass``). Each member still counts towards
Taichi's limit on a kernel's arguments.

    Particles  the particles' state: x, v, kind, ρ, pour times, foam decay times
    Grid       the neighbour grid: its arrays (neighbours.sort_into_cells) and its origin and size
    Neighbours the position-based solvers' neighbour lists: nbr[i, :count[i]]
    Pairs      WCSPH's per-slot work arrays: the later neighbours, sorted copies, q = p/ρ², a, maxima
    Bubbles    the bubbles: positions, radii, how often each was spawned, the particle it foams
    Fluid      the fluid's coefficients: m, h, ρ0, c_s, μ, the foam's weight, the glass's margin
    Glass      the glass's planes: half the bottom's width, the walls' slope, the height
    Step       this substep: t, dt, gravity, the particle dragged by the mouse and its target
    BubbleLife the bubbles' and the foam's constants: the foam's mean life, rise, growth, new radius

A type is made when this module is imported, which may be before the runtime starts, so its floats
are remade in place for the runtime's precision by :func:`settle` (as sandbox.types does for vec2)
before any kernel that takes one compiles.
"""
import taichi as ti

import sandbox

_made = []  # (type, maker) of every group, for settle()


def _precision():
    held = sandbox.runtime.settings()
    return ti.f64 if held and held["precision"] == "f64" else ti.f32


def _group(make):
    made = make(_precision())
    _made.append((made, make))
    return made


def settle():
    """Remake every group for this process's precision (the scene calls this before it runs)."""
    fp = sandbox.runtime.float_dtype()
    for made, make in _made:
        made.__dict__.update(make(fp).__dict__)


array = ti.types.ndarray

Particles = _group(lambda fp: ti.types.argpack(x=array(), v=array(), kind=array(), rho=array(), birth=array(),
                                               decay_at=array()))
Grid = _group(lambda fp: ti.types.argpack(cell_count=array(), cell_start=array(), order=array(),
                                          slot_column=array(), x0=fp, y0=fp, nx=ti.i32, ny=ti.i32))
Neighbours = _group(lambda fp: ti.types.argpack(nbr=array(), count=array()))
Pairs = _group(lambda fp: ti.types.argpack(nbr=array(), nbr_count=array(), rho_sorted=array(), pressure=array(),
                                           x_sorted=array(), v_sorted=array(), acc=array(), stats=array(),
                                           volume=array()))
Fluid = _group(lambda fp: ti.types.struct(m=fp, h=fp, rho0=fp, sound_speed=fp, mu=fp, foam_weight=fp, margin=fp))
Glass = _group(lambda fp: ti.types.struct(hb=fp, slope=fp, height=fp))
Step = _group(lambda fp: ti.types.struct(t=fp, dt=fp, gx=fp, gy=fp, drag_index=ti.i32, drag_x=fp, drag_y=fp))
Bubbles = _group(lambda fp: ti.types.argpack(x=array(), size=array(), spawn=array(), target=array()))
BubbleLife = _group(lambda fp: ti.types.struct(foam_life=fp, rise=fp, growth=fp, r0=fp))
