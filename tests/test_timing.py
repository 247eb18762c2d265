"""Actuation latency in VariableDtTransform: the two phases on every simulator, the keys, the errors."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from helpers import assert_seeded_and_resumed
from torchrl.envs import ActionScaling, Compose, GymEnv, TransformedEnv
from torchrl.envs.utils import RandomPolicy, check_env_specs

from torchrl_tawm import FixedDt, Latency, LogUniformDt, UniformDt, VariableDtTransform


def pendulum(*transforms_before, **kwargs):
    base = GymEnv("Pendulum-v1", max_episode_steps=10_000)
    transforms = [*transforms_before, VariableDtTransform(kwargs.pop("sampler"), **kwargs)]
    return TransformedEnv(base, Compose(*transforms))


def random_rollout(env, n, seed=0):
    env.set_seed(seed)
    torch.manual_seed(seed)
    return env.rollout(n, policy=RandomPolicy(env.action_spec), break_when_any_done=False)


def replay_on_gymnasium(td, latency, dt, scale=1.0):
    """Pendulum stepped by hand: the previous action for ℓ, the new one for Δt - ℓ."""
    sim = gym.make("Pendulum-v1").unwrapped
    sim.reset(seed=0)
    first = td["observation"][0].double().numpy()
    sim.state = np.array([np.arctan2(first[1], first[0]), first[2]])
    previous = np.zeros(1, dtype=np.float32)
    observations, rewards = [], []
    for action in td["action"].numpy() * scale:
        sim.dt = float(np.float32(latency))
        _, r1, *_ = sim.step(previous)
        sim.dt = float(np.float32(dt) - np.float32(latency))
        observation, r2, *_ = sim.step(action)
        previous = action
        observations.append(observation)
        rewards.append((latency * r1 + (dt - latency) * r2) / dt)
    return np.array(observations), np.array(rewards)


def test_latency_runs_the_previous_action_then_the_new_one():
    env = pendulum(sampler=FixedDt(0.05), latency=0.02, max_time=1.0)
    td = random_rollout(env, 20)
    observations, rewards = replay_on_gymnasium(td, 0.02, 0.05)
    np.testing.assert_allclose(td["next", "observation"].numpy(), observations, atol=1e-5)
    np.testing.assert_allclose(td["next", "reward"].squeeze(-1).numpy(), rewards, atol=1e-4)
    # the action in force when each interval starts: zero at the reset, then the previous one
    assert (td["prev_action"][0] == 0).all()
    torch.testing.assert_close(td["prev_action"][1:], td["action"][:-1])
    torch.testing.assert_close(td["next", "prev_action"], td["action"])
    assert (td["latency"] == torch.tensor(0.02)).all()
    # the episode ends at max_time of whole intervals, not of the latency phases
    assert td["next", "done"][-1].item() and not td["next", "done"][:-1].any()
    check_env_specs(env)


def test_the_action_in_force_is_in_the_policys_units_under_action_scaling():
    # Pendulum's forces lie in [-2, 2]: ActionScaling before the transform maps [-1, 1] on them
    env = pendulum(ActionScaling(), sampler=FixedDt(0.05), latency=0.01)
    td = random_rollout(env, 10)
    assert td["action"].abs().max() <= 1
    torch.testing.assert_close(td["prev_action"][1:], td["action"][:-1])
    observations, _ = replay_on_gymnasium(td, 0.01, 0.05, scale=2.0)
    np.testing.assert_allclose(td["next", "observation"].numpy(), observations, atol=1e-5)


def test_latency_with_a_zero_initial_action_differs_from_none():
    with_latency = random_rollout(pendulum(sampler=FixedDt(0.05), latency=0.04), 5)
    without = random_rollout(pendulum(sampler=FixedDt(0.05)), 5)
    torch.testing.assert_close(with_latency["action"], without["action"])
    assert not torch.allclose(with_latency["next", "observation"], without["next", "observation"])
    assert "latency" not in without.keys() and "prev_action" not in without.keys()


def test_initial_action_is_the_action_in_force_at_a_reset():
    env = pendulum(sampler=FixedDt(0.05), latency=0.02, initial_action=1.5)
    td = random_rollout(env, 3)
    assert (td["prev_action"][0] == 1.5).all()
    with pytest.raises(ValueError, match=r"initial_action=\[3.0\] lies outside the action spec"):
        pendulum(sampler=FixedDt(0.05), latency=0.02, initial_action=torch.tensor([3.0])).reset()


def test_mujoco_substeps_span_exactly_dt_with_latency():
    env = TransformedEnv(
        GymEnv("InvertedPendulum-v5"), VariableDtTransform(FixedDt(0.1), latency=0.03)
    )
    sim = env.base_env._env.unwrapped
    td = env.reset()
    start = sim.data.time
    for _ in range(4):
        td = env.step(td.set("action", torch.zeros(1)))["next"]
    assert sim.data.time - start == pytest.approx(0.4, abs=1e-7)  # Δt and ℓ are float32
    # the new action's 70 ms: one base step of frame_skip 2 at 20 ms, one at 15 ms
    assert env.transform.adapter.substep_timesteps(0.07) == pytest.approx([0.02, 0.015])


def test_dmc_physics_time_is_exact_with_latency():
    from torchrl_tawm.envs.dmc import make_dmc_env

    env = TransformedEnv(
        make_dmc_env("cartpole", "swingup", seed=0),
        VariableDtTransform(FixedDt(0.05), latency=Latency(0.37, relative=True)),
    )
    physics = env.base_env._env.physics
    td = random_rollout(env, 7)
    assert physics.data.time == pytest.approx(7 * 0.05, abs=1e-6)
    torch.testing.assert_close(td["latency"], torch.full_like(td["latency"], 0.05 * 0.37))
    check_env_specs(env)


def test_metaworld_time_is_exact_with_latency():
    from torchrl_tawm.envs.metaworld import EPISODE_DECISIONS, make_metaworld_env

    env = TransformedEnv(
        make_metaworld_env("reach", seed=0),
        VariableDtTransform(FixedDt(0.01), latency=0.004, max_steps=EPISODE_DECISIONS),
    )
    td = env.reset()
    sim = env.transform.adapter
    start = sim.sim.data.time
    for _ in range(5):
        td = env.step(td.set("action", torch.zeros(4)))["next"]
    # Meta-World's Δt is the MuJoCo timestep (the paper's): a decision spans 5 frames × 2
    # repeats of it, the latency phase 10 ℓ and the new action 10 (Δt - ℓ)
    assert sim.sim.data.time - start == pytest.approx(5 * 10 * 0.01, abs=1e-6)


def test_batched_pde_steps_each_element_through_both_phases():
    from torchrl_tawm.envs.pde import make_pde_env

    env = TransformedEnv(
        make_pde_env("allen_cahn", num_envs=3, seed=0),
        VariableDtTransform(
            FixedDt(0.1), latency=Latency(UniformDt(0.2, 0.8), relative=True, per_step=True)
        ),
    )
    td = random_rollout(env, 4)
    assert td.shape == (3, 4)
    fraction = (td["latency"] / td["dt"]).squeeze(-1)
    assert (
        (fraction > 0.2 - 1e-6) & (fraction < 0.8 + 1e-6)
    ).all() and fraction.unique().numel() == 12
    torch.testing.assert_close(td["prev_action"][:, 1:], td["action"][:, :-1])
    # by hand: the same initial states (the same seed), each element's ℓ then Δt - ℓ
    replay = make_pde_env("allen_cahn", num_envs=3, seed=0)
    replay.set_seed(0)
    replay.set_sample_time(torch.full((3,), 0.1, dtype=torch.float64), None)
    torch.testing.assert_close(replay.reset()["observation"], td["observation"][:, 0])
    previous, observations = torch.zeros_like(td["action"][:, 0]), []
    for t in range(4):
        latency = td["latency"][:, t, 0].double()
        replay.set_sample_time(latency, None)
        replay._step(td[:, t].clone().set("action", previous))
        replay.set_sample_time(0.1 - latency, None)
        observations.append(replay._step(td[:, t].clone())["observation"])
        previous = td["action"][:, t]
    torch.testing.assert_close(torch.stack(observations, 1), td["next", "observation"])


def test_a_batched_element_that_ends_within_the_latency_keeps_the_first_phase():
    from tensordict import TensorDict

    from torchrl_tawm.envs.pde import make_pde_env

    env = TransformedEnv(
        make_pde_env("allen_cahn", num_envs=2, seed=0),
        VariableDtTransform(FixedDt(0.1), latency=Latency(0.5, relative=True), max_time=10.0),
    )
    env.set_seed(0)
    start = env.reset()
    saved = env.base_env.simulator_state()
    # element 0 blows up in the latency phase: its cost leaves float32's range
    saved["state"][0] = 1e30
    env.base_env.load_simulator_state(saved)
    replay = make_pde_env("allen_cahn", num_envs=2, seed=1)
    replay.reset()
    replay.load_simulator_state(env.base_env.simulator_state())
    action = torch.full((2, env.action_spec.shape[-1]), 0.3)
    out = env.step(start.set("action", action))["next"]
    assert out["done"].squeeze(-1).tolist() == [True, False]
    # element 0: the first phase's result, unweighted (the episode ended there)
    assert out["reward"][0].item() == env.base_env.blowup_reward
    assert torch.equal(out["observation"][0], torch.zeros_like(out["observation"][0]))
    # element 1: the action in force (zero) for 0.05 s, then the new one for 0.05 s
    replay.set_sample_time(0.05)
    replay._step(TensorDict({"action": torch.zeros_like(action)}, [2]))
    second = replay._step(TensorDict({"action": action}, [2]))
    torch.testing.assert_close(out["observation"][1], second["observation"][1])
    assert torch.equal(out["prev_action"], action)
    # the episode clock counts ℓ for the element that ended within it, Δt for the other
    elapsed = env.transform.get_extra_state()["episode"]["_elapsed"]
    torch.testing.assert_close(elapsed.squeeze(-1), torch.tensor([0.05, 0.1], dtype=torch.float64))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"latency": 0.05}, r"can draw ℓ = 0.05 s, and the transform can run intervals as short"),
        ({"latency": 0.02, "jitter": 0.3}, r"intervals as short as Δt = 0.02"),
        ({"latency": Latency(0.9, relative=True), "jitter": 0.1}, None),
        ({"latency": 0.01, "latency_key": "dt"}, "must differ"),
        ({"initial_action": 0.0}, "pass latency too"),
        ({"latency": -0.01}, "latency"),
        ({"latency": "0.01"}, "a number of seconds or a DtSampler"),
    ],
)
def test_latency_bad_settings(kwargs, match):
    if match is None:  # a relative latency below 1 is below every interval, jittered or not
        VariableDtTransform(FixedDt(0.05), **kwargs)
        return
    error = TypeError if isinstance(kwargs.get("latency"), str) else ValueError
    with pytest.raises(error, match=match):
        VariableDtTransform(FixedDt(0.05), **kwargs)


def test_relative_latency_must_be_below_one():
    with pytest.raises(ValueError, match=r"fraction of the interval in \(0, 1\)"):
        Latency(UniformDt(0.5, 1.0), relative=True)


def test_evaluating_below_the_latency_is_refused():
    env = pendulum(sampler=LogUniformDt(0.02, 0.2), latency=0.01)
    env.reset()
    env.transform[-1].set_dt(0.05)
    with pytest.raises(ValueError, match="ℓ must stay below every Δt"):
        env.transform[-1].set_dt(0.01)
    assert env.transform[-1].sampler.high == 0.05  # the refused sampler was not kept


def test_latency_draws_are_seeded_and_resume_from_state_dict():
    def make():
        latency = Latency(UniformDt(0.1, 0.9), relative=True, per_step=True)
        return pendulum(sampler=LogUniformDt(0.01, 0.2), latency=latency, max_time=100.0)

    assert_seeded_and_resumed(make, "latency")


def test_per_episode_latency_is_constant_within_the_episode():
    env = pendulum(sampler=FixedDt(0.05), latency=Latency(UniformDt(0.005, 0.04)), max_time=0.5)
    env.set_seed(2)
    td = env.rollout(30, break_when_any_done=False)
    per_episode = [td["latency"][:10], td["latency"][10:20], td["latency"][20:]]
    assert all(chunk.unique().numel() == 1 for chunk in per_episode)
    assert len({chunk[0].item() for chunk in per_episode}) == 3
