"""Sphinx configuration: the API reference from the numpydoc docstrings, the pages in this folder
(MyST Markdown) and the notebooks in ``notebooks/`` (linked here as ``docs/notebooks``), executed at
build time so that they render with their output.

Build (CI does this with warnings as errors)::

    sphinx-build -W --keep-going -b html docs build/html
"""

import importlib
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The reference and the notebooks describe the sources they are built from, not an installed copy:
# autodoc imports from ROOT, and the notebook kernels (subprocesses) inherit PYTHONPATH.
sys.path.insert(0, str(ROOT))
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))

import airship_casadi  # noqa: E402

project = "airship_casadi"
author = "airship_casadi developers"
copyright = "airship_casadi developers"
version = release = airship_casadi.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
]

exclude_patterns = ["_build", "**.ipynb_checkpoints"]
html_theme = "furo"
html_title = f"airship_casadi {release}"

# --- autodoc and numpydoc
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"  # the numpydoc sections carry types, units and frames
autodoc_preserve_defaults = True
numpydoc_show_class_members = False  # members are documented in place by autodoc

# --- MyST pages and notebooks
myst_heading_anchors = 3
nb_execution_mode = "force"  # notebooks are stored without outputs
# Each executed copy is kept in jupyter_execute/notebooks/ beside the output folder: .ci/run
# passes that folder to the tests, which check its numbers instead of executing the notebooks
# again (tests/notebooks.py).
nb_execution_in_temp = True  # they write their figures and files to the working directory
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_render_markdown_format = "myst"  # Markdown outputs (tables) rendered as the pages are


# --- links to names documented elsewhere
# Docstrings name objects as their module sees them (``:class:`SolverError``` in simulation,
# ``:class:`AirshipParams``` in the package), but each is documented once, where it is defined.
# A Python reference Sphinx cannot resolve links to the one documented object it names: the same
# object reached through imports, else the one documented name that ends with it.


def _lookup(dotted: str):
    """The object that ``dotted`` (``module.attr.attr``) names, or None."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr, None)
        return obj
    return None


def _documented_as(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target, module, cls = node["reftarget"], node.get("py:module"), node.get("py:class")
    scopes = [module, module and cls and f"{module}.{cls}"]
    domain = env.get_domain("py")
    same_name = [n for n in domain.objects if n.endswith("." + target.rsplit(".", 1)[-1])]
    found = []
    for name in [target] + [f"{scope}.{target}" for scope in scopes if scope]:
        obj = _lookup(name)
        found += [n for n in same_name if obj is not None and _lookup(n) is obj and n not in found]
    found = found or [n for n in same_name if n.endswith("." + target)]
    if len(found) != 1:
        return None
    return domain.resolve_xref(env, node["refdoc"], app.builder, "obj", found[0], node, contnode)


def setup(app):
    app.connect("missing-reference", _documented_as)
