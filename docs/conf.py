"""Sphinx configuration of the torchrl_tawm site.

Build it (warnings are errors)::

    pip install -e ".[docs]" && sphinx-build -W -b html docs docs/_build/html

The Markdown pages are read by myst-parser, the tutorials in ``docs/tutorials/`` are
sphinx-gallery scripts executed at build time (their pages, notebooks and downloads go to
``docs/tutorials_gen/``), and the API pages in ``docs/api/`` are autosummary tables whose
per-object pages are generated into ``docs/api/generated/``.

Links to TorchRL, tensordict, PyTorch, Gymnasium and Python need those projects'
``objects.inv``. ``TAWM_DOCS_INTERSPHINX`` says where they come from:

- ``local`` (the default, which builds offline): ``docs/_intersphinx/<name>.inv`` for each
  project whose file is there (download one with ``curl -o docs/_intersphinx/torchrl.inv
  https://docs.pytorch.org/rl/stable/objects.inv``); a project without one is left out of
  the mapping, and the build prints which, so a reference to it renders as code without
  a link (Sphinx only warns about unresolved references with ``-n``);
- ``online``: every project's inventory from its site (a failed download is a warning, so
  ``-W`` then needs the network).
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # the package and the examples' recipe, from this checkout

import torchrl_tawm  # noqa: E402

project = "torchrl_tawm"
author = "torchrl_tawm developers"
copyright = "torchrl_tawm developers"
release = version = torchrl_tawm.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_intersphinx", "tutorials/README.rst", "**.ipynb_checkpoints"]
templates_path = ["_templates"]

# --- Markdown -------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3  # [text](page.md#a-section) links to a section of another page

# --- API ------------------------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
autodoc_preserve_defaults = True
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False

# --- Tutorials ------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "tutorials",
    "gallery_dirs": "tutorials_gen",
    "filename_pattern": r"\.py$",  # execute every tutorial, not only plot_*.py
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "abort_on_example_error": False,  # run them all, then fail the build naming each
    "reference_url": {"torchrl_tawm": None},
}

# --- Links to other projects ----------------------------------------------------------------
INTERSPHINX_SITES = {
    "python": "https://docs.python.org/3/",
    "torch": "https://docs.pytorch.org/docs/stable/",
    "torchrl": "https://docs.pytorch.org/rl/stable/",
    "tensordict": "https://docs.pytorch.org/tensordict/stable/",
    "gymnasium": "https://gymnasium.farama.org/",
}
INTERSPHINX_DIR = DOCS / "_intersphinx"


def _intersphinx_mapping(mode: str) -> dict[str, tuple[str, str | None]]:
    if mode == "online":
        return {name: (url, None) for name, url in INTERSPHINX_SITES.items()}
    if mode != "local":
        raise ValueError(
            f"TAWM_DOCS_INTERSPHINX must be 'local' or 'online', got {mode!r}; 'local' reads "
            f"{INTERSPHINX_DIR}/<name>.inv, 'online' downloads each project's objects.inv."
        )
    mapping, missing = {}, []
    for name, url in INTERSPHINX_SITES.items():
        inventory = INTERSPHINX_DIR / f"{name}.inv"
        if inventory.is_file():
            mapping[name] = (url, str(inventory))
        else:
            missing.append(name)
    if missing:
        print(
            f"intersphinx: no local inventory for {', '.join(missing)} in {INTERSPHINX_DIR}; "
            "references to them render without links (TAWM_DOCS_INTERSPHINX=online fetches "
            "them)."
        )
    return mapping


intersphinx_mapping = _intersphinx_mapping(os.environ.get("TAWM_DOCS_INTERSPHINX", "local"))

# --- Theme ----------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"torchrl_tawm {release}"
html_static_path: list[str] = []

# --- Every public name has a page -----------------------------------------------------------
#: The modules whose ``__all__`` the API pages must list in full.
API_MODULES = (
    "torchrl_tawm",
    "torchrl_tawm.adapters",
    "torchrl_tawm.simulators",
    "torchrl_tawm.dt",
    "torchrl_tawm.integrators",
    "torchrl_tawm.layers",
    "torchrl_tawm.evaluation",
    "torchrl_tawm.records",
    "torchrl_tawm.report",
    "torchrl_tawm.claims",
    "torchrl_tawm.stats",
    "torchrl_tawm.envs.pde",
    "torchrl_tawm.envs.metaworld",
    "torchrl_tawm.envs.dmc",
    "torchrl_tawm.envs.gym",
)


def _documented_names() -> set[str]:
    """The ``module.name`` entries of the autosummary tables under ``docs/api/``."""
    names = set()
    for page in (DOCS / "api").glob("*.rst"):
        module = None
        for line in page.read_text().splitlines():
            current = re.match(r"\.\. currentmodule:: (\S+)", line)
            if current:
                module = current.group(1)
            entry = re.match(r"\s{3,}~?([A-Za-z_][\w.]*)$", line)
            if entry and module is not None:
                names.add(f"{module}.{entry.group(1)}")
    return names


def _check_api_pages(app) -> None:
    """Fail the build (a warning, an error under ``-W``) for a public name without a page.

    A name is documented where it is public first: a name of ``torchrl_tawm.__all__``
    on the package's page, the rest of each module's ``__all__`` on the module's page.
    """
    from sphinx.util import logging

    logger = logging.getLogger("torchrl_tawm.docs")
    documented = _documented_names()
    top = set(torchrl_tawm.__all__)
    for module_name in API_MODULES:
        module = importlib.import_module(module_name)
        for name in module.__all__:
            if module_name != "torchrl_tawm" and name in top:
                expected = f"torchrl_tawm.{name}"
            else:
                expected = f"{module_name}.{name}"
            if expected not in documented:
                logger.warning(
                    f"{module_name}.__all__ has {name!r}, but no page under docs/api/ lists "
                    f"{expected!r}: add it to the module's autosummary table."
                )


def _defining_comment(name: str, obj) -> list[str] | None:
    """The ``#:`` comment above ``obj``'s assignment in the package module that defines it."""
    from sphinx.pycode import ModuleAnalyzer

    short = name.rpartition(".")[2]
    for module_name, module in sorted(sys.modules.items()):
        if not module_name.startswith("torchrl_tawm") or getattr(module, short, None) is not obj:
            continue
        try:
            comments = ModuleAnalyzer.for_module(module_name).find_attr_docs()
        except Exception:  # a module without source: not the one that assigns it
            continue
        if ("", short) in comments:
            return list(comments[("", short)])
    return None


def _constant_docstring(app, what, name, obj, options, lines) -> None:
    """A re-exported constant's ``#:`` comment, where autodoc found only its type's docstring.

    autodoc reads ``#:`` comments from the module a name is documented under; for
    ``torchrl_tawm.PRESETS`` that is ``__init__.py``, which only imports it, and autodoc
    falls back to ``dict``'s own docstring.
    """
    if what != "data" or type(obj).__doc__ is None:
        return
    first_line = type(obj).__doc__.strip().splitlines()[0].strip()
    if not lines or lines[0].strip() != first_line:
        return
    comment = _defining_comment(name, obj)
    if comment is not None:
        lines[:] = comment


def setup(app) -> None:
    app.connect("builder-inited", _check_api_pages)
    app.connect("autodoc-process-docstring", _constant_docstring)
