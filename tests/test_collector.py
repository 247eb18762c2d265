import torch
from torchrl.collectors import Collector
from torchrl.data import Unbounded
from torchrl.envs import Compose, GymEnv, InitTracker, TensorDictPrimer, TransformedEnv

from torchrl_tawm import TAWMPlanner, TAWMWorldModel, make_policy_prior, make_q_ensemble


def test_planner_as_collector_policy():
    torch.manual_seed(0)
    wm = TAWMWorldModel(3, 1, 16, encoder_dim=32, mlp_dim=32)
    planner = TAWMPlanner(
        wm,
        make_policy_prior(16, 1, mlp_dim=32),
        make_q_ensemble(16, 1, mlp_dim=32, num_q=2),
        num_samples=16,
        num_elites=4,
        num_pi_trajs=4,
        iterations=2,
    )
    # a constant "dt" stands in for VariableDtTransform (written in parallel)
    env = TransformedEnv(
        GymEnv("Pendulum-v1"),
        Compose(
            TensorDictPrimer(dt=Unbounded(shape=(1,)), default_value=0.05),
            InitTracker(),
            planner.make_tensordict_primer(),
        ),
    )
    collector = Collector(env, planner, frames_per_batch=4, total_frames=4)
    batch = next(iter(collector))
    collector.shutdown()
    assert batch["action"].shape == (4, 1)
    assert batch["is_init"][0].item() and not batch["is_init"][1:].any()
    # (collectors drop private keys from their output: check the warm start on a rollout)
    rollout = env.rollout(4, planner)
    # the fitted mean is carried to the next step as the warm start
    torch.testing.assert_close(
        rollout["_tdmpc2_prev_mean"][1:], rollout["next", "_tdmpc2_prev_mean"][:-1]
    )
    assert rollout["_tdmpc2_prev_mean"][1:].abs().sum() > 0
