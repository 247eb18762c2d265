"""The simulator families: one registry that ``adapter="auto"``, the recipe's factory and its resume read."""

import importlib.util

import numpy as np
import pytest
import torch
from gymnasium.envs.classic_control.acrobot import AcrobotEnv
from helpers import compose_cfg
from torchrl.envs import GymEnv, PendulumEnv, TransformedEnv

from torchrl_tawm import (
    AttributeAdapter,
    FixedDt,
    MuJoCoSubstepAdapter,
    SimulatorFamily,
    VariableDtTransform,
    register_family,
    unregister_family,
)
from torchrl_tawm.adapters import make_adapter
from torchrl_tawm.simulators import families, family_named, family_of, find_simulator


class AcrobotFamily(SimulatorFamily):
    """Gymnasium's Acrobot with its own Δt range, factory and checkpoint state."""

    name = "test-acrobot"
    priority = 1  # above the gym family, which recognises Acrobot too (its `dt` attribute)

    def __init__(self) -> None:
        self.built: list[str] = []

    def recognises(self, env):
        return isinstance(find_simulator(env), AcrobotEnv)

    def adapter(self, env):
        return AttributeAdapter("dt", low=0.005, high=0.5)

    def _make_env(self, settings, seed, device, num_envs):
        self.built.append(settings["name"])
        return GymEnv(settings["name"], device=device)

    def simulator_state(self, env):
        return {"acrobot": find_simulator(env).state.copy()}

    def load_simulator_state(self, env, state):
        find_simulator(env).state = state["acrobot"].copy()


@pytest.fixture
def acrobot():
    family = register_family(AcrobotFamily())
    try:
        yield family
    finally:
        unregister_family(family.name)


def test_a_registered_family_is_what_adapter_auto_picks(acrobot):
    env = TransformedEnv(GymEnv("Acrobot-v1"), VariableDtTransform(FixedDt(0.1)))
    env.reset()
    assert family_of(env.base_env) is acrobot
    adapter = env.transform.adapter
    assert type(adapter) is AttributeAdapter and (adapter.low, adapter.high) == (0.005, 0.5)
    assert env.base_env._env.unwrapped.dt == pytest.approx(0.1)
    unregister_family(acrobot.name)
    try:  # without it, the gym family's adapter: the same attribute over its default range
        assert family_of(GymEnv("Acrobot-v1")).name == "gym"
        assert make_adapter("auto", GymEnv("Acrobot-v1")).bound is False
        other = TransformedEnv(GymEnv("Acrobot-v1"), VariableDtTransform(FixedDt(0.1)))
        other.reset()
        assert (other.transform.adapter.low, other.transform.adapter.high) == (1e-4, 1.0)
    finally:
        register_family(acrobot)


def test_the_recipe_builds_and_resumes_an_environment_of_a_registered_family(acrobot):
    from recipe.envs import make_env, make_sampler
    from recipe.resume import dt_transforms, load_simulator_state, simulator_state

    cfg = compose_cfg("env.kind=test-acrobot", "env.name=Acrobot-v1", "num_envs=2")
    env = make_env(cfg, make_sampler(cfg, 0), 0)
    try:
        env.rollout(4, break_when_any_done=False)
        # the factory built them (SerialEnv builds one more to read the specs)
        assert len(acrobot.built) >= 2 and set(acrobot.built) == {"Acrobot-v1"}
        transforms = dt_transforms(env)
        assert [(t.adapter.low, t.adapter.high) for t in transforms] == [(0.005, 0.5)] * 2
        bases = [t.parent.base_env for t in transforms]
        saved = [simulator_state(base) for base in bases]
        assert [list(state) for state in saved] == [["acrobot"], ["acrobot"]]
        env.rollout(3, break_when_any_done=False)
        moved = [find_simulator(base).state.copy() for base in bases]
        assert not all(np.array_equal(m, s["acrobot"]) for m, s in zip(moved, saved, strict=True))
        for base, state in zip(bases, saved, strict=True):
            load_simulator_state(base, state)
        for base, state in zip(bases, saved, strict=True):
            np.testing.assert_array_equal(find_simulator(base).state, state["acrobot"])
    finally:
        env.close()


def test_an_environment_no_family_recognises_gets_the_clear_error():
    env = PendulumEnv()  # TorchRL's own Pendulum: no attribute holds its Δt
    assert family_of(env, None) is None
    with pytest.raises(TypeError, match="No simulator family recognises PendulumEnv.*register"):
        family_of(env)
    transformed = TransformedEnv(PendulumEnv(), VariableDtTransform(FixedDt(0.05)))
    with pytest.raises(
        TypeError,
        match=r"No Δt adapter understands PendulumEnv \(from PendulumEnv\)\. The adapters are: "
        r"attribute, mujoco-substep, mujoco-timestep; 'auto' asked the simulator families "
        r".*gym\. .*subclass torchrl_tawm\.adapters\.DtAdapter .*register_family",
    ):
        transformed.reset()
    from recipe.resume import simulator_state

    assert simulator_state(PendulumEnv()) is None  # a resume restarts its episodes


def test_a_gymnasium_environment_without_a_dt_attribute_is_refused_by_its_family():
    env = GymEnv("CartPole-v1")  # its step is `tau`
    family = family_of(env)
    assert family.name == "gym" and family.adapter(env) is None
    with pytest.raises(TypeError, match="the 'gym' family recognises it but knows nothing"):
        make_adapter("auto", env)
    assert list(family.simulator_state(env)) == ["gym"]  # its checkpoint state all the same


def test_an_adapter_class_with_an_auto_priority_is_a_family_of_its_own():
    class TauAdapter(AttributeAdapter):
        auto_priority = 1

        def __init__(self) -> None:
            super().__init__("tau")

        @classmethod
        def detect(cls, env):
            return type(find_simulator(env)).__name__ == "CartPoleEnv"

        @classmethod
        def for_env(cls, env):
            return cls()

    name = f"{TauAdapter.__module__}.{TauAdapter.__qualname__}"
    try:
        assert family_of(GymEnv("CartPole-v1")).name == name
        env = TransformedEnv(GymEnv("CartPole-v1"), VariableDtTransform(FixedDt(0.01)))
        env.reset()
        assert type(env.transform.adapter) is TauAdapter
        assert env.base_env._env.unwrapped.tau == pytest.approx(0.01)
    finally:
        unregister_family(name)
    assert family_of(GymEnv("CartPole-v1")).name == "gym"


def test_the_registry_refuses_what_it_cannot_hold(acrobot):
    with pytest.raises(ValueError, match="named 'test-acrobot' is registered already"):
        register_family(AcrobotFamily())
    other = AcrobotFamily()
    assert register_family(other, replace=True) is other
    assert family_named("test-acrobot") is other
    assert [f.name for f in families()].count("test-acrobot") == 1
    register_family(acrobot, replace=True)
    with pytest.raises(TypeError, match="takes a SimulatorFamily instance"):
        register_family(AcrobotFamily)  # the class, not an instance

    class Nameless(AcrobotFamily):
        name = ""

    with pytest.raises(ValueError, match="Nameless needs a name"):
        register_family(Nameless())

    class Blind(SimulatorFamily):  # neither an adapter_class nor its own recognises / adapter
        name = "test-blind"

    with pytest.raises(
        TypeError, match="Blind has no adapter_class and does not override recognises and adapter"
    ):
        register_family(Blind())
    assert all(f.name != "test-blind" for f in families())
    with pytest.raises(ValueError, match="No simulator family named 'nope' is registered"):
        unregister_family("nope")
    with pytest.raises(
        ValueError, match="No simulator family is named 'nope'; the families: .*pde"
    ):
        family_named("nope")


def test_the_recipe_names_env_kind_when_no_family_has_it():
    from recipe.envs import make_env, make_sampler

    cfg = compose_cfg("env.kind=nope")
    with pytest.raises(ValueError, match="env.kind: No simulator family is named 'nope'"):
        make_env(cfg, make_sampler(cfg, 0), 0)


#: A family of the package, what its factory gets, and the adapter ``adapter="auto"`` chooses.
BUILT_IN = [
    ("gym", {"name": "Pendulum-v1"}, AttributeAdapter, None),
    ("gym-mujoco", {"name": "Hopper-v5"}, MuJoCoSubstepAdapter, None),
    ("pde", {"task": "burgers"}, AttributeAdapter, None),
    ("dmc", {"domain": "cartpole", "task": "swingup"}, "DMControlDtAdapter", "dm_control"),
    ("metaworld", {"task": "reach", "action_repeat": 2}, "MetaWorldDtAdapter", "metaworld"),
]


@pytest.mark.parametrize(
    ("name", "settings", "adapter", "extra"), BUILT_IN, ids=[b[0] for b in BUILT_IN]
)
def test_each_family_recognises_what_its_factory_builds(name, settings, adapter, extra):
    if extra is not None and importlib.util.find_spec(extra) is None:
        pytest.skip(f"needs the {extra} extra")
    family = family_named(name)
    if name == "gym-mujoco":  # the recipe builds it as env.kind=gym: one Gymnasium factory
        family = family_named("gym")
    env = family.make_env(settings, seed=0, num_envs=2 if family.batched else 1)
    base = env.base_env if isinstance(env, TransformedEnv) else env
    assert family_of(base).name == name
    chosen = make_adapter("auto", base)
    assert type(chosen).__name__ == (adapter if isinstance(adapter, str) else adapter.__name__)
    if name == "pde":
        assert base.batch_size == (2,) and chosen.attribute == "sample_time"
    if not family.batched:
        with pytest.raises(ValueError, match="builds one environment at a time, got num_envs=2"):
            family.make_env(settings, num_envs=2)


def test_the_families_are_asked_in_the_order_of_their_priorities():
    pytest.importorskip("dm_control")
    pytest.importorskip("metaworld")
    family_named("dmc"), family_named("metaworld")
    built_in = {"metaworld", "dmc", "gym-mujoco", "pde", "gym"}
    assert [f.name for f in families() if f.name in built_in] == [
        "metaworld",  # 20: a Meta-World simulator is MuJoCo too
        "dmc",  # 15: so is dm_control's
        "gym-mujoco",  # 10
        "pde",  # 5: the gym family's attribute rule would take its sample_time as well
        "gym",  # 0
    ]


def test_a_family_without_a_clock_says_so_and_mujoco_reads_its_own():
    for name, env in (
        ("gym", GymEnv("Pendulum-v1")),
        ("pde", family_named("pde").make_env({"task": "wave"})),
    ):
        with pytest.raises(
            TypeError, match=f"The '{name}' simulator family keeps no simulated clock"
        ):
            family_named(name).simulated_time(env)
    env = TransformedEnv(GymEnv("InvertedPendulum-v5"), VariableDtTransform(FixedDt(0.04)))
    env.rollout(2, policy=lambda td: td.set("action", torch.zeros(1)))
    family = family_of(env.base_env)
    assert family.simulated_time(env) == family.simulated_time(env.base_env)
    assert family.simulated_time(env) == pytest.approx(0.08)


def test_a_family_loads_only_the_state_it_saves():
    env = family_named("pde").make_env({"task": "wave"}, seed=0)
    state = family_named("pde").simulator_state(env)
    assert list(state) == ["own"]
    family_named("pde").load_simulator_state(env, state)
    with pytest.raises(ValueError, match=r"loads the state its simulator_state saves .*\['gym'\]"):
        family_named("pde").load_simulator_state(env, {"gym": {}})
