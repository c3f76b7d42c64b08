"""The 3D view: a camera and a software rasterizer written as Taichi kernels, drawing shaded
triangles, spheres and lines with a depth buffer, a ground plane with shadows and supersampling,
into the same RGB image as the 2D canvas (so the GIF writer and the window take either).

Coordinates: world metres, right-handed, y up. The camera looks from ``eye`` at ``target`` with
the orthonormal basis (right, up, forward); a world point p has view depth z = (p − eye)·forward
and lands at the pixel coordinates (vertical field of view ``fov``, focal length f in pixels)

    px = W/2 + f (p − eye)·right / z,   py = H/2 + f (p − eye)·up / z,   f = (H/2) / tan(fov/2)

with the canvas's conventions: pixel (i, j) covers [i, i + 1) × [j, j + 1), j = 0 the bottom row.

How a frame is drawn (every pass is parallel over items or over samples, and none has a race
whose outcome depends on timing, so a frame is the same image on any number of threads):

1. Visibility. Each draw call rasterizes its items at ``ssaa``² samples per pixel and keeps, per
   sample, the smallest key (depth bits << 32 | item id) by ``atomic_min``: a positive f32's bits
   order as the float does, and a tie in depth goes to the lower id, so the winner never depends
   on the order in which threads arrive.
2. Shadows. Where a ground is drawn, each item's shadow (its planar projection onto the ground
   along the light) marks the samples it covers; marks are all 1, so their order cannot matter.
3. Shading (``finish``). Per sample, the winning item is looked up and shaded once: Lambert plus
   ambient plus a Blinn–Phong highlight, two-sided (the normal turned to face the viewer).
4. Resolve. Each pixel is the mean of its samples: supersampling anti-aliasing.

Spheres are impostors: each sample's camera ray is intersected with the sphere, so depth and
normal are exact and spheres cut through each other and through triangles correctly. Lines are
screen-space strokes with the depth of the segment under them, pulled a little towards the
camera so that a wireframe drawn on its own surface shows.
"""
import math

import numpy as np
import taichi as ti

from .errors import ParamError
from .runtime import ensure_init, np_float

EMPTY = 0x7FFFFFFFFFFFFFFF  # the key of a sample that nothing covers
GROUND_ID = 0               # item id of the ground; draw calls number their items from 1
ID_MASK = 0xFFFFFFFF
LINE_DEPTH_BIAS = 2e-3      # lines are drawn this fraction of their depth nearer than they are
NEAR = 1e-3                 # nearest view depth drawn (m); a triangle with a corner nearer is skipped

_rgb = ti.types.vector(3, ti.f32)  # colours are f32 whatever the precision (as in the canvas)


# --- formulas ------------------------------------------------------------------------------------

@ti.func
def _vec(a: ti.template(), i):
    """Row i of an (N, 3) array as a vector of ``float``."""
    return ti.Vector([ti.cast(a[i, 0], float), ti.cast(a[i, 1], float), ti.cast(a[i, 2], float)])


@ti.func
def _color(colors: ti.template(), i):
    """Item i's RGB colour from colors of shape (n, 3), or (1, 3) for all items."""
    k = i % colors.shape[0]
    return ti.Vector([colors[k, 0], colors[k, 1], colors[k, 2]], dt=ti.f32)


@ti.func
def _depth_key(z, ident):
    """The visibility key of an item at view depth z > 0: (bits of f32 z) << 32 | id. Positive
    floats' bits order as the floats do, so the smallest key is the nearest item, then the lowest id."""
    bits = ti.bit_cast(ti.cast(ti.min(z, 1e30), ti.f32), ti.i32)
    return (ti.cast(bits, ti.i64) << 32) | ti.cast(ident, ti.i64)


@ti.func
def _keep_nearer(keys: ti.template(), x, y, key):
    """keys[x, y] = min(keys[x, y], key), atomically. A key only ever falls, so a sample that
    already holds a smaller one needs no atomic (most samples of a deep scene)."""
    if key < keys[x, y]:
        ti.atomic_min(keys[x, y], key)


@ti.func
def _key_id(key):
    return ti.cast(key & ti.i64(ID_MASK), ti.i32)  # EMPTY gives −1: no item


@ti.func
def _basis(cam: ti.template()):
    """The camera's eye, right, up and forward vectors (rows of ``cam``), read once per kernel."""
    return _vec(cam, 0), _vec(cam, 1), _vec(cam, 2), _vec(cam, 3)


@ti.func
def _ray(right, up, forward, sx, sy, f: float, cx: float, cy: float):
    """The camera ray through sample position (sx, sy): d = forward + ((sx − cx) right + (sy − cy) up)/f.
    d·forward = 1, so eye + z d is the point at view depth z."""
    return forward + ((sx - cx) * right + (sy - cy) * up) / f


@ti.func
def _project(eye, right, up, forward, p, f: float, cx: float, cy: float):
    """(px, py, z) of world point p: z = (p − eye)·forward, px = cx + f (p − eye)·right / z,
    py = cy + f (p − eye)·up / z (z <= 0 behind the camera; px, py are then meaningless)."""
    d = p - eye
    z = d.dot(forward)
    inv = 1.0 / ti.max(z, 1e-30)
    return ti.Vector([cx + f * d.dot(right) * inv, cy + f * d.dot(up) * inv, z])


@ti.func
def _edge(a, b, p):
    """Twice the signed area of (a, b, p): (b − a) × (p − a), positive when p is left of a→b."""
    return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)


@ti.func
def _barycentric(a, b, c, p):
    """Barycentric weights (w_a, w_b, w_c) of p in the screen triangle abc (any orientation)."""
    area = _edge(a, b, c)
    wa, wb = _edge(b, c, p) / area, _edge(c, a, p) / area
    return ti.Vector([wa, wb, 1.0 - wa - wb])


@ti.func
def _perspective_weights(w, za, zb, zc):
    """Screen barycentrics w turned into the weights of the 3D point under the sample:
    wᵢ' = (wᵢ/zᵢ) / Σ wⱼ/zⱼ, and the view depth there, z = 1 / Σ wⱼ/zⱼ."""
    q = ti.Vector([w[0] / za, w[1] / zb, w[2] / zc])
    inv_z = q.sum()
    return q / inv_z, 1.0 / inv_z


@ti.func
def _sphere_hit(d, oc, r):
    """View depth z of the first hit of the ray eye + z d on the sphere of radius r whose centre is
    at oc = centre − eye: the smaller root of |z d − oc|² = r², z = (d·oc − √((d·oc)² − |d|²(|oc|² − r²)))/|d|²;
    negative where the ray misses."""
    dd, b = d.dot(d), d.dot(oc)
    disc = b * b - dd * (oc.dot(oc) - r * r)
    z = -1.0
    if disc >= 0.0:
        z = (b - ti.sqrt(disc)) / dd
    return z


@ti.func
def _power(x, k: int):
    """x^k for an integer k >= 0 by repeated squaring (a few multiplications, not exp and log)."""
    result, base, e = x * 0.0 + 1.0, x, k
    while e > 0:
        if e & 1:
            result *= base
        base *= base
        e >>= 1
    return result


@ti.func
def _shade(albedo, n, to_eye, to_light, ambient: float, diffuse: float, specular: float, shininess: int):
    """c = albedo (k_a + k_d max(n·l, 0)) + k_s max(n·h, 0)^s with h = (l + v)/|l + v|: Lambert,
    ambient and a Blinn–Phong highlight; two-sided (n is turned to face the viewer v first)."""
    if n.dot(to_eye) < 0.0:
        n = -n
    lambert = ti.max(n.dot(to_light), 0.0)
    h = (to_light + to_eye).normalized()
    highlight = 0.0
    if lambert > 0.0:
        highlight = specular * _power(ti.max(n.dot(h), 0.0), shininess)
    return ti.math.clamp(albedo * ti.cast(ambient + diffuse * lambert, ti.f32) + ti.cast(highlight, ti.f32),
                         0.0, 1.0)


@ti.func
def _on_ground(p, to_light, ground: float):
    """Where the shadow of p falls: q = p − ((p_y − g)/l_y) l, the ground y = g met along the light."""
    return p - ((p.y - ground) / to_light.y) * to_light


@ti.func
def _span(lo, hi, first, last):
    """Index range [i0, i1) of the samples whose centres i + 0.5 lie in [lo, hi), clipped to
    [first, last) (floats clipped first, so huge or NaN coordinates stay inside)."""
    i0 = ti.cast(ti.math.clamp(ti.ceil(lo - 0.5), first, last), ti.i32)
    i1 = ti.cast(ti.math.clamp(ti.ceil(hi - 0.5), first, last), ti.i32)
    return ti.math.clamp(i0, first, last), ti.math.clamp(i1, first, last)


# --- kernels: visibility (one launch per draw call, parallel over items) ---------------------------

@ti.kernel
def _clear(keys: ti.types.ndarray(), shadow: ti.types.ndarray()):
    for x in range(keys.shape[0]):
        for y in range(keys.shape[1]):
            keys[x, y] = ti.i64(EMPTY)
            shadow[x, y] = 0


@ti.kernel
def _project_points(points: ti.types.ndarray(), cam: ti.types.ndarray(), out: ti.types.ndarray(),
                    f: float, cx: float, cy: float):
    eye, right, up, forward = _basis(cam)
    for i in range(points.shape[0]):
        s = _project(eye, right, up, forward, _vec(points, i), f, cx, cy)
        for k in ti.static(range(3)):
            out[i, k] = s[k]


@ti.kernel
def _vertex_normals(points: ti.types.ndarray(), tris: ti.types.ndarray(), start: ti.types.ndarray(),
                    incident: ti.types.ndarray(), out: ti.types.ndarray()):
    # Per vertex: the sum of (b − a) × (c − a) over its triangles, in the sorted order of
    # ``incident`` (a gather, so the same sum on any number of threads), normalised.
    for i in range(points.shape[0]):
        n = ti.Vector([0.0, 0.0, 0.0])
        for k in range(start[i], start[i + 1]):
            t = incident[k]
            a = _vec(points, tris[t, 0])
            n += (_vec(points, tris[t, 1]) - a).cross(_vec(points, tris[t, 2]) - a)
        length = n.norm()
        if length == 0.0:
            n, length = ti.Vector([0.0, 1.0, 0.0]), 1.0
        for k in ti.static(range(3)):
            out[i, k] = n[k] / length


@ti.kernel
def _raster_triangles(keys: ti.types.ndarray(), screen: ti.types.ndarray(), tris: ti.types.ndarray(),
                      base: int):
    for t in range(tris.shape[0]):
        ia, ib, ic = tris[t, 0], tris[t, 1], tris[t, 2]
        a, b, c = _vec(screen, ia), _vec(screen, ib), _vec(screen, ic)
        if ti.min(a.z, b.z, c.z) > NEAR and ti.abs(_edge(a, b, c)) > 1e-12:
            x0, x1 = _span(ti.min(a.x, b.x, c.x), ti.max(a.x, b.x, c.x) + 1.0, 0, keys.shape[0])
            y0, y1 = _span(ti.min(a.y, b.y, c.y), ti.max(a.y, b.y, c.y) + 1.0, 0, keys.shape[1])
            for x in range(x0, x1):  # y innermost: samples of a column are adjacent in memory
                for y in range(y0, y1):
                    w = _barycentric(a, b, c, ti.Vector([x + 0.5, y + 0.5, 0.0]))
                    if w.min() >= 0.0:
                        _, z = _perspective_weights(w, a.z, b.z, c.z)
                        _keep_nearer(keys, x, y, _depth_key(z, base + t))


@ti.kernel
def _raster_spheres(keys: ti.types.ndarray(), centers: ti.types.ndarray(), radius: ti.types.ndarray(),
                    cam: ti.types.ndarray(), f: float, cx: float, cy: float, base: int):
    eye, right, up, forward = _basis(cam)
    for s in range(centers.shape[0]):
        oc = _vec(centers, s) - eye
        r = ti.cast(radius[s % radius.shape[0]], float)
        z = oc.dot(forward)
        if z - r > NEAR:
            # The sphere lies in the box lateral ± r, depth z ± r; its corners bound the silhouette.
            lx, ly = oc.dot(right), oc.dot(up)
            lo, hi = ti.Vector([1e30, 1e30]), ti.Vector([-1e30, -1e30])
            for corner in ti.static(range(8)):
                q = ti.Vector([lx + (2 * (corner & 1) - 1) * r, ly + (2 * ((corner >> 1) & 1) - 1) * r])
                zz = z + (2 * ((corner >> 2) & 1) - 1) * r
                p = ti.Vector([cx, cy]) + f * q / zz
                lo, hi = ti.min(lo, p), ti.max(hi, p)
            x0, x1 = _span(lo.x, hi.x + 1.0, 0, keys.shape[0])
            y0, y1 = _span(lo.y, hi.y + 1.0, 0, keys.shape[1])
            for x in range(x0, x1):  # y innermost: samples of a column are adjacent in memory
                for y in range(y0, y1):
                    hit = _sphere_hit(_ray(right, up, forward, x + 0.5, y + 0.5, f, cx, cy), oc, r)
                    if hit > NEAR:
                        _keep_nearer(keys, x, y, _depth_key(hit, base + s))


@ti.func
def _segment_param(a, b, p):
    """t of the point of the screen segment ab nearest to p, and the distance to it."""
    ab = ti.Vector([b.x - a.x, b.y - a.y])
    ap = ti.Vector([p.x - a.x, p.y - a.y])
    t = ti.math.clamp(ap.dot(ab) / ti.max(ab.dot(ab), 1e-12), 0.0, 1.0)
    return t, (ap - t * ab).norm()


@ti.kernel
def _raster_lines(keys: ti.types.ndarray(), screen: ti.types.ndarray(), edges: ti.types.ndarray(),
                  half_width: float, base: int):
    for e in range(edges.shape[0]):
        a, b = _vec(screen, edges[e, 0]), _vec(screen, edges[e, 1])
        if ti.min(a.z, b.z) > NEAR:
            reach = half_width + 0.5
            x0, x1 = _span(ti.min(a.x, b.x) - reach, ti.max(a.x, b.x) + reach, 0, keys.shape[0])
            y0, y1 = _span(ti.min(a.y, b.y) - reach, ti.max(a.y, b.y) + reach, 0, keys.shape[1])
            for x in range(x0, x1):  # y innermost: samples of a column are adjacent in memory
                for y in range(y0, y1):
                    t, dist = _segment_param(a, b, ti.Vector([x + 0.5, y + 0.5]))
                    if dist <= half_width:
                        z = 1.0 / ((1.0 - t) / a.z + t / b.z)  # 1/z is linear on the screen
                        _keep_nearer(keys, x, y, _depth_key(z * (1.0 - LINE_DEPTH_BIAS), base + e))


# --- kernels: shadows on the ground (planar projection along the light) ---------------------------

@ti.kernel
def _shadow_triangles(shadow: ti.types.ndarray(), points: ti.types.ndarray(), tris: ti.types.ndarray(),
                      cam: ti.types.ndarray(), f: float, cx: float, cy: float, to_light: ti.types.ndarray(),
                      ground: float):
    eye, right, up, forward = _basis(cam)
    l = _vec(to_light, 0)
    for t in range(tris.shape[0]):
        a = _project(eye, right, up, forward, _on_ground(_vec(points, tris[t, 0]), l, ground), f, cx, cy)
        b = _project(eye, right, up, forward, _on_ground(_vec(points, tris[t, 1]), l, ground), f, cx, cy)
        c = _project(eye, right, up, forward, _on_ground(_vec(points, tris[t, 2]), l, ground), f, cx, cy)
        if ti.min(a.z, b.z, c.z) > NEAR and ti.abs(_edge(a, b, c)) > 1e-12:
            x0, x1 = _span(ti.min(a.x, b.x, c.x), ti.max(a.x, b.x, c.x) + 1.0, 0, shadow.shape[0])
            y0, y1 = _span(ti.min(a.y, b.y, c.y), ti.max(a.y, b.y, c.y) + 1.0, 0, shadow.shape[1])
            for x in range(x0, x1):  # y innermost: samples of a column are adjacent in memory
                for y in range(y0, y1):
                    if _barycentric(a, b, c, ti.Vector([x + 0.5, y + 0.5, 0.0])).min() >= 0.0:
                        shadow[x, y] = 1


@ti.kernel
def _shadow_spheres(shadow: ti.types.ndarray(), centers: ti.types.ndarray(), radius: ti.types.ndarray(),
                    cam: ti.types.ndarray(), f: float, cx: float, cy: float, to_light: ti.types.ndarray(),
                    ground: float):
    eye, right, up, forward = _basis(cam)
    l = _vec(to_light, 0)
    for s in range(centers.shape[0]):
        c = _vec(centers, s)
        r = ti.cast(radius[s % radius.shape[0]], float)
        q = _on_ground(c, l, ground)
        reach = r / ti.abs(l.y)  # the shadow's ellipse lies in this square around q on the ground
        lo, hi = ti.Vector([1e30, 1e30]), ti.Vector([-1e30, -1e30])
        behind = False
        for corner in ti.static(range(4)):
            p = _project(eye, right, up, forward, q + ti.Vector([(2 * (corner & 1) - 1) * reach, 0.0, (2 * (corner >> 1) - 1) * reach]),
                         f, cx, cy)
            behind = behind or p.z <= NEAR
            lo, hi = ti.min(lo, p.xy), ti.max(hi, p.xy)
        if not behind and c.y - r > ground:
            x0, x1 = _span(lo.x, hi.x + 1.0, 0, shadow.shape[0])
            y0, y1 = _span(lo.y, hi.y + 1.0, 0, shadow.shape[1])
            for x in range(x0, x1):  # y innermost: samples of a column are adjacent in memory
                for y in range(y0, y1):
                    d = _ray(right, up, forward, x + 0.5, y + 0.5, f, cx, cy)
                    if d.y < 0.0:
                        g = eye + ((ground - eye.y) / d.y) * d  # the ground under this sample
                        gc = c - g
                        along = gc.dot(l)
                        if along > 0.0 and (gc - along * l).norm() <= r:
                            shadow[x, y] = 1


# --- kernels: shading and resolve (parallel over samples) ---------------------------------------

@ti.kernel
def _shade_ground(keys: ti.types.ndarray(), shadow: ti.types.ndarray(), samples: ti.types.ndarray(),
                  cam: ti.types.ndarray(), f: float, cx: float, cy: float, to_light: ti.types.ndarray(),
                  ground: float, with_ground: ti.template(), sky: _rgb, ground_color: _rgb, tile: float,
                  ambient: float, diffuse: float, shadow_keep: float):
    eye, right, up, forward = _basis(cam)
    l = _vec(to_light, 0)
    for x in range(keys.shape[0]):
        for y in range(keys.shape[1]):
            color = sky
            if ti.static(with_ground):
                d = _ray(right, up, forward, x + 0.5, y + 0.5, f, cx, cy)
                if d.y < 0.0 and eye.y > ground:
                    z = (ground - eye.y) / d.y
                    key = _depth_key(z, GROUND_ID)
                    if key < keys[x, y]:
                        keys[x, y] = key
                        g = eye + z * d
                        # A faint checkerboard of side ``tile`` shows distance and motion.
                        check = (ti.cast(ti.floor(g.x / tile), ti.i32) + ti.cast(ti.floor(g.z / tile), ti.i32)) & 1
                        light = ambient + diffuse * l.y
                        if shadow[x, y] != 0:
                            light = ambient + shadow_keep * diffuse * l.y
                        color = ground_color * ti.cast(light * (1.0 - 0.06 * check), ti.f32)
            samples[x, y] = color


@ti.kernel
def _shade_triangles(keys: ti.types.ndarray(), samples: ti.types.ndarray(), screen: ti.types.ndarray(),
                     tris: ti.types.ndarray(), normals: ti.types.ndarray(), colors: ti.types.ndarray(),
                     cam: ti.types.ndarray(), f: float, cx: float, cy: float, to_light: ti.types.ndarray(),
                     base: int, ambient: float, diffuse: float, specular: float, shininess: int,
                     flat: ti.template()):
    eye, right, up, forward = _basis(cam)
    # flat: ``normals`` holds the points, and each triangle is shaded with its own face normal.
    l = _vec(to_light, 0)
    for x in range(keys.shape[0]):
        for y in range(keys.shape[1]):
            t = _key_id(keys[x, y]) - base
            if 0 <= t < tris.shape[0]:
                ia, ib, ic = tris[t, 0], tris[t, 1], tris[t, 2]
                a, b, c = _vec(screen, ia), _vec(screen, ib), _vec(screen, ic)
                w = ti.math.clamp(_barycentric(a, b, c, ti.Vector([x + 0.5, y + 0.5, 0.0])), 0.0, 1.0)
                w, _ = _perspective_weights(w, a.z, b.z, c.z)
                n = ti.Vector([0.0, 1.0, 0.0])
                if ti.static(flat):
                    pa = _vec(normals, ia)
                    n = (_vec(normals, ib) - pa).cross(_vec(normals, ic) - pa).normalized()
                else:
                    n = (w[0] * _vec(normals, ia) + w[1] * _vec(normals, ib) + w[2] * _vec(normals, ic)).normalized()
                to_eye = -_ray(right, up, forward, x + 0.5, y + 0.5, f, cx, cy).normalized()
                samples[x, y] = _shade(_color(colors, t), n, to_eye, l, ambient, diffuse, specular, shininess)


@ti.kernel
def _shade_spheres(keys: ti.types.ndarray(), samples: ti.types.ndarray(), centers: ti.types.ndarray(),
                   radius: ti.types.ndarray(), colors: ti.types.ndarray(), cam: ti.types.ndarray(),
                   f: float, cx: float, cy: float, to_light: ti.types.ndarray(), base: int,
                   ambient: float, diffuse: float, specular: float, shininess: int):
    eye, right, up, forward = _basis(cam)
    l = _vec(to_light, 0)
    for x in range(keys.shape[0]):
        for y in range(keys.shape[1]):
            s = _key_id(keys[x, y]) - base
            if 0 <= s < centers.shape[0]:
                oc = _vec(centers, s) - eye
                r = ti.cast(radius[s % radius.shape[0]], float)
                d = _ray(right, up, forward, x + 0.5, y + 0.5, f, cx, cy)
                z = ti.max(_sphere_hit(d, oc, r), 0.0)
                n = (z * d - oc) / r
                samples[x, y] = _shade(_color(colors, s), n, -d.normalized(), l, ambient, diffuse, specular, shininess)


@ti.kernel
def _shade_lines(keys: ti.types.ndarray(), samples: ti.types.ndarray(), colors: ti.types.ndarray(),
                 count: int, base: int):
    for x in range(keys.shape[0]):
        for y in range(keys.shape[1]):
            e = _key_id(keys[x, y]) - base
            if 0 <= e < count:
                samples[x, y] = _color(colors, e)


@ti.kernel
def _resolve(samples: ti.types.ndarray(), image: ti.types.ndarray(), ssaa: int):
    for i in range(image.shape[0]):
        for j in range(image.shape[1]):
            acc = ti.Vector([0.0, 0.0, 0.0], dt=ti.f32)
            for a, b in ti.ndrange(ssaa, ssaa):
                acc += samples[i * ssaa + a, j * ssaa + b]
            image[i, j] = acc / ti.cast(ssaa * ssaa, ti.f32)


@ti.kernel
def _to_rgb8(image: ti.types.ndarray(), out: ti.types.ndarray()):
    # As the canvas's read-back (row 0 at the top), with nested ranges: Taichi's struct-for over an
    # ndarray is several times slower than these loops.
    for i in range(image.shape[0]):
        for j in range(image.shape[1]):
            c = ti.math.clamp(image[i, j], 0.0, 1.0) * 255.0 + 0.5
            for k in ti.static(range(3)):
                out[image.shape[1] - 1 - j, i, k] = ti.cast(c[k], ti.u8)


# --- the camera -----------------------------------------------------------------------------------

class Camera:
    """A perspective camera orbiting ``target``: its eye is at ``distance`` from the target, at
    azimuth ``yaw`` about the y axis (0: on the +z side) and elevation ``pitch`` (radians; within
    ±89°), with a vertical field of view ``fov`` (degrees). y is up.

    eye = target + distance (cos pitch sin yaw, sin pitch, cos pitch cos yaw)
    """

    MAX_PITCH = math.radians(89.0)

    def __init__(self, target=(0.0, 0.0, 0.0), distance=3.0, yaw=0.5, pitch=0.35, fov=40.0):
        self.target = _vector3(target, "target")
        for name, value in (("distance", distance), ("fov", fov)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParamError(f"camera {name}={value!r} is not allowed; give a positive number")
        if not fov < 179.0:
            raise ParamError(f"camera fov={fov!r} is not allowed; give degrees in (0, 179)")
        self.distance, self.fov = float(distance), float(fov)
        self.yaw, self.pitch = float(yaw), float(np.clip(pitch, -self.MAX_PITCH, self.MAX_PITCH))

    @classmethod
    def look_at(cls, eye, target, fov=40.0):
        """The camera at ``eye`` looking at ``target`` (y up; eye not straight above or below)."""
        eye, target = _vector3(eye, "eye"), _vector3(target, "target")
        d = eye - target
        distance = float(np.linalg.norm(d))
        if distance == 0.0:
            raise ParamError("camera: eye and target are the same point; give distinct points")
        return cls(target, distance, math.atan2(d[0], d[2]), math.asin(np.clip(d[1] / distance, -1, 1)), fov)

    @classmethod
    def fit(cls, bounds, yaw=0.5, pitch=0.35, fov=40.0, margin=1.1):
        """The camera that sees the box ``bounds`` = ((xmin, ymin, zmin), (xmax, ymax, zmax)) whole:
        aimed at its centre from the distance at which its bounding sphere fills the view."""
        lo, hi = _vector3(bounds[0], "bounds"), _vector3(bounds[1], "bounds")
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-6)
        return cls(0.5 * (lo + hi), margin * radius / math.sin(math.radians(0.5 * fov)), yaw, pitch, fov)

    def copy(self):
        return Camera(self.target.copy(), self.distance, self.yaw, self.pitch, self.fov)

    @property
    def eye(self):
        cp = math.cos(self.pitch)
        return self.target + self.distance * np.array([cp * math.sin(self.yaw), math.sin(self.pitch),
                                                       cp * math.cos(self.yaw)])

    def basis(self):
        """(right, up, forward), orthonormal and right-handed (right × up = −forward)."""
        forward = self.target - self.eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        return right, np.cross(right, forward), forward

    def orbit(self, dyaw, dpitch):
        """Turn the eye about the target: yaw += dyaw, pitch += dpitch (radians, pitch kept within ±89°)."""
        self.yaw += float(dyaw)
        self.pitch = float(np.clip(self.pitch + dpitch, -self.MAX_PITCH, self.MAX_PITCH))

    def zoom(self, factor):
        """Move the eye towards the target (factor < 1) or away from it (> 1)."""
        if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
            raise ParamError(f"camera zoom factor={factor!r} is not allowed; give a positive number")
        self.distance *= float(factor)

    def focal(self, height):
        """Focal length in pixels for an image ``height`` pixels high: f = (H/2) / tan(fov/2)."""
        return 0.5 * height / math.tan(math.radians(0.5 * self.fov))

    def project(self, points, width, height):
        """Pixel coordinates and view depth of world points (N, 3) in a width × height image:
        (px, py, z) as (N,) arrays (see the module's docstring)."""
        right, up, forward = self.basis()
        d = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.eye
        z = d @ forward
        f = self.focal(height)
        with np.errstate(divide="ignore", invalid="ignore"):
            return 0.5 * width + f * (d @ right) / z, 0.5 * height + f * (d @ up) / z, z

    def ray(self, px, py, width, height):
        """The unit direction of the camera ray through pixel coordinates (px, py)."""
        right, up, forward = self.basis()
        f = self.focal(height)
        d = forward + ((px - 0.5 * width) * right + (py - 0.5 * height) * up) / f
        return d / np.linalg.norm(d)

    def point_at_depth(self, px, py, depth, width, height):
        """The world point under pixel coordinates (px, py) at view depth ``depth`` (on the plane
        through it facing the camera: where the mouse drags a grabbed particle)."""
        right, up, forward = self.basis()
        f = self.focal(height)
        return self.eye + depth * (forward + ((px - 0.5 * width) * right + (py - 0.5 * height) * up) / f)

    def pick(self, points, px, py, width, height, radius_px):
        """Index of the point (N, 3) drawn nearest to pixel (px, py), within ``radius_px`` and in
        front of the camera (the nearest in depth among equally near ones), or None."""
        sx, sy, z = self.project(points, width, height)
        dist = np.hypot(sx - px, sy - py)
        dist[~(z > NEAR)] = np.inf
        if not np.isfinite(dist).any() or dist.min() > radius_px:
            return None
        near = np.flatnonzero(dist <= dist.min() + 0.5)
        return int(near[np.argmin(z[near])])

    def as_array(self):
        """Rows eye, right, up, forward: what the kernels read."""
        return np.array([self.eye, *self.basis()], dtype=np_float())


# --- the view -------------------------------------------------------------------------------------

class View3D:
    """An off-screen RGB image of ``size`` pixels showing the world through ``camera``.

    size: an int (square) or (width, height). ssaa: samples per pixel along each axis (1 to 4).
    ground: the height of the ground plane y = ground, drawn with the items' shadows; None for none.
    light: the direction towards the (distant) light, world coordinates, pointing up.

    Draw with :meth:`triangles`, :meth:`spheres` and :meth:`lines` after :meth:`clear`; the frame
    is shaded by :meth:`finish` (which :meth:`to_numpy` calls). ``view.image`` is the same kind of
    image as ``Canvas.image``: RGB f32 of shape (width, height), j = 0 the bottom row.
    """

    AMBIENT, DIFFUSE, SPECULAR, SHININESS = 0.35, 0.65, 0.25, 32  # the highlight's exponent is an integer
    SHADOW_KEEP = 0.25  # fraction of the direct light that reaches the ground in a shadow

    def __init__(self, size, camera, ssaa=2, ground=0.0, light=(-0.45, 1.0, 0.6),
                 sky=(0.93, 0.95, 0.98), ground_color=(0.80, 0.77, 0.72), tile=0.25):
        from .canvas import _image_size
        ensure_init()
        self.width, self.height = _image_size(size)
        if isinstance(ssaa, bool) or not isinstance(ssaa, int) or not 1 <= ssaa <= 4:
            raise ParamError(f"ssaa={ssaa!r} is not allowed; give an integer from 1 to 4")
        if not isinstance(camera, Camera):
            raise ParamError(f"camera={camera!r} is not allowed; give a sandbox.view3d.Camera")
        light = _vector3(light, "light")
        if not light[1] > 0:
            raise ParamError(f"light={tuple(light)} is not allowed; the light must come from above (y > 0)")
        self.camera, self.ssaa = camera, ssaa
        self.ground = None if ground is None else float(ground)
        self.to_light = (light / np.linalg.norm(light)).reshape(1, 3).astype(np_float())
        self.sky, self.ground_color, self.tile = _rgb(*sky), _rgb(*ground_color), float(tile)
        shape = (self.width * ssaa, self.height * ssaa)
        self.image = ti.ndarray(_rgb, shape=(self.width, self.height))
        self.samples = ti.ndarray(_rgb, shape=shape)
        self.keys = ti.ndarray(ti.i64, shape=shape)
        self.shadow = ti.ndarray(ti.u8, shape=shape)
        self.clear()

    # -- the frame --

    def clear(self):
        """Start a new frame: nothing drawn, the camera as it is now."""
        _clear(self.keys, self.shadow)
        self._batches = []
        self._next_id = GROUND_ID + 1
        self._cam = self.camera.as_array()
        sw, sh = self.keys.shape
        self._f, self._cx, self._cy = self.camera.focal(sh), 0.5 * sw, 0.5 * sh
        self._finished = False

    def _ids(self, count):
        base = self._next_id
        if base + count >= ID_MASK // 2:
            raise ParamError(f"View3D: more than {ID_MASK // 2} items in one frame")
        self._next_id += count
        self._finished = False
        return base

    def triangles(self, points, triangles, color, normals=None):
        """Shaded triangles: points (N, 3) metres, triangles (T, 3) vertex indices, color (3,) or
        (T, 3). normals: (N, 3) per vertex, interpolated across each triangle; None (the default)
        for the area-weighted mean of the normals of the triangles at each vertex (smooth
        shading); "flat" for each triangle's own normal (sharp edges)."""
        points = _points3(points, "points")
        tris = _index_array(triangles, 3, points.shape[0], "triangles")
        if tris.shape[0] == 0:
            return
        flat = isinstance(normals, str) and normals == "flat"
        if flat:
            normals = points  # the shading kernel takes the face normal from the corners
        elif normals is None:
            start, incident = self._incidence(tris, points.shape[0])
            normals = np.empty(points.shape, np_float())
            _vertex_normals(points, tris, start, incident, normals)
        else:
            normals = _points3(normals, "normals")
        if normals.shape != points.shape:
            raise ParamError(f"normals have shape {normals.shape}, points {points.shape}; give one normal per point")
        screen = np.empty(points.shape, np_float())
        _project_points(points, self._cam, screen, self._f, self._cx, self._cy)
        base = self._ids(tris.shape[0])
        _raster_triangles(self.keys, screen, tris, base)
        if self.ground is not None:
            _shadow_triangles(self.shadow, points, tris, self._cam, self._f, self._cx, self._cy,
                              self.to_light, self.ground)
        self._batches.append(("triangles", base, (screen, tris, normals, _colors(color, tris.shape[0])), flat))

    def _incidence(self, tris, n):
        """The triangles at each vertex as CSR (start (n + 1,), triangle ids sorted), kept for the
        last topology drawn: a mesh keeps its triangles from frame to frame."""
        cached = getattr(self, "_incidence_of", None)
        if cached is None or cached[0] != n or not np.array_equal(cached[1], tris):
            flat = tris.reshape(-1)
            order = np.argsort(flat, kind="stable")
            start = np.searchsorted(flat[order], np.arange(n + 1)).astype(np.int32)
            self._incidence_of = (n, tris.copy(), start, (order // 3).astype(np.int32))
        return self._incidence_of[2], self._incidence_of[3]

    def spheres(self, centers, radius, color):
        """Shaded spheres with exact depth: centers (N, 3) metres, radius metres, one or (N,),
        color (3,) or (N, 3)."""
        centers = _points3(centers, "centers")
        n = centers.shape[0]
        if n == 0:
            return
        radius = np.atleast_1d(np.asarray(radius, dtype=np_float()))
        if radius.ndim != 1 or radius.shape[0] not in (1, n) or not (radius > 0).all():
            raise ParamError(f"radius must be one positive value or one per sphere ({n}), not shape {radius.shape}")
        base = self._ids(n)
        _raster_spheres(self.keys, centers, radius, self._cam, self._f, self._cx, self._cy, base)
        if self.ground is not None:
            _shadow_spheres(self.shadow, centers, radius, self._cam, self._f, self._cx, self._cy,
                            self.to_light, self.ground)
        self._batches.append(("spheres", base, (centers, radius, _colors(color, n)), None))

    def lines(self, points, edges, width_px, color):
        """Lines of ``width_px`` pixels between points[edges[k, 0]] and points[edges[k, 1]]
        (points (N, 3) metres, edges (M, 2)), unshaded, in color (3,) or (M, 3)."""
        points = _points3(points, "points")
        edges = _index_array(edges, 2, points.shape[0], "edges")
        if edges.shape[0] == 0:
            return
        if not width_px > 0:
            raise ParamError(f"lines: width_px={width_px!r} must be > 0")
        screen = np.empty(points.shape, np_float())
        _project_points(points, self._cam, screen, self._f, self._cx, self._cy)
        base = self._ids(edges.shape[0])
        _raster_lines(self.keys, screen, edges, 0.5 * width_px * self.ssaa, base)
        self._batches.append(("lines", base, (edges.shape[0], _colors(color, edges.shape[0])), None))

    def finish(self):
        """Shade every sample by the item that won it, and average the samples into ``image``."""
        if self._finished:
            return
        light = (self.to_light, self.AMBIENT, self.DIFFUSE)
        cam = (self._cam, self._f, self._cx, self._cy)
        _shade_ground(self.keys, self.shadow, self.samples, *cam, self.to_light,
                      0.0 if self.ground is None else self.ground, self.ground is not None, self.sky,
                      self.ground_color, self.tile, self.AMBIENT, self.DIFFUSE, self.SHADOW_KEEP)
        material = (self.AMBIENT, self.DIFFUSE, self.SPECULAR, self.SHININESS)
        for kind, base, data, flat in self._batches:
            if kind == "triangles":
                _shade_triangles(self.keys, self.samples, *data, *cam, light[0], base, *material, flat)
            elif kind == "spheres":
                _shade_spheres(self.keys, self.samples, *data, *cam, light[0], base, *material)
            else:
                _shade_lines(self.keys, self.samples, data[1], data[0], base)
        _resolve(self.samples, self.image, self.ssaa)
        self._finished = True

    def to_numpy(self):
        """The finished frame as uint8 RGB of shape (height, width, 3), row 0 at the top (what
        the GIF writer takes, as from ``Canvas.to_numpy``)."""
        self.finish()
        out = np.empty((self.height, self.width, 3), np.uint8)
        _to_rgb8(self.image, out)
        return out

    # -- coordinates --

    def world_to_pixel(self, points):
        """Pixel coordinates (px, py) and view depth z of world points (N, 3) in this image."""
        return self.camera.project(points, self.width, self.height)


# --- argument checks --------------------------------------------------------------------------------

def _vector3(value, name):
    try:
        v = np.asarray(value, dtype=np.float64).reshape(3)
    except (TypeError, ValueError):
        raise ParamError(f"{name}={value!r} is not allowed; give three numbers (x, y, z)") from None
    if not np.isfinite(v).all():
        raise ParamError(f"{name}={value!r} is not allowed; give three finite numbers")
    return v


def _points3(points, name):
    if hasattr(points, "to_numpy"):
        points = points.to_numpy()
    p = np.ascontiguousarray(points, dtype=np_float())
    if p.ndim != 2 or p.shape[1] != 3:
        raise ParamError(f"{name} must have shape (N, 3) (metres, y up), not {p.shape}")
    return p


def _index_array(idx, width, n, name):
    if hasattr(idx, "to_numpy"):
        idx = idx.to_numpy()
    a = np.ascontiguousarray(idx, dtype=np.int32)
    if a.ndim != 2 or a.shape[1] != width:
        raise ParamError(f"{name} must have shape (M, {width}) of point indices, not {a.shape}")
    if a.size and (a.min() < 0 or a.max() >= n):
        raise ParamError(f"{name} index out of range: indices must be in [0, {n}) for {n} points")
    return a


def _colors(color, n):
    c = np.ascontiguousarray(color, dtype=np.float32)
    if c.shape == (3,):
        c = c.reshape(1, 3)
    if c.ndim != 2 or c.shape[1] != 3 or c.shape[0] not in (1, n):
        raise ParamError(f"color must be RGB (3,) or one per item ({n}, 3), not shape {c.shape}")
    return c
