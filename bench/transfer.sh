#!/usr/bin/env bash
# Decoder-only transfer benchmark (issue 6): synthetic `garden` → synthetic `field`.
#
#   bench/transfer.sh [OUT_DIR]        (default: a temporary folder, removed at the end)
#
# 1. garden: teacher + student (the source model);
# 2. field: one teacher, shared by both field students (its time is reported apart);
# 3. field student from scratch (the preset's schedule);
# 4. field student from the garden student with `--freeze encoder` (enc1..enc3 fixed; the
#    bottleneck, dec1..dec3 and the head train), TRANSFER_EPOCHS epochs at the fine-tuning
#    learning rate TRANSFER_LR (the preset's student lr is for training from scratch);
# 5. mIoU of the students on field's test split (one or two sequences: noisy) and on an unseen
#    field set (another seed, the 140 frames of its train split), and training wall times.
#
# Env: NANOU (a built `nanou`; default: cargo build --release -p nanou-cli), PRESET (a preset
#      TOML, default presets/default.toml), SEQUENCES / FRAMES (synthetic set size, default
#      12 × 20), TRANSFER_EPOCHS (default 10), TRANSFER_LR (default 1e-3), FREEZE (default
#      encoder), RAYON_NUM_THREADS.
# The issue's target: transfer within 2 mIoU points of from-scratch, with ≤ 1/3 of its time.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
preset="${PRESET:-$root/presets/default.toml}"
sequences="${SEQUENCES:-12}"
frames="${FRAMES:-20}"
transfer_epochs="${TRANSFER_EPOCHS:-10}"
transfer_lr="${TRANSFER_LR:-1e-3}"
freeze="${FREEZE:-encoder}"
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

miou() { # checkpoint, dataset, split → mIoU
    "$NANOU" eval --model "$1" --data "$2" --split "$3" --json --no-oracle |
        python3 -c 'import json,sys; print(json.load(sys.stdin)["summary"]["metrics"]["miou"])'
}

echo "machine: $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%FT%TZ)" >&2
: >"$out/times"
for p in garden field; do
    [[ -d "$out/$p" ]] || "$NANOU" synth --out "$out/$p" --preset "$p" --seed 1 --sequences "$sequences" --frames "$frames" >/dev/null
done
[[ -d "$out/unseen" ]] || "$NANOU" synth --out "$out/unseen" --preset field --seed 99 --sequences 10 --frames 20 >/dev/null
# The transfer preset: the same, with the student's learning rate set to TRANSFER_LR.
awk -v lr="$transfer_lr" '/^\[/ { sec = $0 } sec == "[student]" && /^lr *=/ { $0 = "lr = " lr } { print }' \
    "$preset" >"$out/transfer.toml"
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
timed transfer "$NANOU" train student --data "$out/field" --out "$out/transfer" --config "$out/transfer.toml" \
    --teacher "$out/field_teacher/best.ckpt" --init "$out/garden_student/best.ckpt" --freeze "$freeze" \
    --epochs "$transfer_epochs"

rows=()
for m in garden_student scratch transfer; do
    rows+=("$m" "$(miou "$out/$m/best.ckpt" "$out/field" test)" "$(miou "$out/$m/best.ckpt" "$out/unseen" train)")
done
python3 - "$out/times" "${rows[@]}" <<'PY'
import sys
times = dict((l.split()[0], float(l.split()[1])) for l in open(sys.argv[1]))
r = sys.argv[2:]
m = {r[i]: (float(r[i + 1]), float(r[i + 2])) for i in range(0, len(r), 3)}
names = {"garden_student": "garden student, no transfer", "scratch": "from scratch", "transfer": "decoder-only transfer"}
print(f"{'student':<30} {'field test mIoU':>15} {'unseen field mIoU':>18} {'train s':>8}")
for k, label in names.items():
    t = f"{times[k]:.1f}" if k in times and k != "garden_student" else "-"
    print(f"{label:<30} {m[k][0]:>15.4f} {m[k][1]:>18.4f} {t:>8}")
gap = (m["scratch"][1] - m["transfer"][1]) * 100
ratio = times["transfer"] / times["scratch"]
print(f"unseen-field gap {gap:+.2f} mIoU points (target ≤ 2), time ratio {ratio:.2f} (target ≤ 0.33); "
      f"field teacher {times['field_teacher']:.1f} s, shared by both")
PY
