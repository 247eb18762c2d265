"""Each benchmark script runs at its smallest size and prints its comparison.

The speed targets are the scripts' own output (ratios against the upstream pieces or
reference libraries measured in the same run), never asserted here: these tests only keep
the harnesses from rotting unseen.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def bench(script: str, *args: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def test_bench_model():
    out = bench("bench_model.py", "--threads", "1", "--reps", "1", "--presets", "tiny")
    assert "upstream ms" in out and "TAWM ms" in out
    assert "plan, 1 env" in out or "plan" in out


def test_bench_batched():
    out = bench(
        "bench_batched.py", "--ks", "1", "2", "--reps", "1", "--updates", "1", "--preset", "tiny"
    )
    assert "stacked/solo" in out and "load average" in out


def test_bench_stacked_planner():
    out = bench(
        "bench_stacked_planner.py", "--ks", "1", "2", "--reps", "1", "--plans", "1",
        "--preset", "tiny",
    )  # fmt: skip
    assert "stacked/solo" in out and "seed-plans/s" in out


def test_bench_seeds():
    out = bench(
        "bench_seeds.py", "--ks", "2", "--steps", "5", "--seed-steps", "60", "--preset", "tiny",
    )  # fmt: skip
    assert "seeds=[...] seed-steps/s" in out and "load average" in out


def test_bench_collectors():
    out = bench(
        "bench_collectors.py", "--steps", "4", "--pde-steps", "2", "--rounds", "1",
        "--syncs", "1", "--setups", "single-1", "multi-1",
    )  # fmt: skip
    assert "single-1" in out and "multi-1" in out and "ratio" in out


def test_bench_metaworld():
    pytest.importorskip("metaworld")
    out = bench("bench_metaworld.py", "--reps", "1", "--episodes", "1")
    assert "speed with/without" in out


def test_bench_training():
    pytest.importorskip("metaworld")
    out = bench("bench_training.py", "--steps", "3", "--seed-steps", "200")
    assert "metaworld faucet-open" in out and "Meta-World / Pendulum steps/s" in out
    for part in ("plan", "update", "simulator", "other"):
        assert part in out


def test_bench_pde():
    if os.environ.get("TAWM_REQUIRE_CONTROLGYM", "0") in ("", "0"):
        pytest.importorskip("controlgym")
    out = bench(
        "bench_pde.py", "--tasks", "wave", "--batches", "1", "--seconds", "0.05", "--rounds", "1",
    )  # fmt: skip
    assert "environment steps per second" in out and "wave" in out
