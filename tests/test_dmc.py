import math
import pathlib

import dm_control  # noqa: F401  (CI installs the dmc extra: the tests must run)
import mujoco
import numpy as np
import pytest
import torch
import yaml
from dm_control import suite
from dm_control.rl import control
from torchrl.envs import DMControlEnv, DMControlWrapper, GymEnv, ParallelEnv, TransformedEnv
from torchrl.envs.utils import check_env_specs

from torchrl_tawm import ChoiceDt, FixedDt, LogUniformDt, VariableDtTransform
from torchrl_tawm.adapters import MuJoCoSubstepAdapter
from torchrl_tawm.envs.dmc import (
    DMControlDtAdapter,
    FlatDMControlEnv,
    default_control_timestep,
    default_episode_time,
    make_dmc_env,
    physics_timestep,
    recipe_dts,
    simulated_time,
)

CONFIGS = pathlib.Path(__file__).parents[1] / "examples" / "config" / "env"

# cartpole integrates with RK4 at h = 10 ms, one physics step per control step; walker with
# Euler at h = 2.5 ms, ten per control step (25 ms). 0.0237 s and 0.0123 s are no multiple of h.
DOMAIN_DTS = [
    ("cartpole", "swingup", 0.005),  # below h: one step at Δt
    ("cartpole", "swingup", 0.01),  # the default
    ("cartpole", "swingup", 0.0237),  # 2 steps of 10 ms and one of 3.7 ms
    ("walker", "walk", 0.0123),  # 4 steps of 2.5 ms and one of 2.3 ms
    ("walker", "walk", 0.025),  # the default
    ("walker", "walk", 0.1),  # 40 steps
]


def wrapped(domain, task, sampler, seed=0, **kwargs):
    """The bare environment under the Δt transform, as the recipe builds it."""
    env = TransformedEnv(
        make_dmc_env(domain, task, seed=seed), VariableDtTransform(sampler, **kwargs)
    )
    env.set_seed(seed)  # seeds the Δt sampler too
    return env


def float32(dt):
    return float(torch.tensor(dt, dtype=torch.float32))


@pytest.mark.parametrize("domain, task, dt", DOMAIN_DTS)
def test_simulated_time_per_decision_is_dt(domain, task, dt):
    env = wrapped(domain, task, FixedDt(dt))
    physics = env.base_env._env.physics
    h = physics_timestep(domain, task)
    times, timesteps = [], []

    def policy(td):
        times.append(physics.data.time)
        timesteps.append(physics.model.opt.timestep)
        return td.set("action", env.action_spec.rand())

    env.rollout(6, policy=policy)
    times.append(physics.data.time)
    torch.testing.assert_close(
        torch.tensor(times, dtype=torch.float64).diff(),
        torch.full((6,), float32(dt), dtype=torch.float64),
        rtol=1e-6,
        atol=0,
    )
    assert timesteps == [h] * 6 and physics.model.opt.timestep == h  # back at h between decisions
    steps = env.transform.adapter.substep_timesteps(float32(dt))
    assert max(steps) <= h and math.fsum(steps) == pytest.approx(dt, rel=1e-6)
    assert len(steps) == max(1, math.ceil(dt / h - 1e-6))


@pytest.mark.parametrize(
    "domain, task, dt", [("cartpole", "swingup", 0.0237), ("walker", "walk", 0.0123)]
)
def test_observation_and_reward_are_after_the_full_dt(domain, task, dt):
    """A decision equals setting the action once and stepping MuJoCo by hand at each timestep."""
    env = wrapped(domain, task, FixedDt(dt))
    dm_env = env.base_env._env
    td = env.reset()  # binds the adapter
    steps = env.transform.adapter.substep_timesteps(float32(dt))
    assert len(steps) == (3 if domain == "cartpole" else 5)
    generator = torch.Generator().manual_seed(0)
    for _ in range(4):
        twin = dm_env.physics.copy(share_model=False)  # this state, a model of its own
        action = torch.rand(env.action_spec.shape, generator=generator, dtype=torch.float64)
        td["action"] = 2 * action - 1
        td = env.step(td)
        dm_env.task.before_step(td["action"].numpy(), twin)
        for timestep in steps:
            twin.model.opt.timestep = timestep
            mujoco.mj_step(twin.model.ptr, twin.data.ptr)
        mujoco.mj_step1(twin.model.ptr, twin.data.ptr)  # the observed fields of the new state
        dm_env.task.after_step(twin)
        expected = np.concatenate(
            [np.asarray(v).ravel() for v in dm_env.task.get_observation(twin).values()]
        )
        assert twin.data.time == pytest.approx(dm_env.physics.data.time, rel=1e-12)
        torch.testing.assert_close(
            td["next", "observation"], torch.from_numpy(expected), rtol=1e-12, atol=1e-12
        )
        torch.testing.assert_close(
            td["next", "reward"].item(), float(dm_env.task.get_reward(twin)), rtol=1e-12, atol=1e-12
        )
        td = td["next"]


def test_each_step_is_mujocos_step_at_its_timestep():
    """With contacts stiffer than 2·h, MuJoCo's constraints depend on the timestep (its refsafe
    clamp): the remainder step must recompute them at its own timestep, as mj_step would."""
    base = make_dmc_env("cheetah", "run", seed=0)
    base._env.physics.model.geom_solref[:, 0] = 0.001  # timeconst 1 ms < 2·h = 20 ms
    env = TransformedEnv(base, VariableDtTransform(FixedDt(0.015)))
    dm_env = base._env
    td = env.reset()
    steps = env.transform.adapter.substep_timesteps(float32(0.015))
    assert steps == [0.01, pytest.approx(0.005, rel=1e-6)]
    generator = torch.Generator().manual_seed(0)
    constraints = 0
    for _ in range(10):
        twin = dm_env.physics.copy(share_model=False)
        action = torch.rand(env.action_spec.shape, generator=generator, dtype=torch.float64)
        td = env.step(td.set("action", 2 * action - 1))
        dm_env.task.before_step(td["action"].numpy(), twin)
        for timestep in steps:
            twin.model.opt.timestep = timestep
            mujoco.mj_step(twin.model.ptr, twin.data.ptr)
        constraints = max(constraints, twin.data.nefc)
        np.testing.assert_allclose(dm_env.physics.data.qpos, twin.data.qpos, rtol=0, atol=1e-10)
        np.testing.assert_allclose(dm_env.physics.data.qvel, twin.data.qvel, rtol=0, atol=1e-10)
        td = td["next"]
    assert constraints > 0  # the feet touched the ground


@pytest.mark.parametrize("domain, task", [("cartpole", "swingup"), ("walker", "walk")])
def test_default_dt_reproduces_dm_controls_trajectory(domain, task):
    steps = 150
    generator = torch.Generator().manual_seed(1)
    actions = (
        2
        * torch.rand(
            (steps, *make_dmc_env(domain, task).action_spec.shape),
            generator=generator,
            dtype=torch.float64,
        )
        - 1
    )

    def rollout(env):
        index = iter(range(steps))
        return env.rollout(steps, policy=lambda td: td.set("action", actions[next(index)]))

    bare = rollout(make_dmc_env(domain, task, seed=3))
    env = TransformedEnv(
        make_dmc_env(domain, task, seed=3),
        VariableDtTransform(FixedDt(default_control_timestep(domain, task))),
    )
    timed = rollout(env)
    assert type(env.transform.adapter) is DMControlDtAdapter
    for key in ("observation", ("next", "observation"), ("next", "reward")):
        assert torch.equal(timed[key], bare[key]), key
    assert not timed["next", "done"].any()


def test_time_limit_lifted_and_episode_in_physical_time():
    # dm_control ends cartpole after 1000 control steps; at 5 ms the 10 s episode is 2000.
    episode = default_episode_time("cartpole", "swingup")
    assert episode == 10.0
    assert not make_dmc_env("cartpole", "swingup", seed=0).rollout(1005)["next", "done"].any()
    env = wrapped("cartpole", "swingup", FixedDt(0.005), max_time=episode)
    td = env.rollout(5000)
    assert td.shape == (2000,) and td["next", "truncated"][-1].item()
    assert not td["next", "done"][:-1].any()
    assert simulated_time(env) == pytest.approx(episode, rel=1e-6)


def test_reset_runs_at_the_default_timestep():
    first = {}
    for dt in (0.002, 0.2):
        env = wrapped("walker", "walk", FixedDt(dt), seed=5)
        env.rand_step(env.reset())
        first[dt] = env.reset()["observation"]
        assert env.base_env._env.physics.model.opt.timestep == 0.0025
    torch.testing.assert_close(first[0.002], first[0.2], rtol=0, atol=0)


@pytest.mark.parametrize(
    "sampler, value",
    [
        (FixedDt(0.0005), "0.0005"),
        (FixedDt(0.3), "0.3"),
        (LogUniformDt(0.01, 0.25), "0.25"),
    ],
)
def test_dt_outside_the_range_refused(sampler, value):
    env = TransformedEnv(make_dmc_env("cartpole", "swingup"), VariableDtTransform(sampler))
    with pytest.raises(
        ValueError,
        match=rf"Δt={value} s .* outside the range \[0\.001, 0\.2\] s that DMControlDtAdapter",
    ) as info:
        env.reset()
    for error in (info.value, info.value.__cause__):
        assert (
            "cartpole-swingup takes Δt (the control interval) from 0.001 s (a tenth of the "
            "physics timestep 0.01 s) to 0.2 s (20 times the control timestep 0.01 s)"
        ) in str(error)


def test_dt_outside_the_range_refused_later_and_custom_range():
    env = wrapped("cartpole", "swingup", FixedDt(0.01))
    env.reset()
    with pytest.raises(ValueError, match=r"\[0\.001, 0\.2\]"):
        env.transform.set_sampler(ChoiceDt([0.01, 0.5]))
    custom = TransformedEnv(
        make_dmc_env("cartpole", "swingup"),
        VariableDtTransform(FixedDt(0.5), adapter=DMControlDtAdapter(low=0.005, high=0.4)),
    )
    with pytest.raises(ValueError, match=r"from 0\.005 s to 0\.4 s, got 0\.5 s"):
        custom.reset()
    with pytest.raises(ValueError, match="low must be a positive number of seconds, got -1"):
        DMControlDtAdapter(low=-1)
    with pytest.raises(ValueError, match="expected low <= high"):
        DMControlDtAdapter(low=0.2, high=0.1)


@pytest.mark.parametrize("domain, task", [("cartpole", "swingup"), ("walker", "walk")])
def test_check_env_specs_with_the_transform(domain, task):
    dts = recipe_dts(domain, task)
    base = make_dmc_env(domain, task, seed=0)
    spec = base.observation_spec
    assert set(spec.keys()) == {"observation"}  # the bare simulator: no "dt", no step count
    env = TransformedEnv(
        base,
        VariableDtTransform(
            LogUniformDt(dts["dt_min"], dts["dt_max"]), max_time=default_episode_time(domain, task)
        ),
    )
    check_env_specs(env)
    td = env.rollout(3)
    assert td["dt"].dtype == torch.float32 and (td["dt"] == td["dt"][0]).all()
    assert (env.action_spec.space.low == -1).all() and (env.action_spec.space.high == 1).all()


def test_parallel_workers_draw_different_dt():
    def make():
        return TransformedEnv(
            make_dmc_env("cartpole", "swingup"), VariableDtTransform(LogUniformDt(0.01, 0.16))
        )

    # fork: spawned workers re-import torch and dm_control (18 s here against 2 s)
    env = ParallelEnv(2, make, mp_start_method="fork")
    try:
        env.set_seed(0)  # worker i seeds its simulator and its sampler with 0 + i
        first = env.rollout(3)["dt"]
        env.set_seed(0)
        again = env.rollout(3)["dt"]
    finally:
        env.close()
    assert first.shape == (2, 3, 1) and (first == first[:, :1]).all()
    assert first[0, 0] != first[1, 0]
    assert torch.equal(first, again)


def test_auto_picks_the_dmc_adapter_and_only_for_dm_control():
    flat = make_dmc_env("cartpole", "swingup")
    assert DMControlDtAdapter.detect(flat)
    assert DMControlDtAdapter.detect(DMControlEnv("cheetah", "run"))  # TorchRL's own env
    assert DMControlDtAdapter.detect(DMControlWrapper(suite.load("reacher", "easy")))
    gym_mujoco = GymEnv("InvertedPendulum-v5")
    assert not DMControlDtAdapter.detect(gym_mujoco) and MuJoCoSubstepAdapter.detect(gym_mujoco)
    from torchrl_tawm.envs.metaworld import make_metaworld_env

    assert not DMControlDtAdapter.detect(make_metaworld_env("reach"))
    env = TransformedEnv(DMControlEnv("cheetah", "run"), VariableDtTransform(FixedDt(0.03)))
    env.rollout(2)
    assert type(env.transform.adapter) is DMControlDtAdapter
    assert simulated_time(env) == pytest.approx(0.06, rel=1e-6)
    with pytest.raises(TypeError, match="DMControlDtAdapter drives a dm_control suite task"):
        DMControlDtAdapter().bind(gym_mujoco)


def test_one_adapter_per_environment():
    base = make_dmc_env("cartpole", "swingup")
    TransformedEnv(base, VariableDtTransform(FixedDt(0.01))).reset()
    with pytest.raises(RuntimeError, match="already driven by another DMControlDtAdapter"):
        TransformedEnv(base, VariableDtTransform(FixedDt(0.01))).reset()


def test_timestep_restored_when_mujoco_fails_mid_decision():
    env = wrapped("walker", "walk", FixedDt(0.001))  # one step at 1 ms, below h = 2.5 ms
    td = env.reset()
    physics = env.base_env._env.physics
    physics.data.qvel[:] = 1e12
    with pytest.raises(control.PhysicsError, match="mjWARN_BADQVEL"):
        env.step(td.set("action", torch.zeros(6, dtype=torch.float64)))
    assert physics.model.opt.timestep == 0.0025


def test_per_step_dt():
    env = wrapped("walker", "walk", LogUniformDt(0.005, 0.1), per_step=True)
    physics = env.base_env._env.physics
    times = []

    def policy(td):
        times.append(physics.data.time)
        return td.set("action", env.action_spec.rand())

    td = env.rollout(8, policy=policy)
    times.append(physics.data.time)
    torch.testing.assert_close(
        torch.tensor(times, dtype=torch.float64).diff(),
        td["dt"].reshape(-1).double(),
        rtol=1e-6,
        atol=0,
    )
    assert len(set(td["dt"].reshape(-1).tolist())) == 8


def test_factory_observation_action_and_seed():
    env = make_dmc_env("walker", "walk", seed=2)
    assert isinstance(env, FlatDMControlEnv) and isinstance(env, DMControlEnv)
    td = env.reset()
    obs = env._env.task.get_observation(env._env.physics)  # orientations, height, velocity
    expected = np.concatenate([np.asarray(v).ravel() for v in obs.values()])
    assert torch.equal(td["observation"], torch.from_numpy(expected))
    assert td["observation"].shape == (24,)
    again = make_dmc_env("walker", "walk", seed=2).reset()["observation"]
    assert torch.equal(td["observation"], again)
    assert not torch.equal(
        td["observation"], make_dmc_env("walker", "walk", seed=3).reset()["observation"]
    )
    # lqr's actuators take ±1e10: the action is mapped from [-1, 1] onto its bounds
    lqr = make_dmc_env("lqr", "lqr_2_1", seed=0)
    assert (lqr.action_spec.space.low == -1).all() and (lqr.action_spec.space.high == 1).all()
    td = lqr.reset()
    lqr.step(td.set("action", torch.full((1,), 0.5, dtype=torch.float64)))
    assert lqr._env.physics.data.ctrl[0] == pytest.approx(5e9)
    with pytest.raises(ValueError, match="FlatDMControlEnv flattens state observations"):
        FlatDMControlEnv("cartpole", "swingup", from_pixels=True)


@pytest.mark.parametrize(
    "domain, task, match",
    [
        ("cartpol", "swingup", r"no domain 'cartpol'\. Close matches: cartpole"),
        (
            "cartpole",
            "swing_up",
            r"'cartpole' domain has no task 'swing_up'; its tasks are: balance",
        ),
    ],
)
def test_unknown_task_refused(domain, task, match):
    with pytest.raises(ValueError, match=match):
        make_dmc_env(domain, task)


def test_timesteps_and_recipe_configs():
    assert physics_timestep("cartpole", "swingup") == 0.01
    assert default_control_timestep("cartpole", "swingup") == 0.01
    assert physics_timestep("walker", "walk") == 0.0025
    assert default_control_timestep("walker", "walk") == 0.025
    for name in ("dmc-cartpole-swingup", "dmc-walker-walk"):
        config = yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())
        assert config["kind"] == "dmc"
        domain, task = config["domain"], config["task"]
        assert name == f"dmc-{domain}-{task}"
        dts = recipe_dts(domain, task, action_repeat=config["action_repeat"])
        assert {key: config[key] for key in dts} == dts
        assert config["control_timestep"] == default_control_timestep(domain, task)
        assert config["episode_time"] == default_episode_time(domain, task)
        adapter = DMControlDtAdapter()
        adapter.bind(make_dmc_env(domain, task))
        assert adapter.low <= config["dt_min"] and config["dt_max"] <= adapter.high


def test_lazy_names_from_envs():
    import torchrl_tawm.envs as envs

    assert envs.make_dmc_env is make_dmc_env and envs.DMControlDtAdapter is DMControlDtAdapter
    assert "make_dmc_env" in dir(envs) and "make_dmc_env" not in envs.__all__
    with pytest.raises(AttributeError, match="has no attribute 'make_dmc'"):
        envs.make_dmc  # noqa: B018


def test_auto_finds_the_dmc_adapter_without_importing_the_family():
    # a user's own DMControlEnv, no import of torchrl_tawm.envs.dmc: "auto" imports it
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from torchrl.envs import DMControlEnv, TransformedEnv\n"
        "from torchrl_tawm import FixedDt, VariableDtTransform\n"
        "assert 'torchrl_tawm.envs.dmc' not in sys.modules\n"
        "env = TransformedEnv(DMControlEnv('cartpole', 'swingup'), VariableDtTransform(FixedDt(0.02)))\n"
        "env.reset()\n"
        "print(type(env.transform.adapter).__name__)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == "DMControlDtAdapter"
