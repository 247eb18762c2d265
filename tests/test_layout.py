"""The package's imports flow one way (docs/architecture.md): Δt and integrators at the bottom,
environments and models side by side knowing nothing of each other, evaluation on top."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "torchrl_tawm"

#: what each part may import of the package (a part is a module, or the envs package)
ALLOWED = {
    "_upstream": set(),  # the private names of TorchRL, tensordict and PyTorch: one door
    "dt": set(),
    "samplers": {"dt"},
    "integrators": set(),
    "simulators": {"dt"},  # the families and their registry
    "adapters": {"dt", "_upstream", "simulators"},
    "timing": {"dt", "samplers", "_upstream"},
    "clocks": {"dt"},
    "transforms": {"dt", "samplers", "adapters", "timing", "clocks"},
    "mujoco_state": set(),
    "envs": {"dt", "simulators", "adapters", "mujoco_state", "envs", "_upstream"},
    "layers": {"dt"},
    "_dispatch": {"_upstream"},
    "world_model": {"dt", "integrators", "layers", "_upstream"},
    "durations": {"dt"},
    "planner": {"dt", "durations", "_dispatch", "_upstream"},
    "loss": {"dt", "_dispatch", "_upstream"},
    "builders": {
        "dt",
        "integrators",
        "layers",
        "world_model",
        "durations",
        "planner",
        "loss",
        "_upstream",
    },  # fmt: skip
    "records": {"dt"},
    "stats": set(),  # numbers only: the statistics under both claims and report
    "family": {"dt"},
    "claims": {"dt", "records", "stats", "family"},
    "report": {"dt", "records", "claims", "stats"},
    "episodes": set(),
}
#: what a part imports under ``if TYPE_CHECKING:`` alone, beyond ALLOWED: names for its annotations
#: from a part that imports it (no cycle at run time)
ANNOTATIONS_ONLY = {"simulators": {"adapters"}}
#: batched stacks what builders makes
ALLOWED["batched"] = ALLOWED["builders"] | {"builders"}
#: the stacked planner plans on what batched stacks
ALLOWED["stacked_planner"] = ALLOWED["batched"] | {"batched"}
#: evaluation sits on top of the core (but runs any environment it is given)
ALLOWED["evaluation"] = set(ALLOWED) - {"envs"}


def _part(path: Path) -> str:
    relative = path.relative_to(PACKAGE)
    return relative.parts[0] if len(relative.parts) > 1 else relative.stem


def _type_checking_nodes(tree: ast.AST) -> set[ast.AST]:
    """The nodes under ``if TYPE_CHECKING:``: imports for annotations, never run."""
    guarded = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            guarded.update(n for stmt in node.body for n in ast.walk(stmt))
    return guarded


def _imported_names(path: Path, *, annotations: bool = True) -> set[str]:
    """The absolute names ``path`` imports at any depth (``recipe``, ``torchrl_tawm._dispatch``);
    with ``annotations=False``, those it imports at run time only."""
    found = set()
    tree = ast.parse(path.read_text())
    skipped = set() if annotations else _type_checking_nodes(tree)
    for node in ast.walk(tree):
        if node in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return found


def _imports(path: Path, *, annotations: bool = False) -> set[str]:
    """The parts of the package that ``path`` imports at run time (at any depth of the file);
    with ``annotations=True``, for its annotations too."""
    parts = (name.split(".") for name in _imported_names(path, annotations=annotations))
    found = {p[1] for p in parts if p[0] == "torchrl_tawm" and len(p) > 1}
    return found & (set(ALLOWED) | {"__init__"})


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_flow_one_way(path):
    part = _part(path)
    assert part in ALLOWED, f"{path}: a new part of the package; place it in ALLOWED and the docs"
    imported = _imports(path) - {part}
    assert "__init__" not in imported, f"{path} imports the package root"
    wrong = imported - ALLOWED[part]
    assert not wrong, f"{path} ({part}) imports {sorted(wrong)}; allowed: {sorted(ALLOWED[part])}"


def test_imports_for_annotations_alone_are_the_stated_ones():
    # the adapters register with the families, whose annotations name the adapters' base class
    for path in MODULES:
        part = _part(path)
        typing_only = _imports(path, annotations=True) - _imports(path) - ALLOWED[part] - {part}
        assert typing_only <= ANNOTATIONS_ONLY.get(part, set()), (
            f"{path} imports {sorted(typing_only)} under TYPE_CHECKING; state it in ANNOTATIONS_ONLY"
        )


def test_the_check_sees_a_wrong_import(tmp_path):
    # the rule above must fail for a model module that imports the environments
    bad = PACKAGE / "world_model.py"
    text = bad.read_text() + "\nfrom torchrl_tawm.transforms import VariableDtTransform\n"
    copy = tmp_path / "world_model.py"
    copy.write_text(text)
    assert "transforms" in _imports(copy) - ALLOWED["world_model"]
    # and under TYPE_CHECKING: not at run time, but for annotations, which have a rule of their own
    guarded = "\nif TYPE_CHECKING:\n    from torchrl_tawm.transforms import VariableDtTransform\n"
    copy.write_text(bad.read_text() + guarded)
    assert "transforms" not in _imports(copy)
    assert "transforms" in _imports(copy, annotations=True)


ROOT = PACKAGE.parent
RECIPE_SCRIPTS = sorted((ROOT / "examples").rglob("*.py"))
LAB_SCRIPTS = sorted((ROOT / "studies").rglob("*.py"))
LAB_MODULES = {p.stem for p in (ROOT / "studies" / "tools").glob("*.py")}


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_the_package_imports_neither_recipe_nor_lab(path):
    wrong = {n for n in _imported_names(path) if n.split(".")[0] in {"recipe"} | LAB_MODULES}
    assert not wrong, f"{path} imports {sorted(wrong)}: the package knows no recipe or study"


@pytest.mark.parametrize("path", RECIPE_SCRIPTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_recipe_imports_nothing_of_the_lab(path):
    # package <- recipe <- studies: examples/ is what a user copies, without studies/
    wrong = {n for n in _imported_names(path) if n.split(".")[0] in LAB_MODULES}
    assert not wrong, f"{path} imports the lab's {sorted(wrong)}"


@pytest.mark.parametrize(
    "path", RECIPE_SCRIPTS + LAB_SCRIPTS, ids=lambda p: str(p.relative_to(ROOT))
)
def test_scripts_use_the_packages_public_modules_only(path):
    # the recipe may use the one door to upstream's private names (its collectors and
    # checkpoints reach into TorchRL's); the lab uses public names only
    door = {"_upstream"} if path.is_relative_to(ROOT / "examples") else set()
    private = set()
    for name in _imported_names(path):
        parts = name.split(".")
        if parts[0] == "torchrl_tawm" and len(parts) > 1 and parts[1].startswith("_"):
            if parts[1] not in door and parts[1] != "__init__":
                private.add(name)
    assert not private, f"{path} imports {sorted(private)}: private to the package"


def test_the_recipe_keeps_the_four_models_and_the_lab_its_arms():
    models = {p.stem for p in (ROOT / "examples" / "config" / "model").glob("*.yaml")}
    assert models == {"tawm", "tawm-euler", "tawm-rk4", "baseline"}
    arms = {p.stem for p in (ROOT / "studies" / "config" / "model").glob("*.yaml")}
    assert arms and not arms & models, "a study arm shadows a recipe model"


def test_results_hold_records_not_code():
    code = [
        p for p in (ROOT / "results").rglob("*") if p.suffix in {".py", ".sh", ".ipynb", ".yaml"}
    ]
    assert not code, f"code under results/ (it belongs in studies/): {code}"


def test_results_are_task_then_study_in_one_naming_style():
    import re

    for path in (ROOT / "results").rglob("*"):
        if path.is_dir() and path.name != "__pycache__":
            parts = path.relative_to(ROOT / "results").parts
            assert all(re.fullmatch(r"[a-z0-9][a-z0-9.-]*", p) for p in parts), (
                f"{path}: folder names under results/ are kebab-case"
            )
    for folder in (ROOT / "results").iterdir():
        if folder.is_dir():
            assert not (folder / "sweep.md").exists(), (
                f"{folder}: a record at task level; results/<task>/<study>/ holds it"
            )


def test_the_architecture_pages_import_table_is_this_files():
    # docs/architecture.md shows ALLOWED as a table: a part, and what it may import
    import re

    text = (ROOT / "docs" / "architecture.md").read_text()
    table = {}
    for parts, allowed in re.findall(r"^\| (`[^|]+) \| ([^|]+) \|$", text, flags=re.M):
        for part in re.findall(r"`(\w+)`", parts):
            table[part] = set() if "nothing" in allowed else set(re.findall(r"`(\w+)`", allowed))
    assert set(table) == set(ALLOWED), "a part is missing from the page's table, or extra"
    for part, allowed in ALLOWED.items():
        if part != "evaluation":  # the page says "everything but envs"
            assert table[part] == allowed - {part}, f"docs/architecture.md's row of {part}"
