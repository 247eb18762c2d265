"""A trained model's prediction error on fresh data: its consistency and reward losses.

The losses are the run's own ``TAWMLoss.model_loss`` on every sub-trajectory of episodes that
the run's planner collects, evaluated without updating anything: the consistency loss (the
latents predicted over the horizon against the encoded observations that followed, TD-MPC2's
weighting) and the reward loss. ``examples/dt_max.py`` measures them across Δt;
``studies/tools/latency_model_error.py`` across the ways of modelling a late command.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDict

from recipe.envs import episode_steps, make_env
from torchrl_tawm import FixedDt, TAWMParts


def slices(rollout: TensorDict, horizon: int) -> TensorDict:
    """Every sub-trajectory of ``horizon`` transitions inside one episode of ``rollout`` ``[E, T]``."""
    if rollout.ndim == 1:  # one environment: [T]
        rollout = rollout.unsqueeze(0)
    done = rollout.get(("next", "done")).squeeze(-1)
    pieces = []
    for episode in range(rollout.shape[0]):
        ends = torch.nonzero(done[episode]).flatten()
        length = int(ends[0]) + 1 if len(ends) else rollout.shape[1]
        for start in range(length - horizon + 1):
            pieces.append(rollout[episode, start : start + horizon])
    if not pieces:
        raise ValueError(
            f"No episode of the rollout lasts the loss's horizon of {horizon} transitions: "
            "collect longer episodes."
        )
    return torch.stack(pieces)


def collect(cfg: DictConfig, parts: TAWMParts, dt: float, episodes: int, seed: int) -> TensorDict:
    """``episodes`` episodes at a fixed ``dt``, side by side, acted by the run's own planner."""
    env = make_env(cfg, FixedDt(dt), seed, num_envs=episodes)
    env.append_transform(parts.planner.make_tensordict_primer())
    env.set_seed(seed)
    torch.manual_seed(seed)
    try:
        with torch.no_grad():
            return env.rollout(episode_steps(cfg, dt), parts.planner, break_when_any_done=False)
    finally:
        env.close()


def model_error(parts: TAWMParts, rollout: TensorDict) -> dict[str, float | int]:
    """The run's consistency and reward losses on every sub-trajectory of ``rollout``."""
    sample = slices(rollout, parts.loss.horizon)
    with torch.no_grad():
        _, out = parts.loss.model_loss(sample)
    return {
        "slices": sample.shape[0],
        "consistency": float(out.get("loss_consistency")),
        "reward": float(out.get("loss_reward")),
    }
