"""Train TAWM (or the fixed-Δt TD-MPC2 baseline) with TorchRL's TdMpc2Trainer.

    python examples/train.py                                  # TAWM-Euler on Pendulum, Δt ~ U[0.01, 0.2]
    python examples/train.py model=baseline                   # TorchRL's TD-MPC2 at Δt = 0.05 s
    python examples/train.py model.integrator=rk4 seed=1
    python examples/train.py resume=true                      # continue run_dir's last checkpoint
    python examples/train.py 'seeds=[0,1,2,3]'                # 4 seeds in one process, stacked updates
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

from recipe.seeds import train_seeds  # noqa: E402
from recipe.training import train  # noqa: E402


@hydra.main(config_path="config", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    if cfg.get("seeds") is not None:
        summaries = train_seeds(cfg)
        unfinished = [s for s in summaries if s["collected_frames"] < cfg.total_steps]
        for summary in summaries:
            print(f"Finished {cfg.model.name} in {summary['run_dir']}: {summary}")
        if unfinished:
            sys.exit(
                f"{cfg.model.name} seeds {list(cfg.seeds)} stopped at step "
                f"{unfinished[0]['collected_frames']} of total_steps={cfg.total_steps}; "
                "resume=true continues them."
            )
        return
    summary = train(cfg)
    if summary.get("stopped_by_signal") and summary["collected_frames"] < cfg.total_steps:
        print(f"Stopped {cfg.model.name} in {cfg.run_dir}: {summary}")
        # An unfinished run exits nonzero, so that main_job.py does not go on to evaluate it.
        sys.exit(
            f"{cfg.model.name} stopped by a signal at step {summary['collected_frames']} of "
            f"total_steps={cfg.total_steps}; resume=true continues it from {cfg.run_dir}."
        )
    print(f"Finished {cfg.model.name} in {cfg.run_dir}: {summary}")


if __name__ == "__main__":
    main()
