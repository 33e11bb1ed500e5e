#!/usr/bin/env bash
# Host latency, one thread, one run: nanou through `nanou run` over a batch (timed from outside)
# and through the library (examples/latency: min/median of N invokes on the batch's first sample,
# and the mean per sample of one run_batch over the whole batch), LiteRT + XNNPACK and LiteRT
# builtin (litert_bench.py, same first sample), ROUNDS alternations, all pinned to one core.
#
# Usage: bench/host_latency.sh [MODEL.tflite]   (default tests/fixtures/models/TinyAgri.tflite)
# Env: N (batch size and invokes per measurement, default 2000), ROUNDS (3), CORE (1),
#      NANOU_SIMD (passed to nanou: portable | avx2 | avx512 | avx512vnni; unset = the best the CPU has).
#
# `nanou run` per sample = (wall of an N-sample run - wall of a 1-sample run) / (N - 1): both
# runs pay the same process start, model load and file opening once, so the difference is
# what each further sample costs (inference, input conversion, output writing).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
MODEL="${1:-$ROOT/tests/fixtures/models/TinyAgri.tflite}"
N="${N:-2000}"
ROUNDS="${ROUNDS:-3}"
CORE="${CORE:-1}"
PY="$ROOT/.venv/bin/python"
PIN=(taskset -c "$CORE")

cargo build --release --locked --quiet -p nanou-cli --bin nanou -p nanou-engine --example latency \
    --manifest-path "$ROOT/Cargo.toml"
NANOU="$ROOT/target/release/nanou"
LATENCY="$ROOT/target/release/examples/latency"

WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
"$PY" - "$MODEL" "$N" "$WORK" <<'EOF'
import sys
import numpy as np
from ai_edge_litert.interpreter import Interpreter
model, n, work = sys.argv[1], int(sys.argv[2]), sys.argv[3]
d = Interpreter(model_path=model).get_input_details()[0]
x = np.random.default_rng(0).integers(-128, 128, size=(n, *d["shape"][1:]), dtype=np.int8)
np.save(f"{work}/batch.npy", x)
np.save(f"{work}/one.npy", x[:1])
EOF

wall_ns() { local t0; t0=$(date +%s%N); "$@" >/dev/null; echo $(($(date +%s%N) - t0)); }

echo "CPU: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; SIMD flags:" \
    "$(grep -m1 -o -w -E 'avx2|avx512f|avx512bw|avx512vl|avx512_vnni|avx_vnni' /proc/cpuinfo | sort -u | tr '\n' ' ')"
echo "nanou SIMD: ${NANOU_SIMD:-auto} → $("${PIN[@]}" "$LATENCY" "$MODEL" "$WORK/one.npy" 1 | sed 's/.*"isa": "\([a-z0-9]*\)".*/\1/')"
: > "$WORK/rounds.jsonl"
for r in $(seq 1 "$ROUNDS"); do
    one=$(wall_ns "${PIN[@]}" "$NANOU" run "$MODEL" --input "$WORK/one.npy" --output "$WORK/y1.npy" --threads 1)
    all=$(wall_ns "${PIN[@]}" "$NANOU" run "$MODEL" --input "$WORK/batch.npy" --output "$WORK/y.npy" --threads 1)
    lib=$("${PIN[@]}" "$LATENCY" "$MODEL" "$WORK/batch.npy" "$N")
    lite=$("${PIN[@]}" "$PY" "$ROOT/bench/litert_bench.py" "$MODEL" --input "$WORK/one.npy" --iters "$N" \
        --configs xnnpack,builtin_optimized --json)
    echo "{\"cli_us\": $(( (all - one) / (N - 1) ))e-3, \"lib\": $lib, \"litert\": $lite}" >> "$WORK/rounds.jsonl"
    echo "round $r: $(tail -1 "$WORK/rounds.jsonl")"
done

"$PY" - "$WORK/rounds.jsonl" <<'EOF'
import json, statistics, sys
rs = [json.loads(l) for l in open(sys.argv[1])]
med = statistics.median
rows = {
    "nanou run (per sample, wall)": ([r["cli_us"] for r in rs], [r["cli_us"] for r in rs]),
    "nanou library": ([r["lib"]["min_us"] for r in rs], [r["lib"]["median_us"] for r in rs]),
    "nanou library run_batch (mean)": ([r["lib"]["batch_us_per_sample"] for r in rs], [r["lib"]["batch_us_per_sample"] for r in rs]),
    "LiteRT XNNPACK": ([r["litert"]["min_us"]["xnnpack"] for r in rs], [r["litert"]["median_us"]["xnnpack"] for r in rs]),
    "LiteRT builtin": ([r["litert"]["min_us"]["builtin_optimized"] for r in rs], [r["litert"]["median_us"]["builtin_optimized"] for r in rs]),
}
print(f"{len(rs)} rounds; min = lowest over rounds, median = median of the rounds' medians (µs)")
summary = {k: (min(lo), med(m)) for k, (lo, m) in rows.items()}
for k, (lo, m) in summary.items():
    print(f"  {k:<30} min {lo:7.1f}  median {m:7.1f}")
x_min, x_med = summary["LiteRT XNNPACK"]
print(f"ratio nanou library / XNNPACK: min {summary['nanou library'][0] / x_min:.2f}×, median {summary['nanou library'][1] / x_med:.2f}× (time; < 1 is faster)")
print(f"ratio nanou run / XNNPACK: min {summary['nanou run (per sample, wall)'][0] / x_min:.2f}× of its min, median {summary['nanou run (per sample, wall)'][1] / x_med:.2f}× of its median")
EOF
