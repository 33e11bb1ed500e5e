#!/usr/bin/env bash
# Training quality benchmark (issue "Training in Rust", not a test): the default synthetic
# terrain, 2,000 frames in 20 sequences, on this machine's cores:
#   teacher (presets/cpu-quick.toml) → student by QAD + KD (presets/cpu-bench.toml, the
#   cpu-quick-class student schedule tuned on validation for this benchmark) and, side by side
#   with it, the same student by QAD without KD (cpu-bench with alpha = 0)
# then each is scored on the test split. Prints per-phase wall time and a result table.
#
#   bench/quality.sh [OUT_DIR]        (default runs/quality; rerun to resume)
#   STUDENT_SEED=45 bench/quality.sh runs/quality-s45   (students' base seed: candidates 45, 46, 47;
#                                     one seed alone swings by ~0.1 mIoU, see bench/README.md)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/runs/quality}"
mkdir -p "$out"
cd "$root"
cargo build --release --quiet -p nanou-cli
nanou="${CARGO_TARGET_DIR:-$root/target}/release/nanou"
teacher_preset="$root/presets/cpu-quick.toml"
preset="$root/presets/cpu-bench.toml"
# The no-KD control: the same student preset with the distillation weight at 0.
sed 's/^alpha = .*/alpha = 0.0/' "$preset" > "$out/cpu-bench-no-kd.toml"

phase() { # name, command...
    local name="$1" t0; shift
    t0=$(date +%s)
    "$@" 2>&1 | tr '\r' '\n' | grep -v '^\s*$' | tail -n 3
    echo "phase $name: $(( $(date +%s) - t0 )) s" | tee -a "$out/times.txt"
}

# Appended, not truncated: a resumed benchmark keeps the times of its earlier runs.
echo "machine: $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%FT%TZ)" | tee -a "$out/times.txt"
[[ -f "$out/data/split.json" ]] || phase synth "$nanou" synth --out "$out/data" --sequences 20 --frames 100 --seed 1
resume() { [[ -f "$1/last.ckpt" ]] && echo --resume || true; }
seed=(); [[ -n "${STUDENT_SEED:-}" ]] && seed=(--seed "$STUDENT_SEED")
phase teacher "$nanou" train teacher --data "$out/data" --out "$out/teacher" --config "$teacher_preset" $(resume "$out/teacher")
# A student epoch gains little from a second thread (~35 s with two, ~31 s with one on this
# 2-core machine), so the two students train side by side, one thread each.
export RAYON_NUM_THREADS=1
phase student_kd "$nanou" train student --data "$out/data" --out "$out/student-kd" --config "$preset" \
    --teacher "$out/teacher/best.ckpt" "${seed[@]}" $(resume "$out/student-kd") &
kd=$!
phase student_no_kd "$nanou" train student --data "$out/data" --out "$out/student-no-kd" --config "$out/cpu-bench-no-kd.toml" \
    --teacher "$out/teacher/best.ckpt" "${seed[@]}" $(resume "$out/student-no-kd") &
no_kd=$!
wait "$kd"
wait "$no_kd"

echo "| model | test mIoU | F1 |"
echo "|---|---|---|"
for m in teacher student-kd student-no-kd; do
    "$nanou" eval --model "$out/$m/best.ckpt" --data "$out/data" --split test --json > "$out/$m.eval.json"
    python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); m=d["summary"]["metrics"]; print("| %s (%s) | %.4f | %.4f |" % (sys.argv[2], d["kind"], m["miou"], m["f1"]))' "$out/$m.eval.json" "$m"
done
# The students run side by side: the wall time is the teacher's plus the longer student's.
awk '/^phase/ {t[$2] += $3}
    END {kd = t["student_kd:"]; nk = t["student_no_kd:"];
         printf "wall time: synth %d s, teacher %d s, students %d s (side by side)\n", t["synth:"], t["teacher:"], (kd > nk ? kd : nk)}' "$out/times.txt"
