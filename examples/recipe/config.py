"""The recipe's Hydra configuration (``examples/config``), read from code as ``train.py`` reads it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

#: the folder of ``config.yaml`` and its groups (``env``, ``model``, ``dt``, ``log``)
CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"


def config_dir_override(*dirs: str | Path) -> str:
    """The Hydra override that adds ``dirs`` to the config search path (Hydra's ``--config-dir``).

    A lab keeps its own ``model`` configs (study arms) in a folder of its own and passes this
    override to :func:`compose_config`, ``train.py`` and ``main_job.py``; a config there may
    extend the recipe's (``defaults: [tawm]``).

    Example:
        >>> config_dir_override("/tmp/arms")
        'hydra.searchpath=[file:///tmp/arms]'
    """
    return "hydra.searchpath=[" + ",".join(f"file://{Path(d).resolve()}" for d in dirs) + "]"


def config_dirs(overrides: Sequence[str] = ()) -> list[Path]:
    """:data:`CONFIG_DIR` and the folders a ``hydra.searchpath`` override among ``overrides`` adds.

    Example:
        >>> [d.name for d in config_dirs([config_dir_override("/tmp/arms"), "env=pde-wave"])]
        ['config', 'arms']
    """
    dirs = [CONFIG_DIR]
    for override in overrides:
        key, _, value = override.partition("=")
        if key.lstrip("+") == "hydra.searchpath":
            for entry in value.strip("[]").split(","):
                if entry.strip().startswith("file://"):
                    dirs.append(Path(entry.strip()[len("file://") :]))
    return dirs


def compose_config(overrides: Sequence[str] = ()) -> DictConfig:
    """``config.yaml`` with Hydra ``overrides`` applied, e.g. ``["env=pde-wave", "model=baseline"]``.

    The result holds Hydra's own node too: ``cfg.hydra.runtime.choices.env`` is the
    name of the ``env`` config chosen (``"pendulum"``).
    """
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=True)


def task_name(env_cfg: DictConfig) -> str:
    """The task an ``env`` config describes, for titles: its ``name``, else its kind and task."""
    name = env_cfg.get("name")
    return str(name) if name else f"{env_cfg.kind} {env_cfg.get('task', '')}".strip()


def episode_sets() -> list[str]:
    """The names of the sweep's sets of initial states (``config.yaml``'s ``episode_seeds``)."""
    return sorted(compose_config().episode_seeds)


#: how a sweep's initial states relate to the training seeds: ``shared`` (every training seed
#: evaluated from the same states) or ``per-seed`` (each training seed from its own)
STATES = ("shared", "per-seed")


def episode_seed(episode_set: str, training_seed: int | None = None) -> int:
    """The base seed of the sweep's initial states ``episode_set`` (``config.yaml``'s ``episode_seeds``).

    With ``training_seed`` the states are that training seed's own: the base is drawn by
    :class:`numpy.random.SeedSequence` from the set's base and the seed, so that each
    training seed (TAWM's and the baseline's of that seed alike: their episodes stay
    paired) starts from other states, and a claim over seeds speaks for new states too.

    Raises:
        ValueError: naming the sets there, if ``episode_set`` is not one of them.

    Examples:
        >>> episode_seed("dev")
        12345
        >>> episode_seed("dev", training_seed=0) != episode_seed("dev", training_seed=1)
        True
    """
    seeds = compose_config().episode_seeds
    if episode_set not in seeds:
        raise ValueError(
            f"episode_set must be one of {sorted(seeds)} (config.yaml's episode_seeds), "
            f"got {episode_set!r}."
        )
    base = int(seeds[episode_set])
    if training_seed is None:
        return base
    import numpy as np

    # 2**31 - 2**20: room for the sweep's base + 1000 k + i above it within int32 seeds
    drawn = np.random.SeedSequence([base, int(training_seed)]).generate_state(1)[0]
    return int(drawn) % (2**31 - 2**20)


def env_margin(env_cfg: DictConfig) -> float:
    """The env config's ``margin`` δ for the verdict's *not below*; ``0`` where it states none.

    Each task's margin follows one rule (docs/results.md, "How a claim is judged") and is
    stated in its config before a study runs; a task whose baseline has not been trained
    yet states ``null``, and its claims at and below the training Δt then need the
    interval above zero.
    """
    margin = env_cfg.get("margin")
    return 0.0 if margin is None else float(margin)


def env_rate_margins(env_cfg: DictConfig) -> dict[str, float]:
    """``{"success": δ}`` for a family whose episodes end in a success flag, else ``{}``.

    The env config's ``success_margins`` states δ per task by the same rule as
    :func:`env_margin` (docs/results.md); a task it does not name is judged with ``0``.
    """
    margins = env_cfg.get("success_margins")
    if margins is None:
        return {}
    margin = margins.get(str(env_cfg.get("task")))
    return {"success": 0.0 if margin is None else float(margin)}


def collector_kind(cfg: DictConfig) -> str:
    """``cfg.collector.kind``: ``"single"``, ``"multi"`` or ``"ray"``."""
    return str(cfg.collector.kind)


def num_workers(cfg: DictConfig) -> int:
    """The collector's workers: ``collector.workers`` for ``multi`` and ``ray``, else 1."""
    return 1 if collector_kind(cfg) == "single" else int(cfg.collector.workers)


#: how the seed phase's random actions are sized (``seed_action_scale``): ``None`` is
#: TD-MPC2's uniform draw in the bounds; ``"uniform"`` multiplies each draw by a scale
#: drawn uniformly in [0, 1] at every step (:class:`recipe.envs.ScaledRandomActions`)
SEED_ACTION_SCALES = (None, "uniform")
#: Settings that must be whole numbers at or above a bound: ``(key, bound, what it counts)``.
_COUNT_SETTINGS = (
    ("total_steps", 1, "environment steps to train"),
    ("checkpoint.interval", 1, "steps between checkpoints"),
    ("seed_steps", 0, "random-action steps before learning"),
    ("seed_updates", 0, "updates in the burst after the seed phase"),
)


def check_settings(cfg: DictConfig) -> None:
    """Refuse step counts that cannot describe a run, before anything is written.

    Raises:
        ValueError: naming the setting, its value and the range it must lie in.
    """
    for key, bound, meaning in _COUNT_SETTINGS:
        value = OmegaConf.select(cfg, key)
        whole = isinstance(value, int) or (isinstance(value, float) and value.is_integer())
        if isinstance(value, bool) or not whole or value < bound:
            at_least = "a positive integer" if bound == 1 else "an integer >= 0"
            raise ValueError(
                f"{key} ({meaning}) must be {at_least}, got {value!r}. "
                f"Pass e.g. {key}={max(bound, 1) * 1000}; the run wrote nothing."
            )
    ratio = OmegaConf.select(cfg, "updates_per_step")
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not 0 <= ratio < math.inf:
        raise ValueError(
            f"updates_per_step (updates per environment step) must be a number >= 0, got "
            f"{ratio!r} (a fraction spreads the updates evenly: 2.5 is five every two steps); "
            "the run wrote nothing."
        )
    scale = cfg.get("seed_action_scale")
    if scale not in SEED_ACTION_SCALES:
        raise ValueError(
            f"seed_action_scale must be one of {list(SEED_ACTION_SCALES)} (null: TD-MPC2's uniform "
            f"draw), got {scale!r}; the run wrote nothing."
        )
