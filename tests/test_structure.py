"""The code's shape: short modules, short functions, and no object reaching into another's privates.

* No module of the packages is over :data:`MAX_MODULE_LINES` lines.
* No function or method is over :data:`MAX_FUNCTION_LINES` lines (decorators and docstring
  included), apart from those in :data:`LONG_FUNCTIONS`: each names why.
* No attribute access ``x._name`` (``_name`` private: one leading underscore, not a dunder) on
  anything but ``self`` or ``cls``, unless ``_name`` is a member of a class defined in the same
  module (a classmethod building an instance, a manager setting its own records' private field:
  the module that defines a private attribute may use it); the few accesses of another
  library's private names that are its documented API are listed in :data:`PRIVATE_ALLOWED`.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("app", "sim", "worlds", "teacher", "reservoir", "recna_files", "benchmarks", "docs/studies")
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 80

#: (module path, function name) -> why it may be longer.
LONG_FUNCTIONS: dict[tuple[str, str], str] = {}
# No compiled kernel is listed: inasy_step is six stage functions, run_steps a few helpers.

#: (module path, attribute): another library's private name that is its documented API.
PRIVATE_ALLOWED: set[tuple[str, str]] = {
    ("app/experiments/executors.py", "_exit"),  # os._exit: leave a forked worker without cleanup
    # viser (pinned 1.1.1) has no public hook for checking every client message on the server:
    # the lab's gate wraps its message handler and looks controls up in its tables.
    *{("app/lab/dashboard.py", name) for name in ("_gui_input_handle_from_uuid", "_connected_clients", "_impl",
                                                   "_websock_server", "_handle_incoming_message")},
}


def _sources():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if ".venv" in path.parts or "__pycache__" in path.parts:
                continue
            yield path.relative_to(ROOT).as_posix(), path.read_text("utf-8")


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def class_members(tree: ast.AST) -> set[str]:
    """Every name a class of this module defines: methods, class attributes, ``self.x = ...``."""
    names = set()
    for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
        for node in ast.walk(cls):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                names.add(node.name)
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                names.add(node.target.id)
            elif isinstance(node, ast.Assign):
                names.update(t.id for t in node.targets if isinstance(t, ast.Name))
            elif (isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store)
                  and isinstance(node.value, ast.Name) and node.value.id == "self"):
                names.add(node.attr)
    return names


def foreign_private_accesses(source: str) -> list[tuple[int, str, str]]:
    """``(line, attribute, expression)`` of each ``x._name`` access of a module that the module
    docstring's rule forbids."""
    tree = ast.parse(source)
    own = class_members(tree)
    out = []
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and _is_private(node.attr)):
            continue
        if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
            continue
        if node.attr not in own:
            out.append((node.lineno, node.attr, ast.unparse(node)))
    return sorted(out)


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> dict[str, int]:
    """name -> lines of every function (or method) longer than ``limit``, decorators included."""
    out = {}
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            if (n := node.end_lineno - first + 1) > limit:
                out[node.name] = n
    return out


def test_the_private_access_check_finds_a_foreign_private():
    source = ("class A:\n    def __init__(self):\n        self._mine = 1\n"
              "    @classmethod\n    def make(cls):\n        a = cls.__new__(cls)\n        a._mine = 2\n"
              "def f(b, c):\n    return b._theirs + c._mine + b.__class__.__name__.__len__()\n")
    assert foreign_private_accesses(source) == [(9, "_theirs", "b._theirs")]


def test_the_length_checks_measure_what_they_say():
    source = "@decorator\ndef f():\n" + "    x = 1\n" * 80 + "def g():\n    return 1\n"
    assert long_functions(source) == {"f": 82}
    assert long_functions(source, limit=82) == {}


def test_no_module_reaches_into_another_class_private_attributes():
    found = {path: [f"{line}: {text}" for line, attr, text in hits if (path, attr) not in PRIVATE_ALLOWED]
             for path, source in _sources() if (hits := foreign_private_accesses(source))}
    assert {path: hits for path, hits in found.items() if hits} == {}
    used = {(path, attr) for path, source in _sources() for _, attr, _ in foreign_private_accesses(source)}
    assert PRIVATE_ALLOWED <= used  # every exception is still needed


def test_no_module_is_long():
    long = {path: n for path, source in _sources() if (n := len(source.splitlines())) > MAX_MODULE_LINES}
    assert long == {}


def test_no_function_is_long_but_the_listed_ones():
    found = {}
    for path, source in _sources():
        for name, n in long_functions(source).items():
            if (path, name) not in LONG_FUNCTIONS:
                found[f"{path}:{name}"] = n
    assert found == {}
    listed = {(path, name) for path, source in _sources() for name in long_functions(source)}
    assert set(LONG_FUNCTIONS) >= listed  # the list names no function that is short now


#: module -> classes whose fitting fields must take their defaults from app.controllers.fitting.
FIT_DEFAULT_READERS = {"app/experiments/plan.py": "Plan", "app/experiments/behaviours_study.py": "StudyPlan",
                       "app/lab/work.py": "FitSpec"}
#: class -> fields it sets to its own value on purpose: the behaviours study's labels average 4
#: sensings, not 16, so that the study fits in 10 minutes (StudyPlan's docstring).
OWN_VALUES: dict[str, set[str]] = {}


def test_the_fitting_defaults_are_typed_in_one_place():
    from dataclasses import fields

    from app.controllers.fitting import LAB_FIT, FitDefaults

    names = {f.name for f in fields(FitDefaults)}
    for path, cls_name in FIT_DEFAULT_READERS.items():
        tree = ast.parse((ROOT / path).read_text("utf-8"))
        cls = next(n for n in ast.walk(tree) if isinstance(n, ast.ClassDef) and n.name == cls_name)
        typed = [n.target.id for n in cls.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
                 and n.target.id in names - OWN_VALUES.get(cls_name, set()) and isinstance(n.value, ast.Constant)]
        assert typed == [], (path, cls_name, typed)  # a literal where LAB_FIT's value belongs
    from app.experiments.behaviours_study import StudyPlan
    from app.experiments.plan import Plan
    from app.lab.work import FitSpec

    for plan in (Plan(), StudyPlan(), FitSpec()):
        shared = names & {f.name for f in fields(plan)} - OWN_VALUES.get(type(plan).__name__, set())
        assert shared and all(getattr(plan, n) == getattr(LAB_FIT, n) for n in shared), (plan, shared)
