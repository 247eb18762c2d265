"""The Δt sweep: evaluate trained runs at each evaluation Δt, write CSV, plot and table.

    python examples/evaluate.py runs/Pendulum-v1/tawm-euler-seed0 runs/Pendulum-v1/baseline-seed0 \
        --out results/pendulum --episodes 10

Each run is loaded from its last checkpoint (or a checkpoint path). A time-aware
model is told the Δt (it reads ``"dt"``). A fixed-Δt baseline is evaluated twice:
``baseline-repeat`` holds its action for the whole decision (one model step per
decision, as if Δt were its training Δt) and ``baseline-adjusted`` applies its
dynamics ``ceil(Δt/Δt_train)`` times per planning step; at or below the training
Δt both take one model step per decision, so those episodes are run once and
recorded under both names. Results are appended to the CSV as episodes finish,
so an interrupted sweep keeps what it ran.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import torch
from omegaconf import OmegaConf
from torchrl.checkpoint import Checkpoint, CheckpointError, resolve_checkpoint_path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from utils import (  # noqa: E402
    configure_torch,
    episode_steps,
    make_env,
    make_model,
    make_sampler,
    train_dt,
)

from torchrl_tawm import FixedDt  # noqa: E402
from torchrl_tawm.evaluation import (  # noqa: E402
    SweepAgent,
    closing,
    dt_sweep,
    markdown_table,
    plot_sweep,
    read_csv,
    write_csv,
)


def load_run(path: str | Path):
    """Rebuild a run's model from its checkpoint; returns ``(cfg, parts, checkpoint_path)``."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No run or checkpoint at {path}.")
    candidate = path / "checkpoints" if (path / "checkpoints").is_dir() else path
    try:
        checkpoint_path = resolve_checkpoint_path(candidate)
    except FileNotFoundError as err:
        raise FileNotFoundError(
            f"No checkpoint was found in {candidate}: train the run first."
        ) from err
    cfg = OmegaConf.create(Checkpoint.read_component(checkpoint_path, "config"))
    env = make_env(cfg, make_sampler(cfg, int(cfg.seed)), int(cfg.seed), num_envs=1)
    parts = make_model(cfg, env)
    env.close()
    try:
        Checkpoint(loss_module=parts.loss).load(checkpoint_path, components={"loss_module"})
    except (CheckpointError, RuntimeError, KeyError) as err:
        raise ValueError(
            f"The weights in {checkpoint_path} do not fit the model its config describes "
            f"(preset {cfg.model.preset!r}): {err}"
        ) from err
    return cfg, parts, checkpoint_path


def agents_for(cfg, parts, variants: tuple[str, ...] = ("repeat", "adjusted")) -> list[SweepAgent]:
    """The sweep's agents for one run: itself if time-aware, else its baseline variants."""
    planner = parts.planner
    planner.eval()
    if cfg.model.time_aware:

        def tawm_policy(dt: float):
            planner.model_steps_per_action = 1
            return planner

        return [
            SweepAgent(str(cfg.model.name), tawm_policy, str(cfg.model.integrator), int(cfg.seed))
        ]
    agents = []
    dt_train = train_dt(cfg)
    for variant in variants:
        if variant not in ("repeat", "adjusted"):
            raise ValueError(f"baseline variants are 'repeat' and 'adjusted', got {variant!r}.")

        def model_steps(dt: float, variant=variant) -> int:
            return 1 if variant == "repeat" else max(1, math.ceil(dt / dt_train * (1 - 1e-6)))

        def baseline_policy(dt: float, model_steps=model_steps):
            planner.model_steps_per_action = model_steps(dt)
            return planner

        agents.append(
            SweepAgent(
                f"{cfg.model.name}-{variant}",
                baseline_policy,
                "none",
                int(cfg.seed),
                # the same planner with as many model steps per decision is the same policy
                policy_key=lambda dt, model_steps=model_steps: (id(planner), model_steps(dt)),
            )
        )
    return agents


def sweep(
    runs: list[str],
    out: str | Path,
    *,
    eval_dts: list[float] | None = None,
    episodes: int = 10,
    num_envs: int = 5,
    env_seed: int = 12345,
    progress: bool = True,
    name: str = "sweep",
    baseline_variants: tuple[str, ...] = ("repeat", "adjusted"),
) -> list[dict]:
    """Evaluate ``runs`` over ``eval_dts``; write ``<out>/<name>.csv``, ``.png`` and ``.md``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    loaded = [load_run(run) for run in runs]
    cfg0 = loaded[0][0]
    if eval_dts is None:
        eval_dts = [float(dt) for dt in cfg0.env.eval_dts]
    # Refuse an evaluation Δt the environment cannot honour before anything runs.
    for dt in eval_dts:
        with closing(make_env(cfg0, FixedDt(dt), env_seed, num_envs=1)) as probe:
            probe.reset()
    csv_path = out / f"{name}.csv"
    records: list = []

    def save(record):
        records.append(record)
        write_csv(records, csv_path)

    for cfg, parts, _ in loaded:
        agents = agents_for(cfg, parts, tuple(baseline_variants))

        def make_eval_env(dt: float, seed: int, cfg=cfg, parts=parts):
            env = make_env(cfg, FixedDt(dt), seed, num_envs=min(num_envs, episodes))
            env.append_transform(parts.planner.make_tensordict_primer())
            return env

        with torch.no_grad():
            dt_sweep(
                make_eval_env,
                agents,
                eval_dts,
                episodes=episodes,
                max_steps=lambda dt, cfg=cfg: episode_steps(cfg, dt),
                env_seed=env_seed,
                progress=progress,
                on_record=save,
            )
    rows = read_csv(csv_path)
    train_range = (float(cfg0.env.dt_min), float(cfg0.env.dt_max))
    plot_sweep(
        rows,
        out / f"{name}.png",
        title=f"{cfg0.env.name}: Δt sweep",
        train_dt=train_range,
        train_label="time-aware training Δt range",
    )
    (out / f"{name}.md").write_text(markdown_table(rows))
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run directories or checkpoint paths")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--dts", type=float, nargs="+", default=None, help="evaluation Δt [s]")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--num-envs", type=int, default=5, help="episodes run side by side")
    parser.add_argument("--env-seed", type=int, default=12345)
    parser.add_argument("--name", default="sweep")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument(
        "--baseline-variants",
        nargs="+",
        default=["repeat", "adjusted"],
        choices=["repeat", "adjusted"],
        help="how a fixed-Δt baseline is run at another Δt",
    )
    args = parser.parse_args(argv)
    configure_torch(args.threads)
    sweep(
        args.runs,
        args.out,
        eval_dts=args.dts,
        episodes=args.episodes,
        num_envs=args.num_envs,
        env_seed=args.env_seed,
        name=args.name,
        baseline_variants=tuple(args.baseline_variants),
    )
    print((Path(args.out) / f"{args.name}.md").read_text())


if __name__ == "__main__":
    main()
