"""The API reference has one page per module: a new module gets its page in docs/api/ and a line
in the toctree of docs/api/index.rst (the documentation build itself, in .ci/run, fails on a page
that no toctree lists)."""

import pkgutil
import re
from pathlib import Path

import airship_casadi

API = Path(__file__).resolve().parents[2] / "docs" / "api"


def test_every_module_has_an_api_page_in_the_index():
    modules = {airship_casadi.__name__} | {
        info.name
        for info in pkgutil.walk_packages(airship_casadi.__path__, prefix="airship_casadi.")
        if not info.name.endswith("__main__")
    }
    pages = {p.stem for p in API.glob("*.rst")} - {"index"}
    listed = set(re.findall(r"^   (airship_casadi\S*)$", (API / "index.rst").read_text(), re.M))
    assert modules - pages == set(), "modules without a page in docs/api/"
    assert pages - modules == set(), "pages in docs/api/ for modules that do not exist"
    assert listed == pages
    for name in pages:
        assert f".. automodule:: {name}\n" in (API / f"{name}.rst").read_text()
