#!/usr/bin/env bash
# Asks: Tiny fixed-seed runs whose bytes show a refactor changed no behaviour (superseded by tests/test_fingerprints.py).
# Behaviour proof for the redesign: tiny training runs (TAWM and baseline) and a sweep, fixed seeds.
# Usage (in the README's environment): bash studies/pendulum/redesign-proof/proof.sh REPO OUTDIR
set -euo pipefail
repo=$1; out=$2
rm -rf "$out"; mkdir -p "$out"
cd "$repo"

export PYTHONPATH=$repo
common=(model.preset=tiny seed_steps=50 seed_updates=10 batch_size=16 total_steps=200 env.episode_time=2.0 progress=false log=none checkpoint.interval=100)
python examples/train.py "${common[@]}" run_dir=$out/tawm model.name=tawm-euler dt=uniform > $out/train_tawm.log 2>&1 &
python examples/train.py "${common[@]}" run_dir=$out/base model=baseline model.name=baseline > $out/train_base.log 2>&1 &
python examples/train.py model.preset=tiny seed_steps=50 seed_updates=10 batch_size=16 total_steps=120 progress=false log=none checkpoint.interval=100 env=pde-wave dt=uniform run_dir=$out/pde > $out/train_pde.log 2>&1
wait
python - "$out" <<'PY'
import hashlib, sys, torch
from pathlib import Path
from torchrl.checkpoint import Checkpoint, resolve_checkpoint_path
out = Path(sys.argv[1])
lines = []
for run in ("tawm", "base", "pde"):
    path = resolve_checkpoint_path(out / run / "checkpoints")
    files = sorted(p for p in Path(path).rglob("*") if p.is_file())
    state = Checkpoint.read_component(path, "run_state")
    h = hashlib.sha256()
    for f in files:
        if "loss_module" in str(f.relative_to(path)):
            h.update(f.read_bytes())
    lines.append(f"{run} {path.name} run_state={state} loss_module_files_sha={h.hexdigest()[:16]}")
(out / "weights.txt").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
python examples/evaluate.py $out/tawm $out/base --out $out/sweep --dts 0.02 0.05 0.1 --episodes 3 --num-envs 3 --threads 1 > $out/sweep.log 2>&1
sha256sum $out/sweep/sweep.csv | tee $out/sweep_sha.txt
python examples/evaluate.py $out/pde --out $out/sweep_pde --dts 0.05 0.2 --episodes 2 --num-envs 2 --threads 1 > $out/sweep_pde.log 2>&1
sha256sum $out/sweep_pde/sweep.csv | tee -a $out/sweep_sha.txt
