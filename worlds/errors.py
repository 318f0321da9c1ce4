"""The error types for bad input files."""


class BadFileError(ValueError):
    """A file that is refused: missing, not a regular file, over a limit, corrupt, foreign or
    inconsistent. Every loader's error (worlds, teachers, demonstrations, models, controllers)
    is one, so a command reports any of them the same way: one line, exit status 2."""


class WorldError(BadFileError):
    """A world file or world data is invalid.

    The message always reads ``<source>: <place>: <problem>``, e.g.
    ``my.json: entities[3].geometry: polygon is self-intersecting at (10, 20)``.
    """

    def __init__(self, source: str, place: str, problem: str):
        self.source, self.place, self.problem = source, place, problem
        super().__init__(f"{source}: {place}: {problem}" if place else f"{source}: {problem}")
