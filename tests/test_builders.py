from types import SimpleNamespace

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import GymEnv
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper
from torchrl.trainers.algorithms.tdmpc2 import _validate_tdmpc2_planner

from torchrl_tawm import PRESETS, TAWMLoss, TAWMPlanner, make_tawm


def specs(dt=True, low=-1.0, high=1.0):
    observation = Composite(observation=Unbounded(4))
    if dt:
        observation["dt"] = Unbounded(1)
    return SimpleNamespace(
        observation_spec=observation,
        full_action_spec=Composite(action=Bounded(low, high, shape=(2,))),
    )


def test_make_tawm_builds_a_consistent_set():
    parts = make_tawm(specs(), preset="tiny", integrator="rk4", episode_length=100)
    assert isinstance(parts.planner, TAWMPlanner) and isinstance(parts.loss, TAWMLoss)
    assert parts.world_model.integrator == "rk4"
    assert parts.planner.discount == pytest.approx(0.95)
    _validate_tdmpc2_planner(parts.planner, parts.loss)  # what TdMpc2Trainer checks
    model_opt, actor_opt = parts.optimizers()
    TdMpc2OptimizationStepper(parts.loss, model_opt, actor_opt)
    td = TensorDict({"observation": torch.randn(3, 4), "dt": torch.full((3, 1), 0.02)}, [3])
    assert parts.planner(td)["action"].shape == (3, 2)
    baseline = make_tawm(specs(dt=False), preset="tiny", time_aware=False)
    assert not baseline.planner.reads_dt and not baseline.loss.reads_dt


def test_presets():
    assert set(PRESETS) == {"tiny", "cpu", "1M", "5M"}
    assert PRESETS["1M"]["latent_dim"] == 128 and PRESETS["1M"]["mlp_dim"] == 384
    assert PRESETS["1M"]["num_q"] == 2 and PRESETS["5M"]["num_q"] == 5
    with pytest.raises(ValueError, match="expected one of"):
        make_tawm(specs(), preset="2M")
    with pytest.raises(TypeError, match="unknown options"):
        make_tawm(specs(), preset="tiny", latent=3)
    with pytest.raises(ValueError, match="expected one of"):
        make_tawm(specs(), preset="tiny", integrator="midpoint")


def test_environment_checks():
    with pytest.raises(KeyError, match="VariableDtTransform"):
        make_tawm(specs(dt=False), preset="tiny")
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        make_tawm(specs(low=-2.0, high=2.0), preset="tiny")
    env = GymEnv("Pendulum-v1")  # actions in [-2, 2]
    with pytest.raises(ValueError, match=r"\[-2.0, 2.0\]"):
        make_tawm(env, preset="tiny", time_aware=False)


def test_make_tawm_passes_plan_dt_to_the_planner():
    from types import SimpleNamespace

    from torchrl.data import Bounded, Composite, Unbounded

    specs = SimpleNamespace(
        observation_spec=Composite(observation=Unbounded(3), dt=Unbounded(1)),
        full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
    )
    assert make_tawm(specs, preset="tiny").planner.plan_dt is None
    parts = make_tawm(specs, preset="tiny", plan_dt=0.05)
    assert parts.planner.plan_dt == 0.05 and parts.config["plan_dt"] == 0.05


def test_every_setting_of_make_tawm_reaches_the_part_that_takes_it():
    import inspect

    from torchrl.modules import TdMpc2Planner
    from torchrl.objectives import TdMpc2Loss

    from torchrl_tawm import TAWMLoss, TAWMPlanner, TAWMWorldModel, make_policy_prior
    from torchrl_tawm import make_q_ensemble as q_builder
    from torchrl_tawm.builders import _DESTINATIONS, _OPTIONS, PRESETS

    targets = {
        "world_model": [TAWMWorldModel],
        "policy_prior": [make_policy_prior],
        "q_ensemble": [q_builder],
        "loss": [TAWMLoss, TdMpc2Loss],  # TAWMLoss passes its other keywords upstream
        "planner": [TAWMPlanner, TdMpc2Planner],
    }
    for part, names in _DESTINATIONS.items():
        accepted = set().union(*(inspect.signature(t).parameters for t in targets[part]))
        assert set(names) <= accepted, (part, set(names) - accepted)
    sent = set().union(*_DESTINATIONS.values())
    # positional, resolving discount, given to every part, or the recipe's
    elsewhere = {"latent_dim", "episode_length", "dt_encoding", "device", "batch_size"}
    for sizes in PRESETS.values():
        assert set(sizes) <= sent | elsewhere
    assert set(_OPTIONS) <= sent | elsewhere


def test_make_tawm_settings_reach_their_parts():
    specs = SimpleNamespace(
        observation_spec=Composite(
            observation=Unbounded(3), dt=Unbounded(1), dt_nominal=Unbounded(1)
        ),
        full_action_spec=Composite(action=Bounded(-1.0, 1.0, shape=(1,))),
    )
    parts = make_tawm(
        specs, preset="tiny", temperature=0.7, rho=0.6, vmax=7.0, control_dt_key="dt_nominal"
    )
    assert (parts.planner.temperature, parts.loss.rho, parts.q_ensemble.vmax) == (0.7, 0.6, 7.0)
    assert parts.planner.control_dt_key == "dt_nominal" and "dt_nominal" in parts.planner.in_keys
