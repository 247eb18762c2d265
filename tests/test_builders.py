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
