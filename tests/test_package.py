"""The package's shape: a core that imports without the extras, builders equal to
upstream's, and public names that import without warnings."""

import re
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest
import torch

import torchrl_tawm
from torchrl_tawm import make_policy_prior, make_q_ensemble

# Python code that makes the named top-level packages unimportable, then imports the core.
_HIDE = """
import sys
class _Hidden:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {hidden!r}:
            raise ImportError(f"{{name}} is hidden for this test")
sys.meta_path.insert(0, _Hidden())
"""


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300
    )


def test_core_imports_without_the_extras():
    optional = ["hydra", "omegaconf", "matplotlib", "scipy", "metaworld", "ray", "dm_control"]
    result = _run(
        _HIDE.format(hidden=["hydra", "omegaconf"])
        + """
# what torchrl itself loads (it imports ray when the ray extra is installed) is not ours
import torchrl, torchrl.envs, torchrl.modules, torchrl.objectives, torchrl.data
upstream = {m for m in sys.modules if m.split(".")[0] in OPTIONAL}
import torchrl_tawm, torchrl_tawm.envs, torchrl_tawm.evaluation
from types import SimpleNamespace
from torchrl.data import Bounded, Composite, Unbounded
specs = SimpleNamespace(
    observation_spec=Composite(observation=Unbounded(3), dt=Unbounded(1)),
    full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
)
for time_aware in (True, False):
    torchrl_tawm.make_tawm(specs, preset="tiny", time_aware=time_aware)
loaded = sorted(m for m in sys.modules if m.split(".")[0] in OPTIONAL and m not in upstream)
print("loaded:", loaded)
""".replace("OPTIONAL", repr(set(optional)))
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "loaded: []" in result.stdout


def test_hiding_hydra_is_real():
    # the check above would pass vacuously if the hiding did not work
    result = _run(_HIDE.format(hidden=["hydra"]) + "import hydra")
    assert result.returncode != 0 and "hidden for this test" in result.stderr


def _upstream():
    return pytest.importorskip("torchrl.trainers.algorithms.configs.modules")


@pytest.mark.parametrize("dropout", [0.0, 0.01])
def test_baseline_q_ensemble_is_upstreams(dropout):
    modules = _upstream()
    torch.manual_seed(0)
    ours = make_q_ensemble(16, 2, mlp_dim=32, num_q=3, dropout=dropout, time_aware=False)
    torch.manual_seed(0)
    theirs = modules._make_tdmpc2_q_ensemble(
        latent_dim=16, action_dim=2, mlp_dim=32, num_q=3, dropout=dropout
    )
    assert type(ours) is type(theirs)
    assert repr(ours._q_template) == repr(theirs._q_template)
    assert ours.in_keys == theirs.in_keys and ours.out_keys == theirs.out_keys
    assert (ours.q_params == theirs.q_params).all()


def test_baseline_policy_prior_and_world_model_are_upstreams():
    modules = _upstream()
    from torchrl_tawm import TAWMWorldModel

    torch.manual_seed(1)
    ours = make_policy_prior(16, 2, mlp_dim=32, time_aware=False)
    torch.manual_seed(1)
    theirs = modules._make_tdmpc2_policy_prior(latent_dim=16, action_dim=2, mlp_dim=32)
    assert repr(ours) == repr(theirs)
    for a, b in zip(ours.parameters(), theirs.parameters(), strict=True):
        assert torch.equal(a, b)

    torch.manual_seed(2)
    ours = TAWMWorldModel(5, 2, 16, encoder_dim=32, mlp_dim=32, time_aware=False)
    torch.manual_seed(2)
    theirs = modules._make_tdmpc2_world_model(
        observation_dim=5, action_dim=2, latent_dim=16, encoder_dim=32, mlp_dim=32
    )
    for name in ("encoder", "dynamics", "reward_head"):
        assert repr(getattr(ours, name).module) == repr(getattr(theirs, name).module), name
    for a, b in zip(ours.parameters(), theirs.parameters(), strict=True):
        assert torch.equal(a, b)


def test_public_names_import_without_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in torchrl_tawm.__all__:
            getattr(torchrl_tawm, name)


def test_the_version_is_pyprojects_and_the_changelog_has_its_section():
    # docs/releasing.md: the version lives in two places, and every change in CHANGELOG.md
    root = Path(__file__).resolve().parents[1]
    # a regex, not tomllib: the package supports Python 3.10
    version = re.search(r'^version = "([^"]+)"$', (root / "pyproject.toml").read_text(), re.M)
    assert version is not None and version.group(1) == torchrl_tawm.__version__
    headings = re.findall(r"^## \[([^\]]+)\]", (root / "CHANGELOG.md").read_text(), re.M)
    assert headings and headings[0] in {"Unreleased", torchrl_tawm.__version__}, headings
