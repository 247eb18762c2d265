"""Running and measuring episodes: one per element of a batched environment, seeded alike.

:func:`run_episodes` runs one episode in each element of an environment's batch and
measures it (return, time-averaged reward, how hard the policy acts, success);
:func:`seeded_episodes` runs as many as asked at one Δt in batches whose seeds depend
only on the episode's index, so every agent of a sweep meets the same initial states;
:func:`closing` closes an environment without leaving torch on more threads.
:func:`~torchrl_tawm.evaluation.dt_sweep` runs agents through them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import torch
from tensordict import NestedKey, TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["run_episodes", "seeded_episodes", "closing"]


def run_episodes(
    env: EnvBase,
    policy: Callable[[TensorDictBase], TensorDictBase],
    *,
    max_steps: int,
    exploration_type: ExplorationType = ExplorationType.DETERMINISTIC,
    callback: Callable[[EnvBase, TensorDictBase], Any] | None = None,
    dt_key: NestedKey | None = None,
) -> list[dict]:
    """Run one episode in each element of ``env``'s batch and measure it.

    The episode of a batch element ends at its first ``done``; its return is the
    sum of the rewards up to there, its time-averaged reward that sum divided by
    the number of steps (Δt is constant within an episode, so this is the mean of
    the reward over physical time), its ``action_rms`` the root mean square of the
    ``"action"`` entries over its steps and the action's dimensions (in the policy's
    units: before any scaling transform that sits in ``env``), and its success the
    ``"success"`` entry at the last step, where the environment has one.

    Args:
        env (EnvBase): the environment, possibly batched.
        policy (callable): the policy to run.

    Keyword Args:
        max_steps (int): the longest episode, in decisions.
        exploration_type (ExplorationType, optional): the policy's mode. Defaults
            to ``ExplorationType.DETERMINISTIC``.
        callback (callable, optional): passed to :meth:`~torchrl.envs.EnvBase.rollout`,
            which calls ``callback(env, tensordict)`` after each step but the last.
        dt_key (NestedKey, optional): where each step's span is, for episodes whose steps
            last differently (a policy that chooses them: ``VariableDtTransform``
            ``policy_dt=True``): the time-averaged reward is then ``Σ r Δt / Σ Δt``, and
            the result holds ``time`` (the episode's simulated seconds) and
            ``decisions_per_second``. Defaults to ``None`` (the mean over steps).

    Returns:
        A list with one dict (``return``, ``time_avg_reward``, ``action_rms``,
        ``success``, ``steps``) per batch element.

    Examples:
        >>> from torchrl.envs import GymEnv, SerialEnv, TransformedEnv
        >>> from torchrl.envs.utils import RandomPolicy
        >>> from torchrl_tawm import FixedDt, VariableDtTransform, run_episodes
        >>> env = SerialEnv(
        ...     2,
        ...     lambda: TransformedEnv(
        ...         GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(0.1), max_time=2.0)
        ...     ),
        ... )
        >>> _ = env.set_seed(0)
        >>> results = run_episodes(env, RandomPolicy(env.action_spec), max_steps=100)
        >>> [(r["steps"], sorted(r)) for r in results][0]
        (20, ['action_rms', 'return', 'steps', 'time_avg_reward'])
        >>> all(0 < r["action_rms"] <= 2.0 for r in results)  # Pendulum's torque bound
        True
        >>> env.close()
    """
    with set_exploration_type(exploration_type), torch.no_grad():
        td = env.rollout(
            max_steps,
            policy,
            break_when_any_done=False,
            break_when_all_done=True,
            callback=callback,
        )
    # td has shape [*batch, time]; flatten the batch.
    td = td.reshape(-1, td.shape[-1]) if td.ndim > 1 else td.unsqueeze(0)
    done = td.get(("next", "done")).reshape(td.shape[0], td.shape[1])
    reward = td.get(("next", "reward")).reshape(td.shape[0], td.shape[1])
    success = td.get(("next", "success"), None)
    action = td.get("action").reshape(td.shape[0], td.shape[1], -1).to(torch.float64)
    span = None
    if dt_key is not None:
        span = td.get(dt_key, None)
        if span is None:
            raise KeyError(f"run_episodes(dt_key={dt_key!r}): the rollout holds no {dt_key!r}.")
        span = span.reshape(td.shape[0], td.shape[1]).to(torch.float64)
    results = []
    for i in range(td.shape[0]):
        ends = torch.nonzero(done[i]).flatten()
        length = int(ends[0]) + 1 if len(ends) else td.shape[1]
        total = float(reward[i, :length].sum())
        result = {
            "return": total,
            "time_avg_reward": total / length,
            "action_rms": float(action[i, :length].square().mean().sqrt()),
            "steps": length,
        }
        if span is not None:
            time = float(span[i, :length].sum())
            weighted = (reward[i, :length].to(torch.float64) * span[i, :length]).sum()
            result["time_avg_reward"] = float(weighted) / time
            result["time"] = time
            result["decisions_per_second"] = length / time
        if success is not None:
            result["success"] = float(success.reshape(td.shape[0], td.shape[1])[i, length - 1])
        results.append(result)
    return results


@contextmanager
def closing(env: EnvBase) -> Iterator[EnvBase]:
    """Close ``env`` on exit and keep this process's torch thread count.

    TorchRL's batched environments raise the thread count by their number of
    workers when they close (undoing what a ParallelEnv takes at start, even for a
    SerialEnv, which took nothing): a sweep that opens and closes an environment per
    Δt would otherwise run on more threads than asked from its second Δt on.

    Examples:
        >>> import torch
        >>> from torchrl.envs import GymEnv, SerialEnv
        >>> from torchrl_tawm.episodes import closing
        >>> threads = torch.get_num_threads()
        >>> with closing(SerialEnv(2, lambda: GymEnv("Pendulum-v1"))) as env:
        ...     _ = env.reset()
        >>> torch.get_num_threads() == threads
        True
    """
    threads = torch.get_num_threads()
    try:
        yield env
    finally:
        env.close()
        torch.set_num_threads(threads)


def seeded_episodes(
    make_env: Callable[[float, int], EnvBase],
    policy: Callable[[TensorDictBase], TensorDictBase],
    dt: float,
    episodes: int,
    steps: int,
    env_seed: int,
    dt_index: int,
    bar: Any = None,
    exploration_type: ExplorationType = ExplorationType.DETERMINISTIC,
    dt_key: NestedKey | None = None,
) -> Iterator[dict]:
    """``episodes`` episodes of ``policy`` at ``dt``, yielded as each batch of ``make_env`` ends.

    A batch whose first episode is episode ``k`` (its environment and torch's
    generator) is seeded ``env_seed + 1000 * dt_index + k``, the same for every
    agent. An environment that seeds its element ``j`` with ``seed + j`` (a
    ``SerialEnv`` of the recipe's) so gives episode ``i`` the seed
    ``env_seed + 1000 * dt_index + i`` however the episodes are batched, and no two
    batches share an initial state. ``bar`` (tqdm's ``update``) advances by the batch's
    recorded episodes at each step, and by the rest of their ``steps`` decisions when the
    batch ends. ``exploration_type`` is the policy's mode and ``dt_key`` where each step's
    span is, for a policy that chooses it (both :func:`run_episodes`').

    Examples:
        >>> from torchrl.envs import GymEnv, TransformedEnv
        >>> from torchrl.envs.utils import RandomPolicy
        >>> from torchrl_tawm import FixedDt, VariableDtTransform
        >>> from torchrl_tawm.episodes import seeded_episodes
        >>> def make_env(dt, seed):
        ...     env = TransformedEnv(
        ...         GymEnv("Pendulum-v1"), VariableDtTransform(FixedDt(dt), max_time=1.0)
        ...     )
        ...     env.set_seed(seed)
        ...     return env
        >>> policy = RandomPolicy(make_env(0.1, 0).action_spec)
        >>> first = list(seeded_episodes(make_env, policy, 0.1, 2, 100, env_seed=0, dt_index=0))
        >>> again = list(seeded_episodes(make_env, policy, 0.1, 2, 100, env_seed=0, dt_index=0))
        >>> [r["steps"] for r in first], first == again
        ([10, 10], True)
    """
    done = 0
    while done < episodes:
        seed = env_seed + 1000 * dt_index + done
        with torch.random.fork_rng(), closing(make_env(dt, seed)) as env:
            torch.manual_seed(seed)
            width = int(env.batch_size.numel()) if len(env.batch_size) else 1
            counted = min(width, episodes - done)  # the batch's episodes that are recorded
            advanced = [0]

            def tick(env: EnvBase, td: TensorDictBase, counted=counted, advanced=advanced) -> None:
                advanced[0] += 1
                bar.update(counted)

            results = run_episodes(
                env,
                policy,
                max_steps=steps,
                exploration_type=exploration_type,
                callback=None if bar is None else tick,
                dt_key=dt_key,
            )
        if bar is not None:
            bar.update(counted * (steps - advanced[0]))
        for result in results[: episodes - done]:
            done += 1
            yield result
