"""World files: the format, validation, loading and saving, and the built-in worlds E1–E4."""

from worlds.errors import WorldError
from worlds.load import (BUILTIN_NAMES, MAX_FILE_BYTES, dumps_world, load_world, loads_world,
                         parse_world, save_world)
from worlds.model import Entity, World, point_geometry, polygon_geometry
from worlds.validate import START_CLEARANCE, check_world, free_area

__all__ = ["BUILTIN_NAMES", "MAX_FILE_BYTES", "START_CLEARANCE", "Entity", "World", "WorldError",
           "check_world", "dumps_world", "free_area", "load_world", "loads_world", "parse_world",
           "point_geometry", "polygon_geometry", "save_world"]
