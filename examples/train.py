"""Train TAWM (or the fixed-Δt TD-MPC2 baseline) with TorchRL's TdMpc2Trainer.

    python examples/train.py                                  # TAWM-Euler on Pendulum, Δt ~ U[0.01, 0.2]
    python examples/train.py model=baseline                   # TorchRL's TD-MPC2 at Δt = 0.05 s
    python examples/train.py model.integrator=rk4 seed=1
    python examples/train.py resume=true                      # continue run_dir's last checkpoint
    python examples/train.py collector=multi collector.workers=4  # 4 worker processes (docs/scale-out.md)
    python examples/train.py collector=ray collector.ray_address=auto  # Ray actors on a cluster

The run itself (the trainer, its hooks, checkpoints and exact resume) is
``recipe.training.TrainingRun``; this script composes the Hydra configuration
(``examples/config``) and runs it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe.training import train  # noqa: E402


@hydra.main(config_path="config", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    summary = train(cfg)
    print(f"Finished {cfg.model.name} in {cfg.run_dir}: {summary}")


if __name__ == "__main__":
    main()
