"""Editing a world: pure edit functions on immutable :class:`World` data, and an undoable editor.

Two layers:

* **Edit functions** (``add_rectangle(world, ...)``, ``move(world, ...)``, ...) take a world and
  return a new, checked world, or raise :class:`WorldError` saying why the edit is refused. They
  never change their input (a :class:`World` is frozen), so a viewer can preview an edit, e.g.
  a drag in progress, by calling them without touching the editor's history.
* :class:`WorldEditor` holds the current world and undo/redo stacks of worlds. Each method runs
  the edit function and, if it succeeds, makes the result current; if it raises, the editor is
  unchanged. The editor therefore never holds an invalid world.

The checks are those of world files (:mod:`worlds.validate`), run incrementally: the changed
entity, and, when a solid is added or moved, every target and the start against it. A saved
world loads back equal (``loads_world(dumps_world(w)) == w``).

Entities keep their file order; a new entity is appended (it is drawn last, i.e. on top), and
deleting one shifts the indices of those after it.

Also here: :class:`PolygonDraft` (click-by-click polygon drawing) and :func:`rect_from_drag`.
See ``docs/world-editing.md``.
"""

from __future__ import annotations

import math
import numbers
import re
from contextlib import contextmanager
from dataclasses import replace
from typing import Any, Iterable, Sequence

from shapely.geometry import MultiPoint, Point, Polygon
from shapely.validation import explain_validity

from worlds.errors import WorldError
from worlds.load import dumps_world, loads_world, save_world
from worlds.model import (SOLID_KINDS, TARGET_KIND, Entity, Respawn, World, point_geometry,
                          polygon_geometry)
from worlds.validate import START_CLEARANCE, check_entity, check_start, check_world

#: The source named in errors about a world that has none (a new world, or the default).
EDITOR_SOURCE = "editor"
#: How many edits :class:`WorldEditor` can undo by default.
DEFAULT_HISTORY = 500
#: Default distance (d.u.) within which a click on a polygon draft's first vertex closes it.
DEFAULT_SNAP = 10.0

Point2 = tuple[float, float]

_RESPAWN_WORDS = ("all-captured", "never")


# --------------------------------------------------------------------------------------------
# Small helpers


def _source(world: World | None) -> str:
    if world is None:
        return EDITOR_SOURCE
    return world.source if world.source and world.source != "<memory>" else EDITOR_SOURCE


def _fail(world: World | None, place: str, problem: str) -> WorldError:
    return WorldError(_source(world), place, problem)


@contextmanager
def _named(world: World):
    """Re-raise a validator's WorldError under the editor's source name (``world.source`` or "editor")."""
    try:
        yield
    except WorldError as exc:
        source = _source(world)
        if exc.source == source:
            raise
        raise WorldError(source, exc.place, exc.problem) from None


def _number(world: World | None, value: Any, place: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(world, place, f"{what} must be a number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise _fail(world, place, f"{what} must be a finite number, got {value}")
    return value


def _point(world: World | None, p: Any, place: str, what: str) -> Point2:
    try:
        x, y = p
    except (TypeError, ValueError):
        raise _fail(world, place, f"{what} must be an (x, y) pair, got {p!r}") from None
    return _number(world, x, place, f"{what} x"), _number(world, y, place, f"{what} y")


def _fmt(x: float, y: float) -> str:
    return f"({x:g}, {y:g})"


def _fmt_bounds(bounds: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in bounds) + "]"


def _index(world: World, index: Any) -> int:
    n = len(world.entities)
    if isinstance(index, bool) or not isinstance(index, numbers.Integral) or not 0 <= int(index) < n:
        raise _fail(world, "entities", f"no entity {index!r}: the world has {n} (indices 0..{n - 1})"
                    if n else f"no entity {index!r}: the world has none")
    return int(index)


def _solid_kind(world: World, kind: str, place: str, shape_name: str) -> str:
    if kind not in SOLID_KINDS:
        raise _fail(world, place, f"a {shape_name} is a {' or '.join(SOLID_KINDS)}, not {kind!r}"
                    + ("; add targets with add_target" if kind == TARGET_KIND else ""))
    return kind


def _name(world: World, name: Any, place: str) -> str | None:
    if name is not None and not isinstance(name, str):
        raise _fail(world, place, f"a name must be a string, got {type(name).__name__}")
    return name


def _shift(coords: Any, dx: float, dy: float) -> Any:
    """Translate GeoJSON coordinates (a position or nested lists of positions)."""
    if coords and isinstance(coords[0], float):
        return (coords[0] + dx, coords[1] + dy)
    return tuple(_shift(c, dx, dy) for c in coords)


def _validity_problem(polygon: Polygon) -> str:
    """``explain_validity`` as a plain sentence: ``Self-intersection[1 2]`` -> ``self-intersection at (1, 2)``."""
    text = explain_validity(polygon)
    match = re.match(r"\s*(.*?)\s*\[\s*(\S+)\s+(\S+)\s*\]\s*$", text)
    if match:
        reason, x, y = match.groups()
        try:
            return f"{reason.lower()} at {_fmt(float(x), float(y))}"
        except ValueError:
            pass
    return text.lower()


# --------------------------------------------------------------------------------------------
# Checks of a candidate world (one changed entity)


def _check_solid(world: World, index: int) -> None:
    """A new or moved solid: its own geometry and bounds, then every target and the start against it."""
    check_entity(world, index)
    entity = world.entities[index]
    place = f"entities[{index}]"
    geom = entity.shape()
    for j, other in enumerate(world.entities):
        if other.kind == TARGET_KIND and geom.intersects(other.footprint()):
            x, y = other.geometry["coordinates"]
            raise _fail(world, place, f"{entity.kind} would overlap the target entities[{j}] at {_fmt(x, y)}")
    x, y, _ = world.start_pose
    if geom.distance(Point(x, y)) < START_CLEARANCE:
        raise _fail(world, place, f"{entity.kind} would cover the start {_fmt(x, y)} "
                                  f"(the start needs {START_CLEARANCE:g} d.u. clearance from every solid)")


def _check_target(world: World, index: int) -> None:
    entity = world.entities[index]
    x, y = entity.geometry["coordinates"]
    centre = Point(x, y)
    for j, other in enumerate(world.entities):
        if other.is_solid and other.shape().covers(centre):
            raise _fail(world, f"entities[{index}]", f"target at {_fmt(x, y)} is inside the {other.kind} entities[{j}]")
    check_entity(world, index)


def _check_changed(world: World, index: int) -> World:
    with _named(world):
        if world.entities[index].kind == TARGET_KIND:
            _check_target(world, index)
        else:
            _check_solid(world, index)
    return world


def _with_entity(world: World, entity: Entity) -> World:
    candidate = replace(world, entities=world.entities + (entity,))
    return _check_changed(candidate, len(world.entities))


# --------------------------------------------------------------------------------------------
# Pure geometry helpers for the UI


def rect_from_drag(p0: Sequence[float], p1: Sequence[float]) -> tuple[float, float, float, float]:
    """The rectangle spanned by two corners, in either order, as ``(xmin, ymin, xmax, ymax)``."""
    (x0, y0), (x1, y1) = _point(None, p0, "rectangle", "corner"), _point(None, p1, "rectangle", "corner")
    return (min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))


class PolygonDraft:
    """A polygon being drawn click by click.

    Clicking within ``snap`` of the first vertex, once there are at least three vertices, closes
    the polygon. A click on exactly the last vertex (a double click) is ignored, and so is a click
    near the first vertex while there are fewer than three. The draft only collects vertices;
    :meth:`WorldEditor.add_polygon` checks the shape.

    Args:
        snap: distance (d.u.) within which a click on the first vertex closes the polygon.
    """

    def __init__(self, *, snap: float = DEFAULT_SNAP):
        self.snap = _number(None, snap, "polygon draft", "snap distance")
        if self.snap < 0:
            raise _fail(None, "polygon draft", f"snap distance must not be negative, got {self.snap:g}")
        self._vertices: list[Point2] = []
        self._closed = False

    @property
    def vertices(self) -> tuple[Point2, ...]:
        return tuple(self._vertices)

    @property
    def closed(self) -> bool:
        return self._closed

    def add_vertex(self, x: float, y: float) -> bool:
        """Add a clicked vertex; return whether this click closed the polygon."""
        if self._closed:
            raise _fail(None, "polygon draft", "the polygon is already closed; finish it or clear the draft")
        p = _point(None, (x, y), "polygon draft", "vertex")
        if self._vertices:
            fx, fy = self._vertices[0]
            if math.hypot(p[0] - fx, p[1] - fy) <= self.snap:
                if len(self._vertices) >= 3:
                    self._closed = True
                    return True
                return False
            if p == self._vertices[-1]:
                return False
        self._vertices.append(p)
        return False

    def undo_vertex(self) -> None:
        """Remove the last vertex (and reopen a closed draft)."""
        if self._closed:
            self._closed = False
        elif self._vertices:
            self._vertices.pop()

    def clear(self) -> None:
        self._vertices.clear()
        self._closed = False

    def finish(self) -> tuple[Point2, ...]:
        """The vertices (at least three), closed or not; the draft is cleared."""
        if len(self._vertices) < 3:
            raise _fail(None, "polygon draft", f"a polygon needs at least 3 vertices, the draft has {len(self._vertices)}")
        out = tuple(self._vertices)
        self.clear()
        return out


# --------------------------------------------------------------------------------------------
# Edit functions: World -> World (checked) or WorldError


def new_world(width: float, height: float, *, name: str = "untitled", source: str = EDITOR_SOURCE) -> World:
    """An empty world with bounds ``(0, 0, width, height)`` and the start in the middle, heading 0."""
    width = _number(None, width, "bounds", "width")
    height = _number(None, height, "bounds", "height")
    least = 2 * START_CLEARANCE
    if width <= least or height <= least:
        raise WorldError(source, "bounds", f"a world must be wider and taller than {least:g} d.u. "
                                           f"(room for the start), got {width:g} x {height:g}")
    if not isinstance(name, str):
        raise WorldError(source, "name", f"a name must be a string, got {type(name).__name__}")
    world = World(name=name, bounds=(0.0, 0.0, width, height), start_pose=(width / 2, height / 2, 0.0),
                  respawn="all-captured", entities=(), description="", source=source)
    return check_world(world)


def add_rectangle(world: World, corner_a: Sequence[float], corner_b: Sequence[float], *,
                  kind: str = "obstacle", name: str | None = None) -> World:
    """Append an axis-aligned rectangle given by two opposite corners (in any order)."""
    place = f"entities[{len(world.entities)}]"
    _solid_kind(world, kind, f"{place}.kind", "rectangle")
    a = _point(world, corner_a, f"{place}.geometry", "corner")
    b = _point(world, corner_b, f"{place}.geometry", "corner")
    xmin, ymin, xmax, ymax = rect_from_drag(a, b)
    if xmax - xmin <= 0 or ymax - ymin <= 0:
        raise _fail(world, f"{place}.geometry", f"degenerate rectangle: corners {_fmt(*a)} and {_fmt(*b)} "
                                                f"give zero {'width' if xmax == xmin else 'height'}")
    ring = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
    entity = Entity(kind=kind, geometry=polygon_geometry(ring), name=_name(world, name, f"{place}.name"))
    return _with_entity(world, entity)


def add_polygon(world: World, vertices: Iterable[Sequence[float]], *, kind: str = "obstacle",
                name: str | None = None) -> World:
    """Append a polygon from its vertices (the ring is closed for you; repeated clicks are dropped)."""
    place = f"entities[{len(world.entities)}]"
    _solid_kind(world, kind, f"{place}.kind", "polygon")
    ring: list[Point2] = []
    for p in vertices:
        q = _point(world, p, f"{place}.geometry", "vertex")
        if not ring or q != ring[-1]:
            ring.append(q)
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring.pop()
    distinct = len(set(ring))
    if distinct < 3:
        raise _fail(world, f"{place}.geometry", f"a polygon needs at least 3 distinct vertices, got {distinct}")
    if MultiPoint(ring).convex_hull.area <= 0:
        raise _fail(world, f"{place}.geometry", "degenerate polygon: its vertices are collinear (zero area)")
    polygon = Polygon(ring)
    if not polygon.is_valid:
        raise _fail(world, f"{place}.geometry", f"self-intersecting polygon: {_validity_problem(polygon)}")
    if polygon.area <= 0:
        raise _fail(world, f"{place}.geometry", "degenerate polygon (zero area)")
    entity = Entity(kind=kind, geometry=polygon_geometry(ring), name=_name(world, name, f"{place}.name"))
    return _with_entity(world, entity)


def add_target(world: World, x: float, y: float, radius: float, *, name: str | None = None) -> World:
    """Append a target disc centred at ``(x, y)``."""
    place = f"entities[{len(world.entities)}]"
    x = _number(world, x, f"{place}.geometry", "target x")
    y = _number(world, y, f"{place}.geometry", "target y")
    radius = _number(world, radius, f"{place}.radius", "radius")
    if radius <= 0:
        raise _fail(world, f"{place}.radius", f"radius must be positive, got {radius:g}")
    entity = Entity(kind=TARGET_KIND, geometry=point_geometry(x, y), radius=radius,
                    name=_name(world, name, f"{place}.name"))
    return _with_entity(world, entity)


def set_start(world: World, x: float, y: float, heading_deg: float | None = None) -> World:
    """Move the start to ``(x, y)``; set its heading (degrees, counter-clockwise from +x) unless None."""
    x = _number(world, x, "start.pose", "start x")
    y = _number(world, y, "start.pose", "start y")
    heading = world.start_pose[2] if heading_deg is None else _number(world, heading_deg, "start.pose", "heading")
    candidate = replace(world, start_pose=(x, y, heading))
    with _named(world):
        check_start(candidate)
    return candidate


def move(world: World, index: int, dx: float, dy: float) -> World:
    """Translate entity ``index`` by ``(dx, dy)``."""
    index = _index(world, index)
    dx = _number(world, dx, f"entities[{index}]", "dx")
    dy = _number(world, dy, f"entities[{index}]", "dy")
    if dx == 0 and dy == 0:
        return world
    entity = world.entities[index]
    geometry = {"type": entity.geometry["type"], "coordinates": _shift(entity.geometry["coordinates"], dx, dy)}
    entities = list(world.entities)
    entities[index] = replace(entity, geometry=geometry)
    return _check_changed(replace(world, entities=tuple(entities)), index)


def delete(world: World, index: int) -> World:
    """Remove entity ``index`` (later entities move down one index). Removing never invalidates a world."""
    index = _index(world, index)
    return replace(world, entities=world.entities[:index] + world.entities[index + 1:])


def resize_bounds(world: World, xmin: float, ymin: float, xmax: float, ymax: float) -> World:
    """Change the bounds; refused if an entity or the start's clearance would fall outside."""
    bounds = tuple(_number(world, v, "bounds", n) for v, n in zip((xmin, ymin, xmax, ymax), ("xmin", "ymin", "xmax", "ymax")))
    if not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
        raise _fail(world, "bounds", f"expected xmin < xmax and ymin < ymax, got {_fmt_bounds(bounds)}")
    candidate = replace(world, bounds=bounds)
    box = candidate.bounds_box()
    for i, entity in enumerate(world.entities):
        if not box.covers(entity.footprint()):
            raise _fail(world, "bounds", f"the {entity.kind} entities[{i}] would fall outside the new bounds {_fmt_bounds(bounds)}")
    x, y, _ = world.start_pose
    start = Point(x, y)
    if not box.contains(start) or box.exterior.distance(start) < START_CLEARANCE:
        raise _fail(world, "bounds", f"the start {_fmt(x, y)} would be outside the new bounds {_fmt_bounds(bounds)} "
                                     f"or closer than {START_CLEARANCE:g} to the outer wall")
    return candidate


def rename(world: World, name: str) -> World:
    """Set the world's name (a non-empty string)."""
    if not isinstance(name, str) or not name.strip():
        raise _fail(world, "name", f"a world's name must be a non-empty string, got {name!r}")
    return replace(world, name=name)


def set_description(world: World, description: str) -> World:
    if not isinstance(description, str):
        raise _fail(world, "description", f"a description must be a string, got {type(description).__name__}")
    return replace(world, description=description)


def set_respawn(world: World, respawn: Respawn | Sequence[int]) -> World:
    """``"all-captured"``, ``"never"``, or ``(low, high)``: respawn after a delay of low..high steps."""
    if isinstance(respawn, str):
        if respawn not in _RESPAWN_WORDS:
            raise _fail(world, "targets.respawn", f"expected 'all-captured', 'never' or (low, high), got {respawn!r}")
        value: Respawn = respawn
    else:
        try:
            low, high = respawn
        except (TypeError, ValueError):
            raise _fail(world, "targets.respawn", f"expected 'all-captured', 'never' or (low, high), got {respawn!r}") from None
        ok = all(not isinstance(v, bool) and isinstance(v, numbers.Real) and math.isfinite(v) and v == int(v)
                 for v in (low, high))
        if not ok or not 1 <= low <= high:
            raise _fail(world, "targets.respawn", f"expected whole step counts 1 <= low <= high, got {respawn!r}")
        value = (int(low), int(high))
    return replace(world, respawn=value)


def entity_at(world: World, x: float, y: float, *, tolerance: float = 0.0) -> int | None:
    """The index of the topmost (last) entity at ``(x, y)``, or None.

    A target is hit inside its disc, a solid inside its polygon or on its edge; ``tolerance``
    (d.u.) widens both, for clicks near an edge.
    """
    p = Point(float(x), float(y))
    for i in range(len(world.entities) - 1, -1, -1):
        entity = world.entities[i]
        if entity.kind == TARGET_KIND:
            cx, cy = entity.geometry["coordinates"]
            if math.hypot(x - cx, y - cy) <= entity.radius + tolerance:
                return i
        elif entity.shape().distance(p) <= tolerance:
            return i
    return None


def start_at(world: World, x: float, y: float, *, tolerance: float = START_CLEARANCE) -> bool:
    """Whether ``(x, y)`` is within ``tolerance`` of the start position (to pick the start up)."""
    sx, sy, _ = world.start_pose
    return math.hypot(x - sx, y - sy) <= tolerance


# --------------------------------------------------------------------------------------------
# The editor: current world + undo/redo


class WorldEditor:
    """The current world of an edit session, with undo and redo.

    Every editing method returns the new current world, or raises :class:`WorldError` and
    leaves the editor unchanged. An edit that changes nothing (a zero move) is not recorded.
    A new edit clears the redo stack.

    Args:
        world: the world to start from (checked); a new 1000 x 1000 world if None.
        history: how many edits can be undone (older ones are forgotten).
    """

    def __init__(self, world: World | None = None, *, history: int = DEFAULT_HISTORY):
        if world is None:
            world = new_world(1000, 1000)
        with _named(world):
            self._world = check_world(world)
        self._history = max(1, int(history))
        self._undo: list[tuple[str, World]] = []
        self._redo: list[tuple[str, World]] = []
        self._revision = 0

    @classmethod
    def from_json(cls, text: str | bytes, source: str = EDITOR_SOURCE, **kwargs: Any) -> "WorldEditor":
        return cls(loads_world(text, source), **kwargs)

    # -- state -------------------------------------------------------------------------------

    @property
    def world(self) -> World:
        return self._world

    @property
    def revision(self) -> int:
        """Increases on every change of the current world (edits, undo, redo): redraw when it moves."""
        return self._revision

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    @property
    def undo_label(self) -> str | None:
        """What :meth:`undo` would undo, e.g. ``"add obstacle"``."""
        return self._undo[-1][0] if self._undo else None

    @property
    def redo_label(self) -> str | None:
        return self._redo[-1][0] if self._redo else None

    def _commit(self, world: World, label: str) -> World:
        if world == self._world and world.source == self._world.source:
            return self._world
        self._undo.append((label, self._world))
        del self._undo[:-self._history]
        self._redo.clear()
        self._world = world
        self._revision += 1
        return world

    def undo(self) -> World:
        if not self._undo:
            raise _fail(self._world, "undo", "nothing to undo")
        label, previous = self._undo.pop()
        self._redo.append((label, self._world))
        self._world = previous
        self._revision += 1
        return previous

    def redo(self) -> World:
        if not self._redo:
            raise _fail(self._world, "redo", "nothing to redo")
        label, following = self._redo.pop()
        self._undo.append((label, self._world))
        self._world = following
        self._revision += 1
        return following

    # -- edits -------------------------------------------------------------------------------

    def new(self, width: float, height: float, *, name: str = "untitled") -> World:
        """Replace the world with an empty one (undoable)."""
        return self._commit(new_world(width, height, name=name), "new world")

    def load(self, world: World) -> World:
        """Replace the world with another, checked one (undoable)."""
        with _named(world):
            check_world(world)
        return self._commit(world, "open world")

    def add_rectangle(self, corner_a: Sequence[float], corner_b: Sequence[float], *,
                      kind: str = "obstacle", name: str | None = None) -> World:
        return self._commit(add_rectangle(self._world, corner_a, corner_b, kind=kind, name=name), f"add {kind}")

    def add_polygon(self, vertices: Iterable[Sequence[float]], *, kind: str = "obstacle",
                    name: str | None = None) -> World:
        return self._commit(add_polygon(self._world, vertices, kind=kind, name=name), f"add {kind}")

    def add_target(self, x: float, y: float, radius: float, *, name: str | None = None) -> World:
        return self._commit(add_target(self._world, x, y, radius, name=name), "add target")

    def set_start(self, x: float, y: float, heading_deg: float | None = None) -> World:
        return self._commit(set_start(self._world, x, y, heading_deg), "set start")

    def move(self, index: int, dx: float, dy: float) -> World:
        return self._commit(move(self._world, index, dx, dy), f"move entities[{index}]")

    def delete(self, index: int) -> World:
        return self._commit(delete(self._world, index), f"delete entities[{index}]")

    def resize_bounds(self, xmin: float, ymin: float, xmax: float, ymax: float) -> World:
        return self._commit(resize_bounds(self._world, xmin, ymin, xmax, ymax), "resize bounds")

    def rename(self, name: str) -> World:
        return self._commit(rename(self._world, name), "rename")

    def set_description(self, description: str) -> World:
        return self._commit(set_description(self._world, description), "set description")

    def set_respawn(self, respawn: Respawn | Sequence[int]) -> World:
        return self._commit(set_respawn(self._world, respawn), "set respawn")

    # -- queries and saving ------------------------------------------------------------------

    def entity_at(self, x: float, y: float, *, tolerance: float = 0.0) -> int | None:
        return entity_at(self._world, x, y, tolerance=tolerance)

    def start_at(self, x: float, y: float, *, tolerance: float = START_CLEARANCE) -> bool:
        return start_at(self._world, x, y, tolerance=tolerance)

    def to_json(self) -> str:
        """The world as world-file JSON text (loads back equal; ``recna check-world`` accepts it)."""
        return dumps_world(self._world)

    def save(self, path) -> Any:
        """Write the world file atomically; returns the path written."""
        return save_world(self._world, path)


__all__ = ["DEFAULT_HISTORY", "DEFAULT_SNAP", "EDITOR_SOURCE", "PolygonDraft", "WorldEditor", "add_polygon",
           "add_rectangle", "add_target", "delete", "entity_at", "move", "new_world", "rect_from_drag", "rename",
           "resize_bounds", "set_description", "set_respawn", "set_start", "start_at"]
