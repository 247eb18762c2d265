"""examples/train_minimal.py, run as a user runs it: it trains, evaluates, is seeded, and refuses bad flags."""

import math
import re

import pytest
from helpers import run_example

# A smoke run: the tiny preset, episodes of 0.5 s (at most 50 decisions at Δt >= 0.01 s, so one
# has ended by each log line)
STEPS, SEED_STEPS, MAX_TIME, EVAL_DTS = 150, 50, 0.5, (0.05, 0.2)
SMALL = [
    *("--steps", str(STEPS), "--seed-steps", str(SEED_STEPS), "--max-time", str(MAX_TIME)),
    *("--preset", "tiny", "--log-every", "50", "--seed", "0"),
    "--eval-dts",
    *map(str, EVAL_DTS),
]
NUMBER = r"(-?[\d.]+|nan|inf)"


def train_minimal(*args, cwd):
    result = run_example("train_minimal.py", *args, cwd=cwd)
    assert result.returncode == 0, result.stderr
    return result.stdout


def log_lines(out):
    return re.findall(
        rf"^step +(\d+)/{STEPS} .*at Δt {NUMBER} s \| updates (\d+), (.*)$", out, re.MULTILINE
    )


def final_losses(out):
    *_, (_, _, updates, losses) = log_lines(out)
    return int(updates), {k: float(v) for k, v in re.findall(rf"(\w+) {NUMBER}", losses)}


def evaluations(out):
    return {
        float(dt): (float(ret), float(avg), int(steps))
        for dt, ret, avg, steps in re.findall(
            rf"^eval Δt {NUMBER} s: return +{NUMBER}, time-averaged reward +{NUMBER} \((\d+) "
            "decisions\\)$",
            out,
            re.MULTILINE,
        )
    }


@pytest.fixture(scope="module")
def tawm_run(tmp_path_factory):
    return train_minimal(*SMALL, cwd=tmp_path_factory.mktemp("tawm"))


def test_trains_and_evaluates_at_each_dt(tawm_run):
    assert tawm_run.startswith(f"TAWM-euler, preset 'tiny': {STEPS} steps, the first {SEED_STEPS}")
    lines = log_lines(tawm_run)
    assert [int(step) for step, *_ in lines] == [50, 100, 150]
    # the seed phase's steps as one burst, then one update per step
    assert [int(updates) for _, _, updates, _ in lines] == [SEED_STEPS + 1, 101, STEPS + 1]
    # the training episodes ran at Δt drawn in the default range
    assert all(0.01 <= float(dt) <= 0.2 for _, dt, _, _ in lines)
    updates, losses = final_losses(tawm_run)
    assert set(losses) == {"loss_model", "loss_actor"}
    assert all(math.isfinite(value) for value in losses.values()), losses
    assert re.search(rf"^trained in \d+ s: {STEPS + 1} updates$", tawm_run, re.MULTILINE)

    results = evaluations(tawm_run)
    assert sorted(results) == sorted(EVAL_DTS)
    for dt, (ret, avg, steps) in results.items():
        assert steps == math.ceil(MAX_TIME / dt - 1e-9)  # max_time seconds at Δt, rounded up
        assert math.isfinite(ret) and ret < 0  # Pendulum's rewards are negative
        assert avg == pytest.approx(ret / steps, abs=1e-3)  # both printed rounded


def test_same_seed_same_figures(tawm_run, tmp_path):
    again = train_minimal(*SMALL, cwd=tmp_path)
    assert final_losses(again) == final_losses(tawm_run)
    assert evaluations(again) == evaluations(tawm_run)


def test_fixed_dt_trains_the_td_mpc2_baseline(tmp_path):
    out = train_minimal(*SMALL, "--fixed-dt", "0.1", cwd=tmp_path)
    assert out.startswith("TD-MPC2 (Δt = 0.1 s), preset 'tiny'")
    assert {float(dt) for _, dt, _, _ in log_lines(out)} == {0.1}
    assert final_losses(out)[0] == STEPS + 1
    results = evaluations(out)
    assert sorted(results) == sorted(EVAL_DTS)
    assert all(math.isfinite(ret) for ret, _, _ in results.values())


def test_a_reversed_dt_range_fails_clearly(tmp_path):
    result = run_example("train_minimal.py", "--dt-range", "0.2", "0.01", cwd=tmp_path)
    assert result.returncode == 2  # argparse's usage error
    assert (
        "error: argument --dt-range: dt_min must not exceed dt_max, got dt_min=0.2 > dt_max=0.01."
        in result.stderr
    )
    assert result.stdout == ""  # refused before anything was built
