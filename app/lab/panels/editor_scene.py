"""The world editor's drawing: the edited world under ``/edit`` (solids, targets, the start pose,
draggable in the Select tool), and its overlay (the selection, the polygon draft, the first
corner of a rectangle). Uses the shared drawing of :mod:`app.lab.scene`."""

from __future__ import annotations

import asyncio

import numpy as np

from app.lab.scene import add_arena, add_solid, add_target, circle, ring_segments, segments, yaw

SELECT = (255, 140, 0)
DRAFT = (200, 40, 160)
START = (90, 90, 90)
ARROW = (230, 60, 40)


class EditorScene:
    """Nodes of one edit session. ``on_drag_end(what, dx, dy, client)`` is called (off viser's
    event loop) when a dragged entity (its index, or ``"start"``) is released."""

    def __init__(self, scene, radius: float, on_drag_end, on_error):
        self.scene = scene
        self.radius = float(radius)
        self.on_drag_end = on_drag_end
        self.on_error = on_error
        self.world_nodes: list = []
        self.overlay_nodes: list = []
        self._drag: dict[str, tuple[float, float]] = {}

    def clear(self) -> None:
        for h in self.world_nodes + self.overlay_nodes:
            try:
                h.remove()
            except Exception:  # a node viser already dropped: nothing left to remove
                pass
        self.world_nodes, self.overlay_nodes = [], []

    def draw_world(self, world, *, draggable: bool) -> None:
        scene = self.scene
        for h in self.world_nodes:
            h.remove()
        nodes = add_arena(scene, "/edit", world.bounds)
        for i, entity in enumerate(world.entities):
            name = f"/edit/entities/{i}"
            if entity.is_solid:
                h, base = add_solid(scene, name, entity), (0.0, 0.0, 0.0)
                if h is None:
                    continue
            else:
                h = add_target(scene, name, entity)
                x, y = entity.geometry["coordinates"]
                base = (float(x), float(y), 1.0)
            if draggable:
                h.on_drag("left")(self._drag_handler(i, h, base))
            nodes.append(h)
        sx, sy, heading = world.start_pose
        r = self.radius
        start = scene.add_frame("/edit/start", show_axes=False, position=(sx, sy, 0.0), wxyz=yaw(heading))
        disc = scene.add_cylinder("/edit/start/disc", radius=r, height=2.0, color=START, position=(0.0, 0.0, 3.0),
                                  opacity=0.6, material="toon3", cast_shadow=False, receive_shadow=False)
        arrow = np.array([[[0, 0, 5], [2.6 * r, 0, 5]], [[2.6 * r, 0, 5], [1.9 * r, 0.6 * r, 5]],
                          [[2.6 * r, 0, 5], [1.9 * r, -0.6 * r, 5]]], dtype=np.float32)
        arrow_h = scene.add_line_segments("/edit/start/arrow", arrow, colors=ARROW, thickness=4.0,
                                          thickness_units="screen")
        if draggable:
            disc.on_drag("left")(self._drag_handler("start", start, (sx, sy, 0.0)))
        self.world_nodes = nodes + [disc, arrow_h, start]

    def draw_overlay(self, world, selection, draft_vertices, corner) -> None:
        scene = self.scene
        for h in self.overlay_nodes:
            h.remove()
        nodes = []
        thick = max(world.bounds[2] - world.bounds[0], world.bounds[3] - world.bounds[1]) / 200
        outline = None
        if selection == "start":
            x, y, _ = world.start_pose
            outline = circle(x, y, self.radius + 6)
        elif isinstance(selection, int) and selection < len(world.entities):
            entity = world.entities[selection]
            if entity.is_solid:
                outline = np.asarray(entity.shape().exterior.coords)
            else:
                x, y = entity.geometry["coordinates"]
                outline = circle(x, y, entity.radius + 4)
        if outline is not None:
            nodes.append(scene.add_line_segments("/edit/selection", ring_segments(outline, 8.0), colors=SELECT,
                                                 thickness=thick, thickness_units="world"))
        verts = list(draft_vertices)
        points = [corner] if corner is not None else verts
        if points:
            pts = np.zeros((len(points), 3), np.float32)
            pts[:, :2] = points
            pts[:, 2] = 9.0
            nodes.append(scene.add_point_cloud("/edit/draft/points", pts, colors=DRAFT, point_size=12.0,
                                               point_shape="circle", precision="float32"))
        if len(verts) >= 2:
            nodes.append(scene.add_line_segments("/edit/draft/edges", segments(np.asarray(verts, float), 9.0),
                                                 colors=DRAFT, thickness=2.5, thickness_units="screen"))
        self.overlay_nodes = nodes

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
                await asyncio.to_thread(self.on_drag_end, what, dx, dy, event.client)
            except Exception as exc:  # told to whoever dragged, never raised into viser's loop
                self.on_error(event.client, exc)
        return on_drag
