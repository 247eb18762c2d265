import dataclasses
import re
from types import SimpleNamespace

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import GymEnv
from torchrl.trainers.algorithms import TdMpc2OptimizationStepper
from torchrl.trainers.algorithms.tdmpc2 import _validate_tdmpc2_planner

from torchrl_tawm import PRESETS, TAWMConfig, TAWMLoss, TAWMPlanner, make_tawm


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
    assert all(isinstance(preset, TAWMConfig) for preset in PRESETS.values())
    assert PRESETS["1M"].latent_dim == 128 and PRESETS["1M"].mlp_dim == 384
    assert PRESETS["1M"].num_q == 2 and PRESETS["5M"].num_q == 5
    with pytest.raises(dataclasses.FrozenInstanceError):
        PRESETS["cpu"].horizon = 5
    with pytest.raises(ValueError, match="expected one of"):
        make_tawm(specs(), preset="2M")
    with pytest.raises(ValueError, match="expected one of"):
        make_tawm(specs(), preset="tiny", integrator="midpoint")


def test_an_unknown_option_is_named_beside_the_known_ones():
    with pytest.raises(TypeError, match=r"unknown options \['latent'\]") as err:
        make_tawm(specs(), preset="tiny", latent=3)
    known = [field.name for field in dataclasses.fields(TAWMConfig)]
    assert str(err.value).endswith(f"valid ones are {sorted(known)}.")


@pytest.mark.parametrize(
    "option, value, expected",
    [
        ("horizon", "3", "int"),
        ("num_q", True, "int"),  # a bool is not a count
        ("plan_dt", "0.05", r"float \| None"),
        ("mpc", 1, "bool"),
        ("dt_key", ["next", "dt"], r"NestedKey \(a str, or a tuple of str"),
        ("simnorm", None, "str"),
    ],
)
def test_a_value_of_the_wrong_type_names_the_field_the_type_and_the_value(option, value, expected):
    with pytest.raises(
        TypeError, match=rf"TAWMConfig\.{option} must be {expected}.*{re.escape(repr(value))}"
    ):
        make_tawm(specs(), preset="tiny", **{option: value})
    with pytest.raises(TypeError, match=rf"TAWMConfig\.{option} must be {expected}"):
        dataclasses.replace(PRESETS["tiny"], **{option: value})


def test_values_of_the_right_type_pass_unchanged():
    # an integer for a float (as PEP 484's numeric tower), a nested key as a tuple
    parts = make_tawm(specs(), preset="tiny", vmax=7, plan_dt=0.05, dt_key="dt", device="cpu")
    assert parts.q_ensemble.vmax == 7 and type(parts.config["vmax"]) is int
    config = dataclasses.replace(PRESETS["tiny"], control_dt_key=("next", "dt"), plan_dt=None)
    assert config.control_dt_key == ("next", "dt")


def test_make_tawm_records_every_field_of_its_config():
    parts = make_tawm(specs(), preset="tiny", num_samples=8, episode_length=100)
    expected = {**dataclasses.asdict(PRESETS["tiny"]), "num_samples": 8, "episode_length": 100}
    expected.update(
        preset="tiny", time_aware=True, observation_dim=4, action_dim=2, integrator="euler"
    )
    expected["discount"] = pytest.approx(0.95)  # resolved from episode_length
    assert parts.config == expected
    assert list(parts.config)[: len(expected) - 5] == [
        field.name for field in dataclasses.fields(TAWMConfig)
    ]


def test_the_config_mirrors_upstreams_tdmpc2_config_dataclasses():
    from omegaconf import MISSING
    from torchrl.trainers.algorithms.configs import (
        TdMpc2LossConfig,
        TdMpc2PlannerConfig,
        TdMpc2PolicyPriorConfig,
        TdMpc2QEnsembleConfig,
        TdMpc2WorldModelConfig,
    )

    from torchrl_tawm.loss import resolve_discount

    ours = {field.name: field for field in dataclasses.fields(TAWMConfig)}
    upstream = (
        TdMpc2WorldModelConfig,
        TdMpc2QEnsembleConfig,
        TdMpc2PolicyPriorConfig,
        TdMpc2PlannerConfig,
        TdMpc2LossConfig,
    )
    compared = set()
    for config in upstream:
        for field in dataclasses.fields(config):
            # None in upstream's planner config: the loss's horizon, the world model's key
            if field.name not in ours or field.default in (MISSING, None):
                continue
            mine = ours[field.name].default
            if mine is dataclasses.MISSING:  # a preset's size: TD-MPC2's default is the 5M
                mine = getattr(PRESETS["5M"], field.name)
            if field.name == "discount":  # ours is resolved at build time
                mine = resolve_discount(mine, ours["episode_length"].default)
            assert mine == field.default, (config.__name__, field.name, mine, field.default)
            compared.add(field.name)
    assert {"horizon", "discount", "num_samples", "encoder_dim", "rho", "vmax"} <= compared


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
    from torchrl_tawm.builders import _DESTINATIONS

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
    assert {field.name for field in dataclasses.fields(TAWMConfig)} <= sent | elsewhere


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
