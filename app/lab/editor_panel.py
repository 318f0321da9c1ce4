"""The dashboard's "Edit world" panel: draw a world in the scene with :class:`worlds.edit.WorldEditor`.

The panel only drives the editor: every edit is a ``WorldEditor`` method, so the checks are
those of world files and a refused edit (``WorldError``) leaves the world unchanged and becomes
a notification that quotes the error. While editing:

* the lab is paused (``core.pause()``) and its world, trail, marks and robot are hidden; the
  scene shows the editor's world under ``/edit`` (re-drawn when ``editor.revision`` moves), the
  selection (orange outline), the polygon draft (vertices and edges), the first corner of a
  rectangle, and the start pose (a disc and an arrow);
* scene clicks (``server.scene.on_click``) become tool actions at the clicked point on z = 0;
  a shift-drag (``on_rect_select(modifier="shift")``) draws a rectangle (its screen corners are
  turned back into rays with the client's camera); in the Select tool, solids, targets and the
  start are draggable (``handle.on_drag``): the node follows the pointer and the move is one
  ``editor.move`` (or ``set_start``) at release; nudge buttons move the selection by a step.

Leaving edit mode ("Use this world") adds the edited world to the lab's catalogue (kept in the
lab folder, written atomically) and switches the lab to it through the core's command queue
(``core.add_world`` + ``core.set_world``), then resumes the run. Callbacks never touch the
simulation: they only call core commands.

For tests, :meth:`EditorPanel.click_at`, :meth:`box_select` and :meth:`drag` are the same
entry points the viser callbacks use, taking world coordinates; :func:`world_to_screen` and
:func:`screen_ray` are the camera mapping (OpenCV convention, as viser's camera handle).
"""

from __future__ import annotations

import asyncio
import math
import threading
from pathlib import Path
from typing import Any

import numpy as np
import viser

from app.lab.dashboard import BLUE, YELLOW, _polygon_mesh, _segments, _yaw, add_arena, set_options
from app.lab.store import safe_name
from worlds import BUILTIN_NAMES, MAX_FILE_BYTES, World, WorldError, dumps_world, loads_world
from worlds.edit import PolygonDraft, WorldEditor, rename

TOOLS = ("Select", "Rectangle", "Polygon", "Target", "Start")
HINTS = {
    "Select": "Click a shape or the start to select it; drag it to move it (or use Nudge). "
              "Delete removes the selection.",
    "Rectangle": "Click two opposite corners, or hold Shift and drag a box.",
    "Polygon": "Click the vertices; click the first vertex again or press Finish polygon.",
    "Target": "Click where a target goes (radius from Target radius).",
    "Start": "Click where the robot starts (heading from Start heading).",
}
IDLE = ("Draw obstacles, targets and the start in the scene, then use the world in the lab. "
        "The lab pauses while you edit.")
NUDGES = {"←": (-1, 0), "↓": (0, -1), "↑": (0, 1), "→": (1, 0)}
SELECT = (255, 140, 0)
DRAFT = (200, 40, 160)
START = (90, 90, 90)
ARROW = (230, 60, 40)
CLICK_TOLERANCE = 6.0       # d.u.: a click this close to an edge or a disc selects it


# ------------------------------------------------------------------------------------ camera maths
def ground_point(origin, direction) -> tuple[float, float] | None:
    """Where a ray meets z = 0 (None if it runs parallel or points away)."""
    o = np.asarray(origin, dtype=float)
    d = np.asarray(direction, dtype=float)
    if abs(d[2]) < 1e-12:
        return None
    s = -o[2] / d[2]
    if s < 0:
        return None
    p = o + s * d
    return float(p[0]), float(p[1])


def _rotation(wxyz) -> np.ndarray:
    w, x, y, z = (float(v) for v in wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def screen_ray(position, wxyz, fov: float, aspect: float, u: float, v: float):
    """The world ray through normalized screen point (u, v) (OpenCV: (0, 0) top left, (1, 1) bottom right)."""
    t = math.tan(fov / 2.0)
    cam = np.array([(2 * u - 1) * t * aspect, (2 * v - 1) * t, 1.0])
    d = _rotation(wxyz) @ cam
    return np.asarray(position, dtype=float), d / np.linalg.norm(d)


def world_to_screen(position, wxyz, fov: float, aspect: float, x: float, y: float, z: float = 0.0):
    """Normalized screen point (u, v) of a world point (the inverse of :func:`screen_ray`)."""
    p = _rotation(wxyz).T @ (np.array([x, y, z], dtype=float) - np.asarray(position, dtype=float))
    t = math.tan(fov / 2.0)
    return float((p[0] / p[2] / (t * aspect) + 1) / 2), float((p[1] / p[2] / t + 1) / 2)


def _ring_segments(ring, z: float) -> np.ndarray:
    pts = np.asarray(ring, dtype=float).reshape(-1, 2)
    if len(pts) and (pts[0] != pts[-1]).any():
        pts = np.vstack([pts, pts[:1]])
    return _segments(pts, z)


def _circle(x: float, y: float, r: float, n: int = 48) -> np.ndarray:
    a = np.linspace(0, 2 * math.pi, n + 1)
    return np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


# ------------------------------------------------------------------------------------ the panel
class EditorPanel:
    """The "Edit world" folder of a :class:`app.lab.dashboard.Dashboard` and its scene interaction."""

    def __init__(self, dash, folder) -> None:
        self.dash = dash
        self.core = dash.core
        self.server: viser.ViserServer = dash.server
        self._lock = threading.RLock()
        self.active = False
        self.editor: WorldEditor | None = None
        self.tool = "Select"
        self.selection: int | str | None = None     # an entity index, "start", or None
        self.draft = PolygonDraft()
        self.corner: tuple[float, float] | None = None   # first corner of a two-click rectangle
        self.notices: list[tuple[str, str, bool]] = []   # (title, body, error), newest last
        self._origin_key: str | None = None
        self._drag: dict[str, tuple[float, float]] = {}
        self._world_nodes: list[Any] = []
        self._overlay_nodes: list[Any] = []
        self._drawn_world: tuple | None = None
        self._drawn_overlay: tuple | None = None
        self._upload = None
        self._upload_order: float | None = None
        self._build_gui(folder)
        self._show_controls(False)

    # ================================================================ GUI
    def _build_gui(self, folder) -> None:
        gui = self.server.gui
        with folder:
            self._md = gui.add_markdown(IDLE)
            self._enter = gui.add_button("Edit world", icon=viser.Icon.PENCIL)
            self._enter.on_click(self._cb(self._do_enter))
            self._tool = gui.add_button_group("Tool", TOOLS)
            self._tool.on_click(self._cb(lambda e: self.set_tool(self._tool.value)))
            self._hint = gui.add_markdown(HINTS["Select"])
            self._radius = gui.add_number("Target radius", initial_value=20.0, min=1.0, max=500.0, step=1.0)
            self._heading = gui.add_number("Start heading (°)", initial_value=0.0, min=-360.0, max=360.0, step=5.0)
            self._heading.on_update(self._cb(self._do_heading))
            self._grid = gui.add_number("Snap to grid (d.u.)", initial_value=5.0, min=0.0, max=100.0, step=1.0)
            self._finish = gui.add_button("Finish polygon", icon=viser.Icon.POLYGON)
            self._finish.on_click(self._cb(self._do_finish))
            self._undo_vertex = gui.add_button("Undo vertex")
            self._undo_vertex.on_click(self._cb(lambda e: self._locked(self.draft.undo_vertex)))
            self._delete = gui.add_button("Delete selected", icon=viser.Icon.TRASH)
            self._delete.on_click(self._cb(self._do_delete))
            self._step = gui.add_number("Nudge step (d.u.)", initial_value=10.0, min=0.1, max=1000.0, step=1.0)
            self._nudge = gui.add_button_group("Nudge", tuple(NUDGES))
            self._nudge.on_click(self._cb(lambda e: self.nudge(*NUDGES[self._nudge.value], client=e.client)))
            self._undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP)
            self._undo.on_click(self._cb(lambda e: self._edit(e, lambda ed: ed.undo())))
            self._redo = gui.add_button("Redo", icon=viser.Icon.ARROW_FORWARD_UP)
            self._redo.on_click(self._cb(lambda e: self._edit(e, lambda ed: ed.redo())))
            self._name = gui.add_text("World name", initial_value="untitled")
            self._name.on_update(self._cb(self._do_rename))
            self._width = gui.add_number("Width", initial_value=1000.0, min=41.0, max=100000.0, step=10.0)
            self._height = gui.add_number("Height", initial_value=600.0, min=41.0, max=100000.0, step=10.0)
            self._new = gui.add_button("New empty world", icon=viser.Icon.FILE)
            self._new.on_click(self._cb(self._do_new))
            self._resize = gui.add_button("Resize bounds", icon=viser.Icon.ARROWS_MAXIMIZE)
            self._resize.on_click(self._cb(self._do_resize))
            self._save = gui.add_button("Save world", icon=viser.Icon.DEVICE_FLOPPY)
            self._save.on_click(self._cb(self._do_save))
            self._open_pick = gui.add_dropdown("Open from list", list(self.core.worlds))
            self._open = gui.add_button("Open", icon=viser.Icon.FOLDER_OPEN)
            self._open.on_click(self._cb(self._do_open))
            self._folder = folder
            self._upload = self._make_upload(inside=True)
            self._leave = gui.add_button("Use this world", icon=viser.Icon.PLAYER_PLAY)
            self._leave.on_click(self._cb(self._do_leave))
            self._discard = gui.add_button("Leave without using it")
            self._discard.on_click(self._cb(self._do_discard))
        self._edit_controls = [self._tool, self._hint, self._radius, self._heading, self._grid, self._finish,
                               self._undo_vertex, self._delete, self._step, self._nudge, self._undo, self._redo,
                               self._name, self._width, self._height, self._new, self._resize, self._save,
                               self._open_pick, self._open, self._leave, self._discard]

    def _make_upload(self, order: float | None = None, *, inside: bool = False):
        def make():
            return self.server.gui.add_upload_button("Open world file (.json)", icon=viser.Icon.UPLOAD,
                                                     mime_type="application/json", order=order)
        if inside:
            upload = make()
        else:
            with self._folder:
                upload = make()
        upload.on_upload(self._cb(self._do_upload))
        return upload

    def _show_controls(self, editing: bool) -> None:
        for h in self._edit_controls:
            h.visible = editing
        self._enter.visible = not editing
        # viser 1.1.1's browser client ignores `visible` on upload buttons: the button exists
        # only while editing (made again, at its place in the folder, for each session)
        if self._upload is not None:
            self._upload_order = self._upload.order
            self._upload.remove()
            self._upload = None
        if editing:
            self._upload = self._make_upload(self._upload_order)
        else:
            self._md.content = IDLE

    def _cb(self, fn):
        """A GUI callback: a refusal becomes a notification (never raised into viser's pool)."""
        def run(event) -> None:
            try:
                fn(event)
            except Exception as exc:
                self._say(getattr(event, "client", None), "Refused", _one_line(exc), error=True)
            self.refresh()
        return run

    def _locked(self, fn):
        with self._lock:
            return fn()

    def _say(self, client, title: str, body: str, *, error: bool = False) -> None:
        self.notices.append((title, body, error))
        del self.notices[:-50]
        self.dash._tell(client, title, body, error=error)

    def _need(self) -> WorldEditor:
        if not self.active or self.editor is None:
            raise ValueError("press Edit world first")
        return self.editor

    def _edit(self, event, fn) -> bool:
        """Run one editor operation; a WorldError is refused with its message. True if it was applied."""
        with self._lock:
            ed = self._need()
            try:
                fn(ed)
            except WorldError as exc:
                self._say(getattr(event, "client", None), "Refused", _one_line(exc), error=True)
                return False
            if isinstance(self.selection, int) and self.selection >= len(ed.world.entities):
                self.selection = None
            self._sync_fields()
            return True

    def _snap(self, v: float) -> float:
        g = float(self._grid.value or 0.0)
        return float(round(v / g) * g) if g > 0 else round(float(v), 2)

    def _sync_fields(self) -> None:
        w = self.editor.world
        x0, y0, x1, y1 = w.bounds
        if self._width.value != x1 - x0:
            self._width.value = x1 - x0
        if self._height.value != y1 - y0:
            self._height.value = y1 - y0
        if self._name.value != w.name:
            self._name.value = w.name
        if self._heading.value != w.start_pose[2]:
            self._heading.value = w.start_pose[2]

    # ================================================================ mode
    def enter(self, client=None) -> None:
        """Start editing the lab's current world (the run pauses)."""
        with self._lock:
            if self.active:
                return
            world = self.core.snapshot().world
            self._origin_key = self.dash._world_key(world)
            if world.name in BUILTIN_NAMES:
                world = rename(world, f"{world.name}-edited")
            self.editor = WorldEditor(world)
            self.core.pause().result(10)
            self.active = True
            self.tool, self.selection, self.corner = "Select", None, None
            self.draft.clear()
            self._tool.value = "Select"
            self._hint.content = HINTS["Select"]
            self._sync_fields()
            self._show_controls(True)
            self.dash.set_lab_visible(False)
            self.server.scene.on_click()(self._on_scene_click)
            self.server.scene.on_rect_select(modifier="shift")(self._on_rect_select)
            self.refresh()
            self.dash._frame_camera()

    def leave(self, client=None, *, use: bool = True) -> str | None:
        """Stop editing. With ``use``, the edited world becomes the lab's world (kept in the lab
        folder); the run resumes. Returns the world's catalogue key (None when discarded)."""
        with self._lock:
            ed = self._need()
            key = None
            if use:
                if ed.revision == 0 and self._origin_key in self.core.worlds:
                    key = self._origin_key             # nothing was changed: the lab goes on as it was
                else:
                    key = self.core.add_world(ed.world)        # raises if the robot does not fit
                    self.core.set_world(key).result(10)
            self.active = False
            self.server.scene.remove_click_callback(self._on_scene_click)
            self.server.scene.remove_rect_select_callback(self._on_rect_select)
            self._clear_nodes()
            self._show_controls(False)
            self.dash.set_lab_visible(True)
            self.dash._refresh_catalogue(force=True)
            if key is not None:
                self.dash._world_pick.value = key
            self.core.play()
            self.dash._frame_camera()
            return key

    def _do_enter(self, event) -> None:
        self.enter(event.client)

    def _do_leave(self, event) -> None:
        key = self.leave(event.client, use=True)
        self._say(event.client, "Editing done", f"the lab now runs in {key}")

    def _do_discard(self, event) -> None:
        self.leave(event.client, use=False)

    # ================================================================ tools
    def set_tool(self, tool: str) -> None:
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r} (have: {', '.join(TOOLS)})")
        with self._lock:
            self.tool = tool
            self.corner = None
            if tool != "Polygon":
                self.draft.clear()
            if self._tool.value != tool:
                self._tool.value = tool
            self._hint.content = HINTS[tool]
        self.refresh()

    def click_at(self, x: float, y: float, client=None) -> None:
        """A click on the arena at world (x, y): what it does depends on the tool."""
        with self._lock:
            ed = self._need()
            sx, sy = self._snap(x), self._snap(y)
            tool = self.tool
            if tool == "Select":
                if ed.start_at(x, y, tolerance=self.core.params.radius):
                    self.selection = "start"
                else:
                    self.selection = ed.entity_at(x, y, tolerance=CLICK_TOLERANCE)
            elif tool == "Rectangle":
                if self.corner is None:
                    self.corner = (sx, sy)
                else:
                    a, self.corner = self.corner, None
                    if self._edit(client_event(client), lambda e: e.add_rectangle(a, (sx, sy))):
                        self.selection = len(ed.world.entities) - 1
            elif tool == "Polygon":
                try:
                    closed = self.draft.add_vertex(sx, sy)
                except WorldError as exc:
                    self._say(client, "Refused", _one_line(exc), error=True)
                    closed = False
                if closed:
                    self._finish_polygon(client)
            elif tool == "Target":
                r = float(self._radius.value)
                if self._edit(client_event(client), lambda e: e.add_target(sx, sy, r)):
                    self.selection = len(ed.world.entities) - 1
            elif tool == "Start":
                h = float(self._heading.value)
                if self._edit(client_event(client), lambda e: e.set_start(sx, sy, h)):
                    self.selection = "start"
        self.refresh()

    def box_select(self, p0, p1, client=None) -> None:
        """A shift-drag from world point p0 to p1: a rectangle (in any tool but Select, which it switches)."""
        with self._lock:
            self._need()
            if self.tool != "Rectangle":
                self.set_tool("Rectangle")
            self.corner = None
            a = (self._snap(p0[0]), self._snap(p0[1]))
            b = (self._snap(p1[0]), self._snap(p1[1]))
            if self._edit(client_event(client), lambda e: e.add_rectangle(a, b)):
                self.selection = len(self.editor.world.entities) - 1
        self.refresh()

    def _finish_polygon(self, client) -> None:
        vertices = self.draft.finish()
        if self._edit(client_event(client), lambda e: e.add_polygon(vertices)):
            self.selection = len(self.editor.world.entities) - 1
        else:        # keep the vertices so the user can fix the draft
            for v in vertices:
                self.draft.add_vertex(*v)

    def _do_finish(self, event) -> None:
        with self._lock:
            self._need()
            if self.tool != "Polygon":
                raise ValueError("choose the Polygon tool and click vertices first")
            self._finish_polygon(event.client)

    def _do_delete(self, event) -> None:
        with self._lock:
            self._need()
            sel = self.selection
            if sel is None:
                raise ValueError("nothing selected: click a shape in the Select tool")
            if sel == "start":
                raise ValueError("the start cannot be deleted, only moved")
            if self._edit(event, lambda e: e.delete(sel)):
                self.selection = None

    def move_selection(self, dx: float, dy: float, client=None) -> bool:
        """Move the selected entity (or the start) by (dx, dy); refused moves change nothing."""
        with self._lock:
            ed = self._need()
            sel = self.selection
            if sel is None:
                raise ValueError("nothing selected: click a shape in the Select tool")
            if sel == "start":
                x, y, _ = ed.world.start_pose
                return self._edit(client_event(client), lambda e: e.set_start(x + dx, y + dy))
            return self._edit(client_event(client), lambda e: e.move(sel, dx, dy))

    def nudge(self, ix: int, iy: int, client=None) -> None:
        step = float(self._step.value)
        self.move_selection(ix * step, iy * step, client)

    def drag(self, what: int | str, dx: float, dy: float, client=None) -> bool:
        """The end of a drag of entity ``what`` (or ``"start"``) by (dx, dy): select it and move it."""
        with self._lock:
            self._need()
            self.selection = what
            dx, dy = self._snap(dx), self._snap(dy)
            ok = self.move_selection(dx, dy, client) if (dx or dy) else True
            self._drawn_world = None       # redraw: the dragged node goes where the world says
        self.refresh()
        return ok

    def _do_heading(self, event) -> None:
        with self._lock:
            if not self.active:
                return
            h = float(self._heading.value)
            x, y, old = self.editor.world.start_pose
            if h != old:
                self._edit(event, lambda e: e.set_start(x, y, h))

    def _do_rename(self, event) -> None:
        with self._lock:
            if not self.active:
                return
            name = self._name.value
            if not name.strip():
                return             # mid-typing: the name is applied once it is not empty
            if name != self.editor.world.name:
                if not self._edit(event, lambda e: e.rename(name)):
                    self._name.value = self.editor.world.name

    def _do_new(self, event) -> None:
        w, h = float(self._width.value), float(self._height.value)
        name = self._name.value.strip() or "untitled"
        if self._edit(event, lambda e: e.new(w, h, name=name)):
            self.selection, self.corner = None, None
            self.draft.clear()
            self.dash._frame_camera()

    def _do_resize(self, event) -> None:
        with self._lock:
            ed = self._need()
            x0, y0, _, _ = ed.world.bounds
            w, h = float(self._width.value), float(self._height.value)
            if self._edit(event, lambda e: e.resize_bounds(x0, y0, x0 + w, y0 + h)):
                self.dash._frame_camera()

    # ================================================================ files
    def save(self, client=None) -> tuple[str, bytes]:
        """Keep the world in the lab's list (lab folder, atomic) and download it to ``client``."""
        with self._lock:
            ed = self._need()
            world = ed.world
            key = self.core.add_world(world)
            text = dumps_world(world).encode("utf-8")
            filename = f"{safe_name(world.name, fallback='world')}.json"
            if client is not None:
                client.send_file_download(filename, text, save_immediately=True)
            where = f" in {self.core.store.folder('worlds') / filename}" if self.core.store is not None else ""
            self._say(client, "World saved", f"{filename}: in the world list as {key}{where}")
            self.dash._refresh_catalogue(force=True)
            return key, text

    def _do_save(self, event) -> None:
        self.save(event.client)

    def open_world(self, world: World, client=None) -> None:
        with self._lock:
            if self._edit(client_event(client), lambda e: e.load(world)):
                self.selection, self.corner = None, None
                self.draft.clear()
                self.dash._frame_camera()

    def _do_open(self, event) -> None:
        key = self._open_pick.value
        world = self.core.worlds.get(key)
        if world is None:
            raise ValueError(f"no world called {key!r}")
        self.open_world(world, event.client)

    def open_bytes(self, data: bytes, filename: str, client=None) -> None:
        """Open an uploaded world file in the editor (checked like any world file)."""
        if len(data) > MAX_FILE_BYTES:
            raise WorldError(filename, "", f"file is {len(data)} bytes, over the {MAX_FILE_BYTES} byte (2 MB) limit")
        world = loads_world(data, Path(filename).name)
        self.open_world(world, client)

    def _do_upload(self, event) -> None:
        f = event.target.value
        self.open_bytes(bytes(f.content), f.name, event.client)

    # ================================================================ viser events
    def _on_scene_click(self, event) -> None:
        p = ground_point(event.ray_origin, event.ray_direction)
        if p is None:
            return
        try:
            self.click_at(*p, client=event.client)
        except Exception as exc:
            self._say(event.client, "Refused", _one_line(exc), error=True)

    def _on_rect_select(self, event) -> None:
        cam = event.client.camera
        pts = []
        for u, v in (event.screen_min, event.screen_max):
            o, d = screen_ray(cam.position, cam.wxyz, cam.fov, cam.aspect, u, v)
            pts.append(ground_point(o, d))
        if None in pts:
            return
        try:
            self.box_select(pts[0], pts[1], client=event.client)
        except Exception as exc:
            self._say(event.client, "Refused", _one_line(exc), error=True)

    def _drag_handler(self, what: int | str, handle, base: tuple[float, float, float]):
        key = f"{what}"

        async def on_drag(event) -> None:
            try:
                x, y = float(event.end_position[0]), float(event.end_position[1])
                if event.phase == "start":
                    self._drag[key] = (float(event.start_position[0]), float(event.start_position[1]))
                    return
                if key not in self._drag:
                    return
                gx, gy = self._drag[key]
                dx, dy = x - gx, y - gy
                if event.phase == "update":
                    try:
                        handle.position = (base[0] + dx, base[1] + dy, base[2])
                    except RuntimeError:
                        pass           # the node was redrawn meanwhile
                    return
                del self._drag[key]
                # the move itself runs off the event loop (it takes the panel's lock)
                await asyncio.to_thread(self.drag, what, dx, dy, event.client)
            except Exception as exc:
                self._say(event.client, "Refused", _one_line(exc), error=True)
        return on_drag

    # ================================================================ drawing
    def refresh(self) -> None:
        """Redraw what changed (called after every action and by the dashboard's render thread)."""
        with self._lock:
            if not self.active or self.editor is None:
                return
            ed = self.editor
            wkey = (ed.revision, id(ed), self.tool)
            with self.server.atomic():
                if wkey != self._drawn_world:
                    self._draw_world()
                    self._drawn_world = wkey
                    self._drawn_overlay = None
                okey = (wkey, self.selection, self.draft.vertices, self.corner)
                if okey != self._drawn_overlay:
                    self._draw_overlay()
                    self._drawn_overlay = okey
                    self._status()

    def _clear_nodes(self) -> None:
        for h in self._world_nodes + self._overlay_nodes:
            try:
                h.remove()
            except Exception:
                pass
        self._world_nodes, self._overlay_nodes = [], []
        self._drawn_world = self._drawn_overlay = None

    def _draw_world(self) -> None:
        scene = self.server.scene
        for h in self._world_nodes:
            h.remove()
        world = self.editor.world
        draggable = self.tool == "Select"
        nodes = add_arena(scene, "/edit", world.bounds)
        for i, entity in enumerate(world.entities):
            if entity.is_solid:
                v, f = _polygon_mesh(entity.shape(), 0.0)
                if not len(f):
                    continue
                h = scene.add_mesh_simple(f"/edit/entities/{i}", v, f, color=BLUE, material="toon3", side="double",
                                          cast_shadow=False, receive_shadow=False)
                base = (0.0, 0.0, 0.0)
            else:
                x, y = entity.geometry["coordinates"]
                base = (float(x), float(y), 1.0)
                h = scene.add_cylinder(f"/edit/entities/{i}", radius=float(entity.radius), height=2.0, color=YELLOW,
                                       position=base, material="toon3", cast_shadow=False, receive_shadow=False)
            if draggable:
                h.on_drag("left")(self._drag_handler(i, h, base))
            nodes.append(h)
        sx, sy, heading = world.start_pose
        r = self.core.params.radius
        start = scene.add_frame("/edit/start", show_axes=False, position=(sx, sy, 0.0), wxyz=_yaw(heading))
        disc = scene.add_cylinder("/edit/start/disc", radius=r, height=2.0, color=START, position=(0.0, 0.0, 3.0),
                                  opacity=0.6, material="toon3", cast_shadow=False, receive_shadow=False)
        arrow = np.array([[[0, 0, 5], [2.6 * r, 0, 5]], [[2.6 * r, 0, 5], [1.9 * r, 0.6 * r, 5]],
                          [[2.6 * r, 0, 5], [1.9 * r, -0.6 * r, 5]]], dtype=np.float32)
        arrow_h = scene.add_line_segments("/edit/start/arrow", arrow, colors=ARROW, thickness=4.0,
                                          thickness_units="screen")
        if draggable:
            disc.on_drag("left")(self._drag_handler("start", start, (sx, sy, 0.0)))
        nodes += [disc, arrow_h, start]
        self._world_nodes = nodes

    def _draw_overlay(self) -> None:
        scene = self.server.scene
        for h in self._overlay_nodes:
            h.remove()
        nodes = []
        world = self.editor.world
        thick = max(world.bounds[2] - world.bounds[0], world.bounds[3] - world.bounds[1]) / 200
        sel = self.selection
        outline = None
        if sel == "start":
            x, y, _ = world.start_pose
            outline = _circle(x, y, self.core.params.radius + 6)
        elif isinstance(sel, int) and sel < len(world.entities):
            entity = world.entities[sel]
            if entity.is_solid:
                outline = np.asarray(entity.shape().exterior.coords)
            else:
                x, y = entity.geometry["coordinates"]
                outline = _circle(x, y, entity.radius + 4)
        if outline is not None:
            nodes.append(scene.add_line_segments("/edit/selection", _ring_segments(outline, 8.0), colors=SELECT,
                                                 thickness=thick, thickness_units="world"))
        verts = list(self.draft.vertices)
        if self.corner is not None:
            verts_pts = [self.corner]
        else:
            verts_pts = verts
        if verts_pts:
            pts = np.zeros((len(verts_pts), 3), np.float32)
            pts[:, :2] = verts_pts
            pts[:, 2] = 9.0
            nodes.append(scene.add_point_cloud("/edit/draft/points", pts, colors=DRAFT, point_size=12.0,
                                               point_shape="circle", precision="float32"))
        if len(verts) >= 2:
            nodes.append(scene.add_line_segments("/edit/draft/edges", _segments(np.asarray(verts, float), 9.0),
                                                 colors=DRAFT, thickness=2.5, thickness_units="screen"))
        self._overlay_nodes = nodes

    def _status(self) -> None:
        ed = self.editor
        c = ed.world.counts()
        sel = self.selection
        what = ("the start" if sel == "start" else
                f"entities[{sel}] ({ed.world.entities[sel].kind})" if isinstance(sel, int) else "nothing")
        x0, y0, x1, y1 = ed.world.bounds
        extra = ""
        if self.tool == "Polygon" and self.draft.vertices:
            extra = f" · draft: {len(self.draft.vertices)} vertices"
        if self.corner is not None:
            extra = f" · first corner at ({self.corner[0]:g}, {self.corner[1]:g})"
        self._md.content = (f"**Editing {ed.world.name}** ({x1 - x0:g} × {y1 - y0:g}) · "
                            f"{c['obstacle'] + c['wall']} solids, {c['target']} targets  \n"
                            f"tool **{self.tool}** · selected: {what}{extra}  \n"
                            f"undo: {ed.undo_label or '-'} · redo: {ed.redo_label or '-'}")

    def set_world_list(self, keys) -> None:
        keys = list(keys)
        set_options(self._open_pick, keys, keys[0])

    def bounds(self) -> tuple[float, float, float, float]:
        return self.editor.world.bounds


class _ClientEvent:
    """The bit of a GUI event :meth:`EditorPanel._edit` reads (who to tell)."""

    def __init__(self, client):
        self.client = client


def client_event(client) -> _ClientEvent:
    return _ClientEvent(client)
