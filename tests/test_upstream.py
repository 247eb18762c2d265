"""Each private name of TorchRL, tensordict and PyTorch that the package uses, pinned where it is
reached (torchrl_tawm/_upstream.py): a release that renames or changes one fails here, by name."""

import ast
import subprocess
import sys
from datetime import timedelta
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs import GymEnv, SerialEnv
from torchrl.modules.models.tdmpc2 import TdMpc2QEnsemble
from torchrl.trainers import Trainer

from torchrl_tawm import _upstream
from torchrl_tawm.world_model import TAWMPolicyPrior

ROOT = Path(__file__).resolve().parents[1]


def test_policy_prior_is_the_class_upstreams_builder_makes():
    from torchrl.trainers.algorithms.configs import modules

    prior = modules._make_tdmpc2_policy_prior(latent_dim=8, action_dim=2, mlp_dim=16)
    assert type(prior.module) is _upstream.TdMpc2PolicyPrior
    assert issubclass(TAWMPolicyPrior, _upstream.TdMpc2PolicyPrior)


@pytest.mark.parametrize("key", ["latent", ("nested", "latent"), ("next", "latent"), ()])
def test_next_key_is_the_loss_and_the_planners(key):
    from torchrl.modules.planners import tdmpc2 as planner
    from torchrl.objectives import tdmpc2 as loss

    expected = loss._tdmpc2_next_key(key)
    assert _upstream.next_key(key) == expected == planner._tdmpc2_next_key(key)
    assert expected == (
        key if key[:1] == ("next",) else ("next", *key) if isinstance(key, tuple) else ("next", key)
    )


def test_base_step_steps_the_simulator_and_completes_done():
    env = GymEnv("Pendulum-v1")
    env.set_seed(0)
    td = env.reset()
    td.set("action", env.action_spec.zero() + 1.0)
    out = _upstream.base_step(env, td)
    assert set(env.full_done_spec.keys()) <= set(out.keys())
    assert out["done"].dtype == torch.bool and not out["done"].any()
    # the same transition as the public step from the same state
    env.set_seed(0)
    td = env.reset()
    td.set("action", env.action_spec.zero() + 1.0)
    expected = env.step(td)["next"]
    assert torch.equal(out["observation"], expected["observation"])
    assert torch.equal(out["reward"], expected["reward"])


def test_plain_module_reads_the_keyword_inputs_of_a_module():
    plain = TensorDictModule(nn.Linear(3, 2), in_keys=["x"], out_keys=["y"])
    assert _upstream.plain_module(plain)
    assert plain._kwargs is None  # the attribute whose meaning plain_module relies on
    keyword = TensorDictModule(nn.Linear(3, 2), in_keys={"x": "input"}, out_keys=["y"])
    assert keyword._kwargs is not None and not _upstream.plain_module(keyword)
    assert not _upstream.plain_module(nn.Linear(3, 2))


def test_plain_sequence_refuses_a_selecting_sequence():
    a = TensorDictModule(nn.Linear(3, 2), in_keys=["x"], out_keys=["y"])
    b = TensorDictModule(nn.Linear(2, 1), in_keys=["y"], out_keys=["z"])
    assert _upstream.plain_sequence(TensorDictSequential(a, b)) == (a, b)
    selecting = TensorDictSequential(a, b, selected_out_keys=["z"])
    assert selecting._select_before_return and _upstream.plain_sequence(selecting) is None
    assert _upstream.plain_sequence(a) is None


def test_forward_hooked_sees_module_and_global_hooks():
    linear = nn.Linear(2, 2)
    assert not _upstream.forward_hooked([linear])
    handle = linear.register_forward_pre_hook(lambda module, args: None)
    assert _upstream.forward_hooked([linear])
    handle.remove()
    handle = nn.modules.module.register_module_forward_hook(lambda module, args, out: None)
    try:
        assert _upstream.forward_hooked([linear])
    finally:
        handle.remove()
    assert not _upstream.forward_hooked([linear])


def test_q_templates_are_the_modules_that_modules_does_not_reach():
    from torchrl.trainers.algorithms.configs import modules

    q = modules._make_tdmpc2_q_ensemble(latent_dim=8, action_dim=2, mlp_dim=16, num_q=2)
    assert isinstance(q, TdMpc2QEnsemble)
    templates = _upstream.q_templates(q)
    assert len(templates) == 2
    reached = {id(m) for m in q.modules()}
    assert all(id(template) not in reached for template in templates)


def test_serial_workers_and_wrapped_env():
    env = SerialEnv(2, lambda: GymEnv("Pendulum-v1"))
    env.reset()
    try:
        workers = _upstream.serial_workers(env)
        assert len(workers) == 2 and all(isinstance(w, GymEnv) for w in workers)
        assert _upstream.wrapped_env(workers[0]).unwrapped.spec.id == "Pendulum-v1"
    finally:
        env.close()


def test_transform_step_is_what_the_env_applies_after_a_base_step():
    from torchrl.envs import RewardScaling, TransformedEnv

    env = TransformedEnv(GymEnv("Pendulum-v1"), RewardScaling(loc=0.0, scale=2.0))
    env.set_seed(0)
    td = env.reset().set("action", torch.ones(1))
    raw = _upstream.base_step(env.base_env, td.clone())
    scaled = _upstream.transform_step(env.transform, td, raw.clone())
    assert torch.equal(scaled["reward"], raw["reward"] * 2.0)


def test_trajectory_pool_and_post_step_hooks():
    collector = Collector(GymEnv("Pendulum-v1"), policy=None, frames_per_batch=4, total_frames=8)
    try:
        pool = _upstream.trajectory_pool(collector)
        ids = next(iter(collector))["collector", "traj_ids"]
        assert int(pool.state_dict()["traj_id"]) == int(ids.max()) + 1  # the next id to give
        trainer = Trainer(
            collector=collector,
            total_frames=8,
            frame_skip=1,
            optim_steps_per_batch=1,
            loss_module=lambda td: TensorDict(),
            progress_bar=False,
        )

        def hook() -> None:
            pass

        trainer.register_op("post_steps", hook)
        assert hook in _upstream.post_step_hooks(trainer)
    finally:
        collector.shutdown()


def test_collector_carrier_is_what_the_next_step_starts_from():
    collector = Collector(GymEnv("Pendulum-v1"), policy=None, frames_per_batch=4, total_frames=-1)
    try:
        batch = next(iter(collector))
        carrier = _upstream.collector_carrier(collector)
        # the carrier is the last step's next state, the next batch's first input
        torch.testing.assert_close(
            carrier["observation"], batch["next", "observation"][-1], rtol=0, atol=0
        )
        replaced = carrier.clone()
        replaced["observation"] = torch.full_like(carrier["observation"], 0.5)
        _upstream.collector_carrier(collector, replaced)
        assert _upstream.collector_carrier(collector) is replaced
        following = next(iter(collector))
        assert torch.equal(following["observation"][0], replaced["observation"])
    finally:
        collector.shutdown()


def test_extend_ray_store_timeout():
    ray_sync = pytest.importorskip("torchrl.weight_update._ray")
    before = ray_sync._DIST_TIMEOUT
    try:
        _upstream.extend_ray_store_timeout(4321)
        assert ray_sync._DIST_TIMEOUT == max(before, timedelta(seconds=4321))
        _upstream.extend_ray_store_timeout(1)  # never shortens
        assert ray_sync._DIST_TIMEOUT == max(before, timedelta(seconds=4321))
    finally:
        ray_sync._DIST_TIMEOUT = before


def test_ray_worker_priority_keeps_a_workers_niceness_at_its_starters():
    pytest.importorskip("ray")
    code = (
        "import os, ray\n"
        "from torchrl_tawm._upstream import ray_worker_priority\n"
        "ray.init(num_cpus=1, include_dashboard=False, **ray_worker_priority())\n"
        "niceness = ray.get(ray.remote(lambda: os.nice(0)).remote())\n"
        "print(os.nice(0), niceness)\n"
    )
    # started at niceness 3, so that a worker at Ray's default (15) or at 0 would both differ
    result = subprocess.run(
        ["nice", "-n", "3", sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    starter, worker = result.stdout.split()[-2:]
    assert starter == worker == "3", result.stdout


#: the private attributes that _upstream reaches, which no other module may name
PINNED = {
    "_post_steps_ops", "_traj_pool", "_envs", "_complete_done", "_kwargs",
    "_select_before_return", "_q_template", "_target_q_template", "_forward_hooks",
    "_forward_pre_hooks", "_DIST_TIMEOUT", "_system_config", "worker_niceness",
}  # fmt: skip


def _private_upstream_uses(path: Path) -> list[str]:
    found = []
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            top = node.module.split(".")[0]
            if top in {"torchrl", "tensordict"} and (
                "._" in f".{node.module}" or any(a.name.startswith("_") for a in node.names)
            ):
                found.append(f"import {node.module}: {[a.name for a in node.names]}")
        elif isinstance(node, ast.Attribute) and node.attr in PINNED:
            found.append(f"line {node.lineno}: .{node.attr}")
        elif isinstance(node, ast.Constant) and node.value in PINNED:
            found.append(f"line {node.lineno}: {node.value!r}")
    return found


SOURCES = sorted(
    p
    for p in [*(ROOT / "torchrl_tawm").rglob("*.py"), *(ROOT / "examples").rglob("*.py")]
    if p.name != "_upstream.py"
)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_private_upstream_names_go_through_one_module(path):
    assert not _private_upstream_uses(path), (
        f"{path} reaches a private TorchRL/tensordict/PyTorch name directly: "
        f"{_private_upstream_uses(path)}; add it to torchrl_tawm/_upstream.py with a test here"
    )


def test_the_check_sees_a_private_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text(
        "from torchrl.objectives.tdmpc2 import _tdmpc2_next_key\nx = trainer._post_steps_ops\n"
    )
    assert len(_private_upstream_uses(bad)) == 2
