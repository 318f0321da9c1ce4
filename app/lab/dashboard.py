"""The lab's viser dashboard: draws snapshots of :class:`app.lab.core.LabCore` and sends it commands.

The only module of the project that imports viser. It owns no simulation logic: callbacks
turn clicks into core commands or job submissions; a render thread reads a snapshot of the
core at a steady rate (``fps``) and updates the scene and the plots.

Scene layout (z is up; the arena lies on z = 0, seen from above through a narrow camera)::

    /world/floor, /world/walls, /world/solids/<i>, /world/targets/<i>
    /trail/frozen/<k>   old trail chunks, sent once each
    /trail/live         the short live tail, updated every frame
    /marks/collisions, /marks/captures
    /robot              pose (position + heading); /robot/body, /robot/nose, /robot/rays
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any, Callable

import numpy as np
import shapely
import viser
import viser.uplot as vu

from app.experiments.plan import FULL
from app.lab.core import INASY, PRESETS, REFLEX, TRAIL_CAP, FitSpec, LabCore, Snapshot

BLUE = (40, 90, 215)
YELLOW = (245, 200, 20)
FLOOR = (250, 250, 247)
RAY_BLUE = (90, 140, 255)
RAY_YELLOW = (235, 175, 0)
RAY_NONE = (170, 170, 170)
TRAIL = (120, 120, 120)
BODY = (60, 60, 60)
NOSE = (230, 60, 40)
COLLISION = (230, 40, 40)
CAPTURE = (30, 170, 60)
CHUNK = 256                 # trail points per frozen chunk
SPEEDS = {"real time (30/s)": 30.0, "100/s": 100.0, "300/s": 300.0, "1,000/s": 1000.0,
          "3,000/s": 3000.0, "as fast as possible": math.inf}
UNIT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")
NO_RECORDING = "(no recordings yet)"
NO_EXTRA = "(none)"
TEACHER_DRIVES = "INASY (the teacher)"
#: The "Fit to" choices and the FitSpec labels they stand for.
FIT_TO = {"commanded turns": "commanded", "noise-averaged turns": "mean"}
NO_MODEL = "(no fitted readouts yet)"
NO_TEACHER = "(no saved teachers)"


def _yaw(deg: float) -> tuple[float, float, float, float]:
    h = math.radians(deg) / 2.0
    return (math.cos(h), 0.0, 0.0, math.sin(h))


def _segments(xy: np.ndarray, z: float) -> np.ndarray:
    """A polyline (n, 2) as line segments (n-1, 2, 3) at height z (float32)."""
    n = len(xy)
    out = np.empty((max(n - 1, 0), 2, 3), dtype=np.float32)
    out[:, 0, :2] = xy[:-1]
    out[:, 1, :2] = xy[1:]
    out[:, :, 2] = z
    return out


def _polygon_mesh(geom, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate a (multi)polygon's top face: (vertices (n, 3), faces (m, 3))."""
    tris = shapely.constrained_delaunay_triangles(geom)
    verts, faces = [], []
    for tri in shapely.get_parts(tris):
        ring = np.asarray(tri.exterior.coords)[:3]
        # counter-clockwise, so the face looks up (+z)
        if (ring[1, 0] - ring[0, 0]) * (ring[2, 1] - ring[0, 1]) - (ring[1, 1] - ring[0, 1]) * (ring[2, 0] - ring[0, 0]) < 0:
            ring = ring[::-1]
        base = len(verts)
        verts.extend((x, y, z) for x, y in ring)
        faces.append((base, base + 1, base + 2))
    return np.asarray(verts, dtype=np.float32).reshape(-1, 3), np.asarray(faces, dtype=np.uint32).reshape(-1, 3)


def set_options(dropdown, options: list[str], fallback: str) -> None:
    """Give ``dropdown`` these options if they changed, keeping its value when it is still one of
    them and choosing ``fallback`` otherwise."""
    if tuple(dropdown.options) != tuple(options):
        keep = dropdown.value
        dropdown.options = options
        dropdown.value = keep if keep in options else fallback


PANEL_PX = 0                # the control panel is docked: the canvas ends where it begins


def add_arena(scene, prefix: str, bounds) -> list:
    """The floor and the outer wall of ``bounds`` as ``prefix/floor`` and ``prefix/walls``."""
    x0, y0, x1, y1 = bounds
    floor_v = np.array([[x0, y0, -2], [x1, y0, -2], [x1, y1, -2], [x0, y1, -2]], dtype=np.float32)
    ring = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]], dtype=float)
    return [scene.add_mesh_simple(f"{prefix}/floor", floor_v, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32),
                                  color=FLOOR, material="toon3", cast_shadow=False, receive_shadow=False),
            scene.add_line_segments(f"{prefix}/walls", _segments(ring, 0.5), colors=BLUE,
                                    thickness=max(x1 - x0, y1 - y0) / 150, thickness_units="world")]


def camera_for(bounds: tuple[float, float, float, float], width_px: float = 1400.0, height_px: float = 900.0,
               *, panel_px: float = PANEL_PX, fov_deg: float = 20.0):
    """A near-orthographic top view that frames ``bounds`` in the part of the canvas left of
    the control panel: (position, look_at, fov radians)."""
    x0, y0, x1, y1 = bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    w, h = (x1 - x0) * 1.05, (y1 - y0) * 1.08
    free_px = max(width_px - panel_px, width_px * 0.5)
    view_h = max(h, w * height_px / free_px)          # world units shown from top to bottom
    fov = math.radians(fov_deg)
    dist = view_h / 2.0 / math.tan(fov / 2)
    shift = (width_px - free_px) / 2.0 * view_h / height_px   # centre the arena in the free part
    return (cx + shift, cy - dist * 1e-3, dist), (cx + shift, cy, 0.0), fov


class Dashboard:
    """The lab's web view. ``Dashboard(core, server).start()``; :meth:`stop` ends its thread.

    Args:
        core: the lab (started or not: the dashboard does not start or stop it).
        server: a viser server (``viser.ViserServer(host=..., port=...)``).
        fps: view refreshes per second.
    """

    def __init__(self, core: LabCore, server: viser.ViserServer, *, fps: float = 30.0, plot_fps: float = 15.0):
        self.core = core
        self.server = server
        self.fps = float(fps)
        self.plot_every = max(1, int(round(fps / plot_fps)))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._frame_lock = threading.Lock()
        self._frames = 0
        self._world_version = -1
        self._trail_epoch = -1
        self._frozen: dict[int, Any] = {}
        self._marks_version = -1
        self._catalogue_version = -1
        self._notice_seq = 0
        self._status_text = ""
        self._last_snapshot: Snapshot | None = None
        server.gui.configure_theme(show_share_button=False, control_width="large", show_logo=False,
                                   titlebar_content=None)
        server.gui.main_panel.dock_right()      # the arena is not hidden behind the controls
        self._framed: dict[int, int] = {}   # client id -> frames since its camera was framed (-1: due)       # client id -> world version its camera was framed for
        # parents of the lab's own nodes, so the world editor can hide them while it draws under /edit
        self._layers = [server.scene.add_frame(name, show_axes=False) for name in ("/world", "/trail", "/marks")]
        self._build_robot()
        self._build_gui()
        server.on_client_connect(self._on_connect)
        self.frame()

    # ================================================================ lifecycle
    def start(self) -> "Dashboard":
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="lab-view", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None

    def _loop(self) -> None:
        period = 1.0 / self.fps
        next_t = time.perf_counter()
        while not self._stop.is_set():
            try:
                self.frame()
            except RuntimeError:
                if self._stop.is_set():
                    break
                raise
            next_t += period
            delay = next_t - time.perf_counter()
            if delay < -period:
                next_t = time.perf_counter()
                delay = 0.0
            self._stop.wait(max(delay, 0.0))

    def _on_connect(self, client: viser.ClientHandle) -> None:
        self._frame_camera(client)

        @client.camera.on_update
        def _(camera) -> None:
            # the canvas' aspect is known only once the browser reports its camera: frame again
            if client.client_id not in self._framed:
                self._framed[client.client_id] = -1     # the render thread frames it (once)

    def view_bounds(self) -> tuple[float, float, float, float]:
        """What the camera frames: the edited world while editing, else the lab's world."""
        editor = getattr(self, "editor", None)
        if editor is not None and editor.active:
            return editor.bounds()
        return self.core.sim.world.bounds

    def set_lab_visible(self, visible: bool) -> None:
        """Show or hide the lab's world, trail, marks and robot (hidden while the world is edited)."""
        for h in self._layers + [self._robot]:
            h.visible = visible

    def _frame_camera(self, client: viser.ClientHandle | None = None) -> None:
        bounds = self.view_bounds()
        targets = [client] if client is not None else list(self.server.get_clients().values())
        position, look_at, fov = camera_for(bounds)
        far = position[2] * 4.0
        cam = self.server.initial_camera
        cam.fov, cam.position, cam.look_at, cam.up = fov, position, look_at, (0.0, 0.0, 1.0)
        cam.near, cam.far = 1.0, far
        for c in targets:
            try:
                size = (float(c.camera.image_width), float(c.camera.image_height))
            except (AssertionError, AttributeError):
                size = (1400.0, 900.0)
            position, look_at, fov = camera_for(bounds, *size) if min(size) > 0 else camera_for(bounds)
            with c.atomic():
                c.camera.up_direction = (0.0, 0.0, 1.0)
                c.camera.fov = fov
                c.camera.near = 1.0
                c.camera.far = far
                c.camera.position = position
                c.camera.look_at = look_at

    # ================================================================ scene
    def _build_world(self, snap: Snapshot) -> None:
        scene = self.server.scene
        world = snap.world
        if getattr(self, "_world_nodes", None):
            for h in self._world_nodes:
                h.remove()
        for h in self._frozen.values():
            h.remove()
        self._frozen.clear()
        nodes = add_arena(scene, "/world", world.bounds)
        for i, entity in enumerate(world.solids):
            v, f = _polygon_mesh(entity.shape(), 0.0)
            if len(f):
                nodes.append(scene.add_mesh_simple(f"/world/solids/{i}", v, f, color=BLUE, material="toon3",
                                                   side="double", cast_shadow=False, receive_shadow=False))
        self._targets = []
        for i, entity in enumerate(world.targets):
            x, y = entity.geometry["coordinates"]
            h = scene.add_cylinder(f"/world/targets/{i}", radius=float(entity.radius), height=2.0, color=YELLOW,
                                   position=(float(x), float(y), 1.0), material="toon3",
                                   cast_shadow=False, receive_shadow=False)
            self._targets.append(h)
            nodes.append(h)
        self._live = scene.add_line_segments("/trail/live", np.zeros((1, 2, 3), np.float32), colors=TRAIL,
                                             thickness=2.5, thickness_units="screen")
        nodes.append(self._live)
        self._coll = scene.add_point_cloud("/marks/collisions", np.zeros((1, 3), np.float32), colors=COLLISION,
                                           point_size=9.0, point_shape="diamond", precision="float32",
                                           visible=False)
        self._capt = scene.add_point_cloud("/marks/captures", np.zeros((1, 3), np.float32), colors=CAPTURE,
                                           point_size=12.0, point_shape="circle", precision="float32",
                                           visible=False)
        nodes += [self._coll, self._capt]
        self._world_nodes = nodes
        self._trail_epoch = -1
        self._marks_version = -1
        self._world_version = snap.world_version
        self._frame_camera()

    def _build_robot(self) -> None:
        scene = self.server.scene
        p = self.core.params
        self._robot = scene.add_frame("/robot", show_axes=False)
        scene.add_cylinder("/robot/body", radius=p.radius, height=3.0, color=BODY, position=(0.0, 0.0, 3.0),
                           material="toon3", cast_shadow=False, receive_shadow=False)
        nose = np.array([[[0.0, 0.0, 5.0], [p.radius * 1.7, 0.0, 5.0]]], dtype=np.float32)
        scene.add_line_segments("/robot/nose", nose, colors=NOSE, thickness=4.0, thickness_units="screen")
        n = p.n_sensors
        self._rays = scene.add_line_segments("/robot/rays", np.zeros((n, 2, 3), np.float32),
                                             colors=np.full((n, 2, 3), RAY_NONE, np.uint8),
                                             thickness=1.5, thickness_units="screen")
        self._ray_cos = np.cos(self.core.sim._angles_rad)
        self._ray_sin = np.sin(self.core.sim._angles_rad)

    def _draw_trail(self, snap: Snapshot) -> None:
        if snap.trail_epoch != self._trail_epoch:
            for h in self._frozen.values():
                h.remove()
            self._frozen.clear()
            self._trail_epoch = snap.trail_epoch
        start, pts = snap.trail_start, snap.trail
        end = start + len(pts)                     # global index one past the newest point
        last_full = (end - 1) // CHUNK             # chunks k < last_full are complete
        scene = self.server.scene
        for k in list(self._frozen):
            if (k + 1) * CHUNK < start:            # wholly older than the trail: drop
                self._frozen.pop(k).remove()
        first_k = start // CHUNK
        for k in range(first_k, last_full):
            if k in self._frozen:
                continue
            a, b = max(k * CHUNK, start), (k + 1) * CHUNK + 1
            seg = pts[a - start:b - start]
            if len(seg) >= 2:
                self._frozen[k] = scene.add_line_segments(f"/trail/frozen/{k}", _segments(seg, 0.8), colors=TRAIL,
                                                          thickness=2.5, thickness_units="screen")
        a = max(last_full * CHUNK, start)
        tail = pts[a - start:]
        self._live.points = _segments(tail, 0.8) if len(tail) >= 2 else np.zeros((1, 2, 3), np.float32)

    def _draw_marks(self, snap: Snapshot) -> None:
        key = (snap.marks_version, len(snap.collision_marks), len(snap.capture_marks))
        if key == self._marks_version:
            return
        self._marks_version = key
        for handle, xy in ((self._coll, snap.collision_marks), (self._capt, snap.capture_marks)):
            if len(xy):
                pts = np.zeros((len(xy), 3), np.float32)
                pts[:, :2] = xy
                pts[:, 2] = 6.0
                handle.points = pts
                handle.colors = np.broadcast_to(np.array(COLLISION if handle is self._coll else CAPTURE, np.uint8),
                                                (len(xy), 3)).copy()
                handle.visible = True
            else:
                handle.visible = False

    def _draw_robot(self, snap: Snapshot) -> None:
        x, y, heading = snap.pose
        self._robot.position = (x, y, 0.0)
        self._robot.wxyz = _yaw(heading)
        r = self.core.params.radius
        n = len(snap.ray_length)
        seg = np.empty((n, 2, 3), np.float32)
        seg[:, 0, 0] = r * self._ray_cos
        seg[:, 0, 1] = r * self._ray_sin
        far = r + snap.ray_length
        seg[:, 1, 0] = far * self._ray_cos
        seg[:, 1, 1] = far * self._ray_sin
        seg[:, :, 2] = 1.5
        colours = np.empty((n, 2, 3), np.uint8)
        colours[:] = RAY_NONE
        colours[snap.ray_colour < 0] = RAY_BLUE
        colours[snap.ray_colour > 0] = RAY_YELLOW
        self._rays.points = seg
        self._rays.colors = colours
        for handle, present in zip(self._targets, snap.present):
            if handle.visible != present:
                handle.visible = present

    # ================================================================ GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        self._status = gui.add_markdown("starting ...")

        with gui.add_folder("Run"):
            self._play = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self._play.on_click(self._cb(self._toggle_play))
            self._step_btn = gui.add_button("Single step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self._step_btn.on_click(self._cb(lambda e: self.core.step(1)))
            self._reset_btn = gui.add_button("Reset robot", icon=viser.Icon.REFRESH)
            self._reset_btn.on_click(self._cb(lambda e: self.core.reset_robot()))
            names = list(SPEEDS)
            current = next((k for k, v in SPEEDS.items() if v == self.core.speed), names[0])
            self._speed = gui.add_dropdown("Speed", names, initial_value=current)
            self._speed.on_update(self._cb(lambda e: self.core.set_speed(SPEEDS[self._speed.value])))
            self._trail_n = gui.add_number("Trail (steps)", initial_value=self.core.trail_steps, min=10,
                                           max=TRAIL_CAP, step=10)
            self._trail_n.on_update(self._cb(lambda e: self.core.set_trail(int(self._trail_n.value))))

        with gui.add_folder("Drive with"):
            self._drive_inasy = gui.add_button("Drive with: INASY")
            self._drive_inasy.on_click(self._cb(lambda e: self.core.drive_with(INASY)))
            self._readout = gui.add_dropdown("Readout", [NO_MODEL])
            self._drive_recna = gui.add_button("Drive with: RECNA")
            self._drive_recna.on_click(self._cb(self._drive_with_recna))
            self._recna_drift = gui.add_number("RECNA drift (deg)", initial_value=self.core.recna_drift_deg,
                                               min=0.0, max=15.0, step=0.5,
                                               hint="a random wander added to RECNA's turn (0: none); "
                                                    "without it RECNA can settle into loops")
            self._recna_drift.on_update(self._cb(lambda e: self.core.set_recna_drift(float(self._recna_drift.value))))
            self._drive_reflex = gui.add_button("Drive with: reflex-only")
            self._drive_reflex.on_click(self._cb(lambda e: self.core.drive_with(REFLEX)))

        with gui.add_folder("Plots"):
            P = 2
            self._turn_plot = gui.add_uplot(
                data=(np.arange(P, dtype=float), np.zeros(P), np.zeros(P)),
                series=(vu.Series(label="step"), vu.Series(label="turn (driver)", stroke="#d62728", width=1.5),
                        vu.Series(label="INASY would", stroke="#1f77b4", width=1.0)),
                scales={"x": vu.Scale(time=False, auto=True), "y": vu.Scale(auto=False, range=(-16.0, 16.0))},
                title="Turn (degrees)", aspect=2.2)
            self._unit_plot = gui.add_uplot(
                data=(np.arange(P, dtype=float),) + tuple(np.zeros(P) for _ in range(8)),
                series=(vu.Series(label="step"),)
                + tuple(vu.Series(label=f"x{i + 1}", stroke=c, width=1.0) for i, c in enumerate(UNIT_COLOURS))
                + (vu.Series(label="target appears", stroke="#e0a800", fill="rgba(240,190,0,0.35)",
                             width=1.0, scale="marker"),),
                scales={"x": vu.Scale(time=False, auto=True), "y": vu.Scale(auto=False, range=(-1.0, 1.0)),
                        "marker": vu.Scale(auto=False, range=(0.0, 1.0))},
                title="Reservoir: 7 units", aspect=2.2)

        with gui.add_folder("Teacher (INASY)"):
            self._scratch = gui.add_checkbox("From scratch", initial_value=False)
            self._learn = gui.add_button("Learn", icon=viser.Icon.SCHOOL)
            self._learn.on_click(self._cb(lambda e: self.core.start_learning(from_scratch=self._scratch.value)))
            self._stop_learn = gui.add_button("Stop learning")
            self._stop_learn.on_click(self._cb(lambda e: self.core.stop_learning()))
            self._curve_plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(vu.Series(label="k steps"), vu.Series(label="collisions/1000", stroke="#d62728", width=1.5),
                        vu.Series(label="captures/1000", stroke="#2ca02c", width=1.5)),
                scales={"x": vu.Scale(time=False, auto=True), "y": vu.Scale(auto=True)},
                title="Learning curve", aspect=2.2)
            self._teacher_name = gui.add_text("Teacher name", initial_value="teacher")
            self._save_teacher = gui.add_button("Save teacher", icon=viser.Icon.DEVICE_FLOPPY)
            self._save_teacher.on_click(self._cb(self._do_save_teacher))
            self._teacher_pick = gui.add_dropdown("Saved teachers", [NO_TEACHER])
            self._load_teacher = gui.add_button("Load teacher")
            self._load_teacher.on_click(self._cb(self._do_load_teacher))

        with gui.add_folder("Demonstrations"):
            self._rec_steps = gui.add_number("Steps to record", initial_value=30000, min=10, max=1_000_000, step=10)
            self._rec_driver = gui.add_dropdown("Driven by", [TEACHER_DRIVES],
                                                hint="a fitted model drives and the teacher labels each step "
                                                     "(data aggregation); then fit on both recordings")
            self._rec_label_samples = gui.add_number(
                "Noise-averaged labels", initial_value=FULL.label_samples, min=0, max=256, step=1,
                hint="0: off; K > 0 also labels each step with the teacher's mean command over K fresh "
                     "sensings of the same pose (recna record --label-samples)")
            self._record = gui.add_button("Record", icon=viser.Icon.PLAYER_RECORD)
            self._record.on_click(self._cb(self._do_record))
            self._rec_progress = gui.add_progress_bar(0.0, animated=False)
            self._recordings_md = gui.add_markdown("")
            self._rec_pick = gui.add_dropdown("Recording", [NO_RECORDING])
            self._download = gui.add_button("Download .npz", icon=viser.Icon.DOWNLOAD)
            self._download.on_click(self._cb(self._do_download))

        with gui.add_folder("RECNA"):
            self._preset = gui.add_dropdown("Model", list(PRESETS) + ["custom"], initial_value="RECNA1")
            fit = FitSpec()
            self._size = gui.add_number("Size", initial_value=fit.size, min=2, max=5000, step=1)
            self._pools = gui.add_text("Pools (fraction:leak,...)", initial_value="1:1")
            self._radius = gui.add_number("Spectral radius", initial_value=fit.spectral_radius, min=0.01, max=5.0,
                                          step=0.01)
            self._scaling = gui.add_number("Input scaling", initial_value=fit.input_scaling, min=0.0, max=100.0,
                                           step=0.1, hint="x the paper's +-0.2 input weights (as recna reproduce)")
            self._ridge = gui.add_number("Ridge", initial_value=fit.ridge, min=0.0, max=1e3, step=1e-7)
            self._fit_seed = gui.add_number("Seed", initial_value=fit.seed, min=0, max=2**31 - 1, step=1)
            self._extend = gui.add_number("Hard turns fitted as", initial_value=fit.extend_saturated, min=0.0,
                                          max=180.0, step=1.0,
                                          hint="0: as recorded; > 15: the teacher's turns of at least 'Hard turns "
                                               "from' degrees are fitted as +-this (recna fit --extend-saturated)")
            self._extend_from = gui.add_number("Hard turns from", initial_value=fit.extend_from, min=0.1, max=15.0,
                                               step=0.1, hint="the smallest turn fitted as 'Hard turns fitted as' "
                                                              "(recna fit --extend-from; 14.9: only the full turns)")
            self._fit_to = gui.add_dropdown("Fit to", list(FIT_TO),
                                            initial_value=next(k for k, v in FIT_TO.items() if v == fit.labels),
                                            hint="the teacher's commands, or their noise-averaged means "
                                                 "(a recording with noise-averaged labels)")
            self._train_on = gui.add_dropdown("Train on", [NO_RECORDING])
            self._also_train_on = gui.add_dropdown("Also train on", [NO_EXTRA])
            self._fit = gui.add_button("Fit", icon=viser.Icon.BRAIN)
            self._fit.on_click(self._cb(self._do_fit))
            self._fit_progress = gui.add_progress_bar(0.0, animated=False)
            self._fit_md = gui.add_markdown("")
            self._models_md = gui.add_markdown("")

        with gui.add_folder("Worlds"):
            self._world_pick = gui.add_dropdown("World", list(self.core.worlds),
                                                initial_value=self._world_key(self.core.sim.world))
            self._switch = gui.add_button("Switch world", icon=viser.Icon.MAP)
            self._switch.on_click(self._cb(lambda e: self.core.set_world(self._world_pick.value)))
            self._upload = gui.add_upload_button("Upload world (.json)", icon=viser.Icon.UPLOAD,
                                                 mime_type="application/json")
            self._upload.on_upload(self._cb(self._do_upload))

        # The world editor (worlds/edit.py driven by app/lab/editor_panel.py).
        from app.lab.editor_panel import EditorPanel

        self.edit_folder = gui.add_folder("Edit world", expand_by_default=False)
        self.editor = EditorPanel(self, self.edit_folder)

    def _world_key(self, world) -> str:
        for key, w in self.core.worlds.items():
            if w is world:
                return key
        return next(iter(self.core.worlds))

    # ================================================================ callbacks
    def _cb(self, fn: Callable[[Any], Any]) -> Callable[[Any], None]:
        """Wrap a callback: a refused command becomes a notification to whoever clicked."""
        def run(event) -> None:
            try:
                fn(event)
            except Exception as exc:  # shown, never raised into viser's thread pool
                self._tell(getattr(event, "client", None), "Refused", " ".join(str(exc).split()), error=True)
        return run

    def _tell(self, client, title: str, body: str, *, error: bool = False) -> None:
        clients = [client] if client is not None else list(self.server.get_clients().values())
        for c in clients:
            try:
                c.add_notification(title, body, color="red" if error else None,
                                   auto_close_seconds=None if error else 6.0)
            except Exception:
                pass

    def _toggle_play(self, event) -> None:
        if self.core.playing:
            self.core.pause()
        else:
            self.core.play()

    def _drive_with_recna(self, event) -> None:
        name = self._readout.value
        if name == NO_MODEL or name not in self.core.models:
            raise ValueError("no fitted readout yet: record a demonstration and press Fit first")
        self.core.drive_with(name)

    def _do_record(self, event) -> None:
        driver = self._rec_driver.value
        self.core.record(int(self._rec_steps.value), driver=None if driver == TEACHER_DRIVES else driver,
                         label_samples=int(self._rec_label_samples.value))

    def _do_fit(self, event) -> None:
        recording = self._train_on.value
        if recording == NO_RECORDING:
            raise ValueError("no recording to train on: press Record first")
        also = self._also_train_on.value
        recordings = [recording] + ([also] if also not in (NO_EXTRA, recording) else [])
        from reservoir import parse_pools

        preset = self._preset.value
        spec = FitSpec(preset=preset, size=int(self._size.value), spectral_radius=float(self._radius.value),
                       input_scaling=float(self._scaling.value), ridge=float(self._ridge.value), seed=int(self._fit_seed.value),
                       extend_saturated=float(self._extend.value), extend_from=float(self._extend_from.value),
                       labels=FIT_TO[self._fit_to.value],
                       pools=parse_pools(self._pools.value) if preset == "custom" else ((1.0, 1.0),))
        self.core.fit(recordings, spec)
        self._fit_md.content = f"fitting {preset} on {' + '.join(recordings)} ..."

    def _do_save_teacher(self, event) -> None:
        path = self.core.save_teacher(self._teacher_name.value)
        self._tell(getattr(event, "client", None), "Teacher saved", str(path))

    def _do_load_teacher(self, event) -> None:
        name = self._teacher_pick.value
        if name == NO_TEACHER:
            raise ValueError("no saved teacher to load")
        self.core.load_teacher(name).result(10)
        self._tell(getattr(event, "client", None), "Teacher loaded", name)

    def _do_download(self, event) -> None:
        name = self._rec_pick.value
        rec = self.core.recordings.get(name)
        if rec is None:
            raise ValueError("no recording to download")
        client = getattr(event, "client", None)
        if client is None:
            raise ValueError("downloads go to the browser that asked")
        client.send_file_download(f"{rec.name}.npz", rec.path.read_bytes())

    def _do_upload(self, event) -> None:
        f = self._upload.value
        key = self.core.add_world_bytes(bytes(f.content), f.name)
        self._refresh_catalogue(force=True)
        self._world_pick.value = key
        self.core.set_world(key)
        self._tell(getattr(event, "client", None), "World loaded", f"{f.name} as {key}")

    # ================================================================ one frame
    def frame(self) -> None:
        """Read one snapshot and update the view (called by the render thread at ``fps``)."""
        with self._frame_lock:
            snap = self.core.snapshot()
            with self.server.atomic():
                if snap.world_version != self._world_version:
                    self._build_world(snap)
                self._draw_robot(snap)
                self._draw_trail(snap)
                self._draw_marks(snap)
                self._draw_status(snap)
                if self._frames % self.plot_every == 0:
                    self._draw_plots(snap)
                self._refresh_catalogue()
                self.editor.refresh()
            self._forward_notices()
            self._reframe_new_clients()
            self._frames += 1
            self._last_snapshot = snap

    def _draw_status(self, snap: Snapshot) -> None:
        speed = "max" if math.isinf(snap.speed) else f"{snap.speed:,.0f}/s"
        learning = " (learning)" if snap.learning else ""
        text = (f"**{snap.world.name}** · driving: **{snap.driver}**{learning}  \n"
                f"step {snap.t:,} · collisions **{snap.collisions}** · captures **{snap.captures}**  \n"
                f"{'running' if snap.playing else 'paused'} · pace {speed} · "
                f"{snap.steps_per_second if snap.playing else 0:,.0f} steps/s · teacher learned {snap.steps_learned:,} steps")
        if text != self._status_text:
            self._status.content = text
            self._status_text = text
        label = "Pause" if snap.playing else "Play"
        if self._play.label != label:
            self._play.label = label
            self._play.icon = viser.Icon.PLAYER_PAUSE if snap.playing else viser.Icon.PLAYER_PLAY

    def _draw_plots(self, snap: Snapshot) -> None:
        t = snap.plot_t
        if len(t) < 2:
            return
        shadow = snap.plot_shadow
        if np.isnan(shadow).all():
            shadow = snap.plot_turn        # no comparison: the line lies under the driver's
        self._turn_plot.data = (t, snap.plot_turn, np.nan_to_num(shadow))
        self._unit_plot.data = (t,) + tuple(snap.plot_units) + (snap.plot_appear,)
        c = snap.curve
        if len(c) >= 1:
            c2 = c if len(c) >= 2 else np.vstack([np.zeros((1, 3)), c])
            self._curve_plot.data = (c2[:, 0], c2[:, 1], c2[:, 2])

    def _refresh_catalogue(self, force: bool = False) -> None:
        core = self.core
        version = core.catalogue_version + core.jobs.version
        jobs = core.jobs.jobs()
        for kind, bar, md in (("record", self._rec_progress, None), ("fit", self._fit_progress, self._fit_md)):
            mine = [j for j in jobs if j.kind == kind]
            if mine:
                job = mine[-1]
                value = 100.0 * job.progress
                if abs(bar.value - value) > 0.5:
                    bar.value = value
                bar.animated = job.active
                if md is not None and not job.active:
                    text = (f"**{job.message}**" if job.status == "done" else f"{job.label}: {job.status} {job.message}")
                    if md.content != text:
                        md.content = text
        if version == self._catalogue_version and not force:
            return
        self._catalogue_version = version
        recs = list(core.recordings.values())
        names = [r.name for r in recs] or [NO_RECORDING]
        for dd in (self._rec_pick, self._train_on):
            set_options(dd, names, names[-1])
        set_options(self._also_train_on, [NO_EXTRA] + [r.name for r in recs], NO_EXTRA)
        rows = ["| recording | world | steps | averaged labels | MB |", "|---|---|---:|---:|---:|"]
        rows += [f"| {r.name} | {r.world} | {r.steps:,} | {r.meta.get('label_samples') or '-'} | "
                 f"{r.size / 1e6:.2f} |" for r in recs]
        self._recordings_md.content = "\n".join(rows) if recs else "_no recordings yet_"
        models = list(core.models.values())
        mnames = [m.name for m in models] or [NO_MODEL]
        set_options(self._readout, mnames, mnames[-1])
        set_options(self._rec_driver, [TEACHER_DRIVES] + [m.name for m in models], TEACHER_DRIVES)
        mrows = ["| readout | units | NMSE | trained on |", "|---|---:|---:|---|"]
        for m in models:
            d = m.describe()
            nm = "?" if d["nmse"] is None else f"{d['nmse']:.4f}"
            mrows.append(f"| {d['name']} | {d['size']} | {nm} | {d['recording'] or '?'} |")
        self._models_md.content = "\n".join(mrows) if models else "_no fitted readouts yet_"
        teachers = core.teacher_names() or [NO_TEACHER]
        if tuple(self._teacher_pick.options) != tuple(teachers):
            self._teacher_pick.options = teachers
        worlds = list(core.worlds)
        set_options(self._world_pick, worlds, worlds[0])
        self.editor.set_world_list(worlds)

    def _reframe_new_clients(self) -> None:
        clients = self.server.get_clients()
        for cid, n in list(self._framed.items()):
            if cid not in clients:
                del self._framed[cid]
            elif n < 90:
                # the browser may report its own camera a little after connecting: frame it when
                # due and every 15 frames during its first 3 seconds, then leave it to the user
                if n < 0 or n % 15 == 0:
                    self._frame_camera(clients[cid])
                self._framed[cid] = max(n, 0) + 1

    def _forward_notices(self) -> None:
        for n in self.core.notices_since(self._notice_seq):
            self._notice_seq = n.seq
            self._tell(None, n.title, n.body, error=n.level == "error")


def serve(core: LabCore, *, host: str = "127.0.0.1", port: int = 8080, fps: float = 30.0,
          verbose: bool = False) -> tuple[viser.ViserServer, Dashboard]:
    """Start a viser server and the dashboard on ``core`` (the core is not started here)."""
    server = viser.ViserServer(host=host, port=port, verbose=verbose)
    dash = Dashboard(core, server, fps=fps).start()
    return server, dash
