"""The window of a 3D lesson: the scene's :class:`sandbox.view3d.View3D` in the same ``ti.GUI``
window, with the sliders, keys and overlay of the 2D lessons, and the mouse moving the view:

    left button on a particle   grab it and drag it in the view plane (the plane through it
                                facing the camera), let it go
    left button elsewhere       drag to orbit the camera about its target
    wheel, + / -                zoom in and out

The window's camera starts as the scene's ``camera``; r resets the scene, not the view.
"""
import math

import numpy as np
import taichi as ti

from .view3d import View3D
from .window import Window

ORBIT_PER_WIDTH = math.pi   # radians of orbit for a drag across the whole window
ZOOM_STEP = 0.9             # distance factor per wheel notch or + key
PICK_RADIUS_PX = 12         # how near the cursor must be to a particle's image to grab it
ASPECT = 0.75               # height / width of the window


def view_for(scene, size, ssaa=2):
    """A View3D of ``size`` pixels wide showing ``scene`` through a copy of its camera."""
    size = (size, max(1, round(size * ASPECT))) if isinstance(size, int) else size
    return View3D(size, scene.camera.copy(), ssaa=ssaa, ground=scene.ground_y)


class Window3D(Window):
    """The window's loop and overlay (``Window``) with a 3D view that the mouse orbits and zooms."""

    def __init__(self, scene, gui, canvas):
        super().__init__(scene, gui, canvas)
        self.orbiting = None   # the cursor position where an orbit drag last was
        self.drag_depth = 0.0  # view depth of the grabbed particle

    def draw_scene(self):
        self.canvas.clear()
        self.scene.draw3d(self.canvas)
        self.canvas.finish()

    def pixel(self, pos):
        """View pixel coordinates of a cursor position (the window also holds the slider panel)."""
        return self.cursor_pixel(pos)

    def world(self, pos):
        """The point under the cursor on the plane facing the camera through the grabbed particle."""
        return self.canvas.camera.point_at_depth(*self.pixel(pos), self.drag_depth,
                                                 self.canvas.width, self.canvas.height)

    def view_event(self, e):
        camera = self.canvas.camera
        if e.type == ti.GUI.PRESS and e.key == ti.GUI.LMB and not self.in_panel(e.pos):
            x = np.asarray(self.scene.positions(), dtype=np.float64)
            i = camera.pick(x, *self.pixel(e.pos), self.canvas.width, self.canvas.height, PICK_RADIUS_PX) \
                if len(x) else None
            if i is not None:
                self.drag_depth = float(camera.project(x[i:i + 1], self.canvas.width, self.canvas.height)[2][0])
                self.dragging = self.scene.grab(x[i]) is not None
                self.release_pending = False
            else:
                self.orbiting = e.pos
            return True
        if e.key == ti.GUI.WHEEL:
            camera.zoom(ZOOM_STEP if e.delta[1] > 0 else 1.0 / ZOOM_STEP)
            return True
        if e.type == ti.GUI.PRESS and e.key in ("+", "=", "-"):
            camera.zoom(1.0 / ZOOM_STEP if e.key == "-" else ZOOM_STEP)
            return True
        if self.orbiting is not None and e.type == ti.GUI.MOTION:
            du, dv = e.pos[0] - self.orbiting[0], e.pos[1] - self.orbiting[1]
            aspect = self.canvas.height / self.canvas.width
            camera.orbit(-ORBIT_PER_WIDTH * du, -ORBIT_PER_WIDTH * aspect * dv)
            self.orbiting = e.pos
            return True
        if self.orbiting is not None and e.type == ti.GUI.RELEASE and e.key == ti.GUI.LMB:
            self.orbiting = None
            return True
        return False
