"""Every table in docs/ (and the README) comes from a committed command or script that a test runs at a tiny size.

These checks keep the part of that rule a test can see: no page cites a script outside the
repository (a scratch script such as ``/tmp/.../x.py``), every study or benchmark script a page names
exists, and every one of them is run by some test (``tests/test_studies.py``,
``tests/test_benchmarks.py``). Which script makes which table is listed in
``docs/studies/README.md``.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
SCRIPT = re.compile(r"\b((?:docs/studies|benchmarks)/[A-Za-z0-9_]+\.py)\b")


def cited_scripts():
    found = {}
    for page in PAGES:
        for path in SCRIPT.findall(page.read_text()):
            found.setdefault(path, page.relative_to(ROOT))
    return found


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_page_cites_a_scratch_script(page):
    scratch = re.findall(r"/tmp/\S*?\.py\b", page.read_text())
    assert not scratch, f"{page.relative_to(ROOT)} cites scripts under /tmp: {scratch}"


def test_every_cited_script_exists():
    missing = {path: str(page) for path, page in cited_scripts().items() if not (ROOT / path).is_file()}
    assert not missing, f"pages cite scripts that are not in the repository: {missing}"


def test_every_cited_script_is_run_by_a_test():
    tests = "\n".join(p.read_text() for p in (ROOT / "tests").glob("test_*.py") if p.name != Path(__file__).name)
    cited = set(cited_scripts()) | {f"docs/studies/{p.name}" for p in (ROOT / "docs" / "studies").glob("*.py")
                                    if p.name != "common.py"}
    unrun = sorted(path for path in cited if f'"{Path(path).stem}"' not in tests)
    assert not unrun, f"no test runs these scripts: {unrun}"
