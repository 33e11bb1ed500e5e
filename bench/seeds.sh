#!/usr/bin/env bash
# Seed spread of the default recipe (not a test): one teacher, then for each student seed a KD
# student and its no-KD control (α = 0), two at a time on one thread each, every one scored on
# the test split. Prints per-seed test mIoU, mean, min, max and the paired KD − no-KD.
#
#   bench/seeds.sh [OUT_DIR]                        (default runs/seeds; rerun to resume)
#   SEEDS="1001 1002 1003 1004 1005"                student seeds (default: these five)
#   SYNTH="--sequences 20 --frames 100 --seed 1"    the data (default: the quality benchmark's)
#   SYNTH="--preset field --sequences 20 --frames 60 --seed 2" bench/seeds.sh runs/seeds-field
#   CONFIG=presets/x.toml                           a preset instead of the built-in default recipe
#   DATA=DIR                                        an existing dataset instead of SYNTH
#   NANOU=PATH                                      a built nanou (default: cargo build --release)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$(mkdir -p "${1:-$root/runs/seeds}" && cd "${1:-$root/runs/seeds}" && pwd)"
seeds=(${SEEDS:-1001 1002 1003 1004 1005})
cd "$root"
if [[ -z "${NANOU:-}" ]]; then
    cargo build --release --quiet -p nanou-cli
fi
nanou="${NANOU:-${CARGO_TARGET_DIR:-$root/target}/release/nanou}"
config=(); [[ -n "${CONFIG:-}" ]] && config=(--config "$(realpath "$CONFIG")")
data="${DATA:-$out/data}"
echo "machine: $(nproc) CPUs ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)), $(date -u +%FT%TZ), commit $(git rev-parse --short HEAD)" | tee -a "$out/times.txt"

timed() { # name, command...: runs it, logs to OUT/name.log, appends the wall time
    local name="$1" t0=$SECONDS; shift
    if "$@" > "$out/$name.log" 2>&1; then echo "$name: $(( SECONDS - t0 )) s" >> "$out/times.txt"
    else echo "$name failed, see $out/$name.log" >&2; return 1; fi
}
resume() { [[ -f "$1/last.ckpt" ]] && echo --resume || true; }

[[ -n "${DATA:-}" || -f "$data/split.json" ]] || timed synth "$nanou" synth --out "$data" ${SYNTH:---sequences 20 --frames 100 --seed 1}
timed teacher "$nanou" train teacher --data "$data" --out "$out/teacher" "${config[@]}" $(resume "$out/teacher")

student() { # kind (kd|no-kd), seed
    local dir="$out/$1-$2" alpha=()
    [[ $1 == no-kd ]] && alpha=(--alpha 0)
    RAYON_NUM_THREADS=1 timed "$1-$2" "$nanou" train student --data "$data" --teacher "$out/teacher/best.ckpt" \
        --out "$dir" --seed "$2" "${config[@]}" "${alpha[@]}" $(resume "$dir")
    "$nanou" eval --model "$dir/best.ckpt" --data "$data" --split test --json > "$dir/test.json"
}
jobs=()
for s in "${seeds[@]}"; do jobs+=("kd $s" "no-kd $s"); done
running=0
for j in "${jobs[@]}"; do
    student $j &
    if (( ++running == 2 )); then wait -n; running=$(( running - 1 )); fi
done
wait

"$nanou" eval --model "$out/teacher/best.ckpt" --data "$data" --split test --json > "$out/teacher/test.json"
python3 - "$out" "${seeds[@]}" <<'PY' | tee "$out/seeds.md"
import json, statistics, sys
out, seeds = sys.argv[1], sys.argv[2:]
miou = lambda p: json.load(open(p))["summary"]["metrics"]["miou"]
teacher = miou(f"{out}/teacher/test.json")
kd = [miou(f"{out}/kd-{s}/test.json") for s in seeds]
nk = [miou(f"{out}/no-kd-{s}/test.json") for s in seeds]
print(f"teacher FP32 test mIoU {teacher:.4f}\n")
print("| student seed | KD test mIoU | no-KD test mIoU | KD − no-KD |")
print("|---|---|---|---|")
for s, a, b in zip(seeds, kd, nk):
    print(f"| {s} | {a:.4f} | {b:.4f} | {a - b:+.4f} |")
row = lambda name, f: print(f"| {name} | {f(kd):.4f} | {f(nk):.4f} | |")
row("mean", statistics.mean); row("min", min); row("max", max)
print(f"| max − min | {max(kd) - min(kd):.4f} | {max(nk) - min(nk):.4f} | |")
d = [a - b for a, b in zip(kd, nk)]
print(f"\npaired KD − no-KD: mean {statistics.mean(d):+.4f}, KD better in {sum(x > 0 for x in d)} of {len(d)}; "
      f"teacher − KD mean: {teacher - statistics.mean(kd):.4f}")
PY
cat "$out/times.txt"
