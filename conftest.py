"""pytest's configuration for the checkout: the tests in tests/ and the package's doctests.

``python -m pytest`` collects ``tests/`` and, with ``--doctest-modules`` (pyproject.toml), the
``Examples:`` of every module of ``torchrl_tawm/``. A module whose extra is not installed cannot
be imported, so its doctests are not collected, and the report's header names it and the
install that runs them.
"""

import importlib.util

import pytest
import torch

# the machine is shared: small single-threaded tests are faster and steadier
torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _denormals_left_as_torch_has_them():
    """A TrainingRun flushes denormals process-wide (recipe.runtime.configure_torch); undo it
    after each test, so that a later test (hypothesis' subnormal floats) meets torch's default."""
    yield
    torch.set_flush_denormal(False)


#: The package modules that import an extra: path -> (the module it imports, the extra).
EXTRA_MODULES = {
    "torchrl_tawm/envs/metaworld.py": ("metaworld", "metaworld"),
    "torchrl_tawm/envs/dmc.py": ("dm_control", "dmc"),
}

_missing = {
    path: extra
    for path, (module, extra) in EXTRA_MODULES.items()
    if importlib.util.find_spec(module) is None
}
collect_ignore = list(_missing)


def pytest_report_header(config) -> list[str]:
    return [
        f"doctests of {path} not collected: the {extra!r} extra is not installed "
        f'(pip install -e ".[{extra}]" runs them)'
        for path, extra in _missing.items()
    ]
