"""The recipes' parts, one module per concern; the scripts in ``examples/`` import them.

- :mod:`recipe.runtime`: threads and denormals (``configure_torch``);
- :mod:`recipe.config`: the Hydra configuration under ``examples/config`` read from code;
- :mod:`recipe.envs`: the Δt sampler, episode limits and the environment of an ``env`` config;
- :mod:`recipe.models`: the model set, the replay buffer, the optimizers, a trained run's reload;
- :mod:`recipe.sweep`: the Δt sweep of trained runs (``examples/evaluate.py``);
- :mod:`recipe.study`: the study protocol's processes (``examples/main_job.py``).

The scripts import from here, never from each other.
"""
