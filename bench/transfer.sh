#!/usr/bin/env bash
# Decoder-only transfer benchmark (issue 6): synthetic `garden` → synthetic `field`.
#
#   bench/transfer.sh [OUT_DIR]        (default: a temporary folder, removed at the end)
#
# 1. garden: teacher + student (the source model);
# 2. field: one teacher, shared by both field students (its time is reported apart);
# 3. field student from scratch (the preset's schedule);
# 4. field student from the garden student with `--freeze encoder` (enc1..enc3 + bottleneck
#    fixed: only dec1..dec3 + head train), TRANSFER_EPOCHS epochs;
# 5. mIoU of both students on field's test split, and their training wall times.
#
# Env: NANOU (a built `nanou`; default: cargo build --release -p nanou-cli), PRESET (a preset
#      TOML, default presets/cpu-quick.toml), SEQUENCES / FRAMES (synthetic set size, default
#      12 × 20), TRANSFER_EPOCHS (default 4), RAYON_NUM_THREADS.
# The issue's target: transfer within 2 mIoU points of from-scratch, with ≤ 1/3 of its time.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
preset="${PRESET:-$root/presets/cpu-quick.toml}"
sequences="${SEQUENCES:-12}"
frames="${FRAMES:-20}"
transfer_epochs="${TRANSFER_EPOCHS:-4}"
if [[ $# -ge 1 ]]; then
    out="$1"
    mkdir -p "$out"
else
    out="$(mktemp -d)"
    trap 'rm -rf "$out"' EXIT
fi
if [[ -z "${NANOU:-}" ]]; then
    echo "building nanou (release) ..." >&2
    export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
    cargo build --release --quiet -p nanou-cli --manifest-path "$root/Cargo.toml"
    NANOU="$CARGO_TARGET_DIR/release/nanou"
fi

# Runs a command, appends "<label> <seconds>" to $out/times.
timed() {
    local label="$1"
    shift
    local t0 t1
    t0=$(date +%s.%N)
    "$@" >"$out/$label.log" 2>&1 || { cat "$out/$label.log" >&2; exit 1; }
    t1=$(date +%s.%N)
    echo "$label $(echo "$t1 - $t0" | bc)" >>"$out/times"
}

miou() { # checkpoint → test-split mIoU on field
    "$NANOU" eval --model "$1" --data "$out/field" --split test --json --no-oracle |
        python3 -c 'import json,sys; print(json.load(sys.stdin)["summary"]["metrics"]["miou"])'
}

echo "machine: $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%FT%TZ)" >&2
: >"$out/times"
for p in garden field; do
    [[ -d "$out/$p" ]] || "$NANOU" synth --out "$out/$p" --preset "$p" --seed 1 --sequences "$sequences" --frames "$frames" >/dev/null
done
echo "garden teacher + student (source) ..." >&2
timed garden_teacher "$NANOU" train teacher --data "$out/garden" --out "$out/garden_teacher" --config "$preset"
timed garden_student "$NANOU" train student --data "$out/garden" --out "$out/garden_student" --config "$preset" \
    --teacher "$out/garden_teacher/best.ckpt"
echo "field teacher (shared) ..." >&2
timed field_teacher "$NANOU" train teacher --data "$out/field" --out "$out/field_teacher" --config "$preset"
echo "field student from scratch ..." >&2
timed scratch "$NANOU" train student --data "$out/field" --out "$out/scratch" --config "$preset" \
    --teacher "$out/field_teacher/best.ckpt"
echo "field student, decoder-only transfer from garden ..." >&2
timed transfer "$NANOU" train student --data "$out/field" --out "$out/transfer" --config "$preset" \
    --teacher "$out/field_teacher/best.ckpt" --init "$out/garden_student/best.ckpt" --freeze encoder \
    --epochs "$transfer_epochs"

scratch_miou=$(miou "$out/scratch/best.ckpt")
transfer_miou=$(miou "$out/transfer/best.ckpt")
garden_miou=$(miou "$out/garden_student/best.ckpt")
python3 - "$out/times" "$scratch_miou" "$transfer_miou" "$garden_miou" <<'PY'
import sys
times = dict((l.split()[0], float(l.split()[1])) for l in open(sys.argv[1]))
s, t, g = map(float, sys.argv[2:5])
print(f"{'student on field test':<34} {'mIoU':>7} {'train s':>8}")
print(f"{'garden student, no transfer':<34} {g:>7.4f} {'-':>8}")
print(f"{'from scratch':<34} {s:>7.4f} {times['scratch']:>8.1f}")
print(f"{'decoder-only transfer':<34} {t:>7.4f} {times['transfer']:>8.1f}")
gap, ratio = (s - t) * 100, times['transfer'] / times['scratch']
print(f"gap {gap:+.2f} mIoU points (target ≤ 2), time ratio {ratio:.2f} (target ≤ 0.33); "
      f"field teacher {times['field_teacher']:.1f} s, shared by both")
PY
