"""The Δt sweep: evaluate trained runs at each evaluation Δt, write CSV, plot, table and verdict.

    python examples/evaluate.py runs/Pendulum-v1/tawm-euler-seed0 runs/Pendulum-v1/baseline-seed0 \
        --out results/pendulum --episodes 10

Each run is loaded from its last checkpoint (or a checkpoint path) and run with
the paper's protocol (:mod:`torchrl_tawm.evaluation`): a time-aware model is told
the Δt; a fixed-Δt baseline is evaluated twice, ``baseline-repeat`` holding its
action for the whole decision and ``baseline-adjusted`` applying its dynamics
``ceil(Δt/Δt_train)`` times per planning step (at or below the training Δt both
take one model step per decision, so those episodes are run once and recorded
under both names). ``--jitter`` and ``--latency`` evaluate under other deployment
timing (docs/transforms.md). Results go to ``<name>.csv.partial`` as episodes finish, so
an interrupted sweep keeps what it ran there; the whole sweep is renamed ``<name>.csv``
(a file of that name is always a finished sweep) and the report follows
(:func:`torchrl_tawm.report.write_report`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe.config import STATES, episode_sets  # noqa: E402
from recipe.runtime import configure_torch  # noqa: E402
from recipe.study import command_line  # noqa: E402
from recipe.sweep import EXPLORATION, sweep  # noqa: E402

from torchrl_tawm.evaluation import BASELINE_VARIANTS  # noqa: E402


def plan_dt_option(text: str) -> float | str:
    """``--plan-dt``: seconds, or ``off``."""
    if text == "off":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds or 'off', got {text!r}") from None


def plan_steps_option(text: str) -> int:
    """``--baseline-plan-steps``: a positive integer."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run directories or checkpoint paths")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--dts", type=float, nargs="+", default=None, help="evaluation Δt [s]")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--num-envs", type=int, default=5, help="episodes run side by side")
    parser.add_argument(
        "--episode-set",
        choices=episode_sets(),
        default="dev",
        help="the initial states (config.yaml's episode_seeds): dev to choose settings on, "
        "test (held out) for a headline study, final for the final test",
    )
    parser.add_argument(
        "--states",
        choices=list(STATES),
        default="shared",
        help="shared: every training seed from the same initial states; per-seed: each from its "
        "own (a claim over seeds then speaks for new states too)",
    )
    parser.add_argument("--name", default="sweep")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument(
        "--baseline-variants",
        nargs="+",
        default=list(BASELINE_VARIANTS),
        choices=list(BASELINE_VARIANTS),
        help="how a fixed-Δt baseline is run at another Δt",
    )
    parser.add_argument(
        "--plan-dt",
        type=plan_dt_option,
        default=None,
        help="time-aware planners search with model steps of max(Δt, PLAN_DT) s "
        "(TAWMPlanner.plan_dt) instead of the run's own, or at the control Δt with 'off'; "
        "recorded as <model>-plan_dt<PLAN_DT> or <model>-plan_dt-off",
    )
    parser.add_argument(
        "--baseline-plan-steps",
        type=plan_steps_option,
        default=1,
        help="fixed-Δt baselines take at least this many model steps per planning step "
        "(a search as far ahead as TAWM's with plan_dt = this times their training Δt); "
        "recorded as <model>-<variant>-plan_steps<K>",
    )
    parser.add_argument(
        "--jitter",
        type=float,
        default=None,
        help="evaluate with each decision's Δt jittered by this relative spread σ "
        "(VariableDtTransform jitter), in place of the runs' own timing",
    )
    parser.add_argument(
        "--jitter-bound",
        type=float,
        default=2.0,
        help="with --jitter, where its normal draws are truncated, in standard deviations",
    )
    parser.add_argument(
        "--latency",
        type=float,
        default=None,
        help="evaluate with commands arriving this fraction ℓ/Δt of each interval late",
    )
    parser.add_argument(
        "--planner-latency",
        choices=["auto", "on", "off"],
        default="auto",
        help="time-aware planners model the latency as their run was trained (auto), or "
        "always (on) or never (off); recorded as <model>-planner-latency-on/-off otherwise",
    )
    parser.add_argument(
        "--exploration",
        choices=list(EXPLORATION),
        default="deterministic",
        help="how the agents act: deterministic (no exploration noise, the protocol's) or "
        "random (with the noise training collects with; recorded as <model>-exploring)",
    )
    args = parser.parse_args(argv)
    configure_torch(args.threads)
    sweep(
        args.runs,
        args.out,
        eval_dts=args.dts,
        episodes=args.episodes,
        num_envs=args.num_envs,
        episode_set=args.episode_set,
        name=args.name,
        baseline_variants=tuple(args.baseline_variants),
        plan_dt=args.plan_dt,
        baseline_plan_steps=args.baseline_plan_steps,
        jitter=args.jitter,
        jitter_bound=args.jitter_bound,
        latency=args.latency,
        planner_latency=args.planner_latency,
        exploration=args.exploration,
        states=args.states,
        command=command_line(__file__, argv),
    )


if __name__ == "__main__":
    main()
