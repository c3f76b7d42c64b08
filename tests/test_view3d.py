"""The 3D view: points land where the pinhole camera says, the nearer item hides the farther,
shading follows its formula, a sphere's silhouette has its exact perspective radius, a tiny scene is
pixel for pixel what NumPy computes, and a frame is the same image on any number of threads."""
import hashlib
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import sandbox
from sandbox import ParamError
from sandbox.view3d import Camera, View3D

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SKY = (0.93, 0.95, 0.98)


def square(z, half, color_order=(0, 1, 2, 3)):
    """Two triangles of the square |x|, |y| <= half in the plane z."""
    p = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]], float)
    return p, np.array([[0, 1, 2], [0, 2, 3]])


def front_camera(distance=5.0, fov=90.0):
    return Camera.look_at((0.0, 0.0, distance), (0.0, 0.0, 0.0), fov=fov)


def test_projection_of_known_points():
    cam = front_camera()  # f = (H/2) / tan 45° = H/2
    px, py, z = cam.project([[1.0, 0.0, 0.0], [0.0, 1.0, -5.0], [-2.0, -1.0, 3.0]], 200, 100)
    assert np.allclose(px, [100 + 50 * 1 / 5, 100, 100 - 50 * 2 / 2])
    assert np.allclose(py, [50, 50 + 50 * 1 / 10, 50 - 50 * 1 / 2])
    assert np.allclose(z, [5, 10, 2])
    # Orbit keeps the target at the image centre and the eye at its distance.
    cam.orbit(0.7, 0.3)
    cx, cy, cz = cam.project([[0.0, 0.0, 0.0]], 200, 100)
    assert np.allclose([cx[0], cy[0], cz[0]], [100, 50, 5])
    assert np.isclose(np.linalg.norm(cam.eye), 5.0)
    # The rasterizer agrees: a small sphere's pixels are centred where the camera projects it.
    view = View3D((64, 48), front_camera(), ssaa=4, ground=None)
    view.clear()
    centre = np.array([[0.8, -0.5, 1.0]])
    view.spheres(centre, 0.2, (0.0, 0.0, 0.0))
    img = view.to_numpy().astype(float)
    dark = np.clip(1.0 - img[..., 2] / round(SKY[2] * 255), 0.0, 1.0)  # coverage of the black sphere
    j, i = np.mgrid[0:48, 0:64]
    ex, ey, _ = view.world_to_pixel(centre)
    assert abs((dark * (i + 0.5)).sum() / dark.sum() - ex[0]) < 0.15
    assert abs((dark * (48 - j - 0.5)).sum() / dark.sum() - ey[0]) < 0.15


@pytest.mark.parametrize("near_first", [True, False])
def test_near_triangle_hides_far_one(near_first):
    view = View3D(32, front_camera(), ssaa=1, ground=None)
    view.clear()
    near, far = square(1.0, 0.5), square(-1.0, 10.0)
    calls = [(near, (1.0, 0.0, 0.0)), (far, (0.0, 0.0, 1.0))]
    for (points, tris), color in (calls if near_first else calls[::-1]):
        view.triangles(points, tris, color, normals=np.tile([0.0, 0.0, 1.0], (4, 1)))
    img = view.to_numpy()
    centre, corner = img[16, 16], img[2, 2]
    # (A highlight adds the same to every channel; the hue tells the squares apart.)
    assert centre[0] > centre[2] + 100 and centre[1] == centre[2]    # the near red square
    assert corner[2] > corner[0] + 100 and corner[0] == corner[1]    # the far blue one around it


def test_sphere_cuts_through_a_triangle():
    """Impostor depth is exact: a sphere (radius r, centre at the origin) pierced by the plane
    z = h shows only its cap in front of it, a disc of radius f sqrt(r² − h²) / (d − h) pixels."""
    r, h, d = 0.4, 0.3, 5.0
    cam = Camera.look_at((0.0, 0.0, d), (0.0, 0.0, 0.0), fov=30.0)
    view = View3D(64, cam, ssaa=1, ground=None)
    view.clear()
    points, tris = square(h, 2.0)
    view.triangles(points, tris, (0.0, 0.0, 1.0))
    view.spheres([[0.0, 0.0, 0.0]], r, (1.0, 0.0, 0.0))
    img = view.to_numpy().astype(int)
    red = img[..., 0] > img[..., 2] + 50
    cap = cam.focal(64) * math.sqrt(r * r - h * h) / (d - h)
    assert abs(math.sqrt(red.sum() / math.pi) - cap) < 0.06 * cap
    assert img[5, 5, 2] > img[5, 5, 0] + 100      # the plane around it


def test_plane_facing_the_light_is_fully_lit():
    """n = l = v at the image centre: c = albedo (k_a + k_d) + k_s."""
    light = np.array([0.0, 1.0, 1.0]) / math.sqrt(2)
    cam = Camera.look_at(3.0 * light, (0.0, 0.0, 0.0), fov=30.0)
    view = View3D(33, cam, ssaa=1, ground=None, light=light)
    view.clear()
    right, up, _ = cam.basis()
    corners = np.array([-right - up, right - up, right + up, -right + up]) * 2.0
    view.triangles(corners, [[0, 1, 2], [0, 2, 3]], (0.5, 0.25, 0.1))
    img = view.to_numpy()
    k = View3D
    expect = np.clip(np.array([0.5, 0.25, 0.1]) * (k.AMBIENT + k.DIFFUSE) + k.SPECULAR, 0, 1)
    assert np.abs(img[16, 16] - np.floor(expect * 255 + 0.5)).max() <= 1
    # Tilted away from the light by θ, the diffuse part falls as cos θ (no highlight in view).
    tilt = math.radians(60)
    n = light * math.cos(tilt) + np.array([1.0, 0.0, 0.0]) * math.sin(tilt)
    view.clear()
    view.triangles(corners, [[0, 1, 2], [0, 2, 3]], (0.5, 0.25, 0.1), normals=np.tile(n, (4, 1)))
    img = view.to_numpy()
    half_h = (light + light) / 2
    spec = k.SPECULAR * max(n @ (half_h / np.linalg.norm(half_h)), 0) ** k.SHININESS
    expect = np.array([0.5, 0.25, 0.1]) * (k.AMBIENT + k.DIFFUSE * math.cos(tilt)) + spec
    assert np.abs(img[16, 16] - np.floor(expect * 255 + 0.5)).max() <= 1


def test_sphere_silhouette_radius():
    """A sphere of radius r at distance d fills a disc of radius f r / sqrt(d² − r²) pixels."""
    r, d, size = 1.0, 2.5, 96
    cam = front_camera(distance=d, fov=60.0)
    view = View3D(size, cam, ssaa=4, ground=None)
    view.SPECULAR = 0.0  # a black sphere, no highlight: coverage is 1 − blue / sky's blue
    view.clear()
    view.spheres([[0.0, 0.0, 0.0]], r, (0.0, 0.0, 0.0))
    img = view.to_numpy().astype(float)
    coverage = 1.0 - img[..., 2] / round(SKY[2] * 255)   # sky blue channel 250 → 0 for black
    measured = math.sqrt(coverage.sum() / math.pi)
    expected = cam.focal(size) * r / math.sqrt(d * d - r * r)
    assert abs(measured - expected) < 0.01 * expected
    assert abs(measured - cam.focal(size) * r / d) > 0.05 * expected  # not the naive f r / d


def numpy_flat_triangle(view, cam, points, color):
    """The image of one flat triangle with ssaa = 1 and no ground, computed in NumPy from the
    module's equations: pixel centres inside the projected triangle take the shaded colour."""
    w, h = view.width, view.height
    px, py, _ = cam.project(points, w, h)
    j, i = np.mgrid[h - 1:-1:-1, 0:w]
    sx, sy = i + 0.5, j + 0.5
    a, b, c = np.stack([px, py], axis=1)

    def edge(p, q):
        return (q[0] - p[0]) * (sy - p[1]) - (q[1] - p[1]) * (sx - p[0])

    area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    wa, wb = edge(b, c) / area, edge(c, a) / area
    inside = (wa >= 0) & (wb >= 0) & (1 - wa - wb >= 0)
    normal = np.cross(points[1] - points[0], points[2] - points[0])
    normal /= np.linalg.norm(normal)
    right, up, forward = cam.basis()
    f = cam.focal(h)
    rays = forward + ((sx - w / 2)[..., None] * right + (sy - h / 2)[..., None] * up) / f
    to_eye = -rays / np.linalg.norm(rays, axis=-1, keepdims=True)
    n = np.where((to_eye @ normal)[..., None] < 0, -normal, normal)
    light = view.to_light[0].astype(float)
    lambert = np.maximum(n @ light, 0)
    half = (light + to_eye) / np.linalg.norm(light + to_eye, axis=-1, keepdims=True)
    spec = np.where(lambert > 0, View3D.SPECULAR * np.maximum((n * half).sum(-1), 0) ** View3D.SHININESS, 0)
    shaded = np.clip(np.asarray(color) * (View3D.AMBIENT + View3D.DIFFUSE * lambert)[..., None]
                     + spec[..., None], 0, 1)
    rgb = np.where(inside[..., None], shaded, np.asarray(SKY))
    return np.floor(rgb * 255 + 0.5).astype(np.uint8), inside


def test_tiny_scene_matches_numpy():
    cam = Camera.look_at((1.0, 2.0, 4.0), (0.1, 0.2, 0.0), fov=28.0)
    view = View3D((24, 17), cam, ssaa=1, ground=None)
    points = np.array([[-1.13, -0.71, 0.23], [1.21, -0.37, -0.41], [0.07, 1.29, 0.19]])
    view.clear()
    view.triangles(points, [[0, 1, 2]], (0.8, 0.3, 0.2), normals="flat")
    got = view.to_numpy()
    expected, inside = numpy_flat_triangle(view, cam, points, (0.8, 0.3, 0.2))
    assert 40 < inside.sum() < inside.size - 40
    assert np.abs(got.astype(int) - expected).max() <= 1
    assert np.array_equal(np.any(got != np.floor(np.array(SKY) * 255 + 0.5).astype(np.uint8), axis=2), inside)


def busy_scene_digest():
    """SHA-256 of a frame full of ties and overlaps: coincident triangles of different colours,
    intersecting spheres, lines on the surfaces and their shadows on the ground."""
    rng = np.random.default_rng(3)
    view = View3D(96, Camera(target=(0.0, 0.5, 0.0), distance=4.0), ssaa=2, ground=0.0)
    view.clear()
    points = rng.uniform(-1.0, 1.0, (300, 3)) + [0.0, 1.2, 0.0]
    tris = rng.integers(0, 300, (400, 3))
    view.triangles(points, tris, rng.random((400, 3)))
    view.triangles(points, tris[::-1], rng.random((400, 3)))  # the same triangles again: exact ties
    view.spheres(rng.uniform(-1.0, 1.0, (200, 3)) + [0.0, 1.2, 0.0], 0.12, rng.random((200, 3)))
    view.lines(points, tris[:, :2], 1.5, (0.1, 0.1, 0.1))
    return hashlib.sha256(view.to_numpy().tobytes()).hexdigest()


@pytest.mark.cpu_only
def test_same_image_on_one_thread_and_on_all():
    script = ("import sys; sys.path.insert(0, 'tests'); import sandbox; "
              "sandbox.init(precision='f64', threads=1); import test_view3d; "
              "print('digest', test_view3d.busy_scene_digest())")
    # The one-thread process starts first and runs while this one draws the same frame.
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=REPO)
    here = [busy_scene_digest(), busy_scene_digest()]
    out, err = child.communicate(timeout=300)
    assert child.returncode == 0, err
    one_thread = [line.split()[1] for line in out.splitlines() if line.startswith("digest ")][0]
    assert here == [one_thread, one_thread]


def test_bad_input_is_refused_in_one_line():
    view = View3D(16, front_camera(), ssaa=1)
    with pytest.raises(ParamError, match=r"points must have shape \(N, 3\)"):
        view.triangles(np.zeros((3, 2)), [[0, 1, 2]], (1, 0, 0))
    with pytest.raises(ParamError, match=r"triangles index out of range"):
        view.triangles(np.zeros((3, 3)), [[0, 1, 3]], (1, 0, 0))
    with pytest.raises(ParamError, match="ssaa"):
        View3D(16, front_camera(), ssaa=8)
    with pytest.raises(ParamError, match="light"):
        View3D(16, front_camera(), light=(0, -1, 0))
