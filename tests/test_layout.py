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
    "adapters": {"dt", "_upstream"},
    "timing": {"dt", "samplers", "_upstream"},
    "clocks": {"dt"},
    "transforms": {"dt", "samplers", "adapters", "timing", "clocks"},
    "mujoco_state": set(),
    "envs": {"dt", "adapters", "mujoco_state", "envs", "_upstream"},
    "layers": {"dt"},
    "_dispatch": {"_upstream"},
    "world_model": {"dt", "integrators", "layers", "_upstream"},
    "planner": {"dt", "_dispatch", "_upstream"},
    "loss": {"dt", "_dispatch", "_upstream"},
    "builders": {"dt", "integrators", "layers", "world_model", "planner", "loss", "_upstream"},
    "records": set(),
    "claims": {"dt", "records"},
    "report": {"dt", "records", "claims"},
    "episodes": set(),
}
#: evaluation sits on top of the core (but runs any environment it is given)
ALLOWED["evaluation"] = set(ALLOWED) - {"envs"}


def _part(path: Path) -> str:
    relative = path.relative_to(PACKAGE)
    return relative.parts[0] if len(relative.parts) > 1 else relative.stem


def _imports(path: Path) -> set[str]:
    """The parts of the package that ``path`` imports (at any depth of the file)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "torchrl_tawm" and len(parts) > 1:
                found.add(parts[1])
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


def test_the_check_sees_a_wrong_import(tmp_path):
    # the rule above must fail for a model module that imports the environments
    bad = PACKAGE / "world_model.py"
    text = bad.read_text() + "\nfrom torchrl_tawm.transforms import VariableDtTransform\n"
    copy = tmp_path / "world_model.py"
    copy.write_text(text)
    assert "transforms" in _imports(copy) - ALLOWED["world_model"]
