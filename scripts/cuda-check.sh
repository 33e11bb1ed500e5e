#!/usr/bin/env bash
# One-command GPU check of `nanou train --device cuda`, for a machine with an NVIDIA GPU:
#   scripts/cuda-check.sh [NANOU_CUDA_BINARY]
# Without an argument it builds `nanou` with `--features cuda` first (that build needs burn's
# LLVM bundle, see the README). A teacher and then a student (distilling from that teacher)
# each train one epoch on the CPU; each is then resumed for 2 more epochs twice, on the CPU and
# on the GPU, and the check fails unless every GPU epoch's train loss, validation loss and
# validation mIoU match the CPU run's within the tolerance below.
#
# Why resume from a shared epoch: burn draws initial weights with each backend's own generator
# (host for the CPU, CubeCL on the GPU), so two fresh runs would not start from the same model.
# Resuming one checkpoint gives both devices the same weights, optimizer state, batches and
# augmentation, so what is left is float32 arithmetic in another order (GPU reductions, fused
# kernels): about 1e-6 relative per operation, grown by two epochs of updates, and, in the
# student, a last-bit difference at a fake-quantization rounding edge becomes a whole
# quantization step on that value. Hence 2 % relative on the losses and 0.02 on mIoU: far above
# that drift, far below what a wrong kernel does (a sign or a lost gradient stops the loss
# falling; NaN stops the run).
#
# CUDA_CHECK_DEVICE=cpu runs the "GPU" side on the CPU too; it must then match exactly: a check
# of this script on a machine without a GPU.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
device=${CUDA_CHECK_DEVICE:-cuda}
if [[ $# -ge 1 ]]; then
    nanou=$(realpath "$1")
else
    (cd "$root" && cargo build --release --locked -p nanou-cli --features cuda)
    nanou="${CARGO_TARGET_DIR:-$root/target}/release/nanou"
fi
work=$(mktemp -d /tmp/nanou-cuda-check.XXXXXX)
cfg="$root/tests/fixtures/tiny-train.toml"
"$nanou" synth --out "$work/data" --sequences 8 --frames 6 --seed 1 --no-jpeg >/dev/null

train() { # LOG ARGS...: one `nanou train`, its output kept in LOG
    local log=$1
    shift
    "$nanou" train "$@" --data "$work/data" --config "$cfg" >"$log" 2>&1 \
        || { cat "$log" >&2; echo "cuda-check: FAIL: nanou train $*" >&2; exit 1; }
}
# shared PHASE [ARGS...]: the common first epoch on the CPU, then 2 epochs on each device.
shared() {
    local phase=$1 t0
    shift
    train "$work/$phase-epoch0.log" "$phase" --out "$work/$phase-epoch0" --epochs 1 "$@"
    for side in cpu device; do
        local dev=cpu
        [[ $side == device ]] && dev=$device
        cp -r "$work/$phase-epoch0" "$work/$phase-$side"
        t0=$SECONDS
        train "$work/$phase-$side.log" "$phase" --out "$work/$phase-$side" --resume --epochs 3 --device "$dev" "$@"
        echo "cuda-check: $phase, 2 epochs on $dev: $((SECONDS - t0)) s"
    done
}
# compare PHASE: epochs 1 and 2 of the device run against the CPU run.
compare() {
    paste -d, "$work/$1-cpu/metrics.csv" "$work/$1-device/metrics.csv" | awk -F, -v run="$1" '
        NR <= 2 { next } # the header, and the shared epoch 0
        {
            for (c = 2; c <= 4; c++) {
                cpu = $c; dev = $(c + 6); name = (c == 2 ? "train_loss" : c == 3 ? "val_loss" : "val_miou")
                tol = (c == 4 ? 0.02 : 0.02 * (cpu < 0 ? -cpu : cpu))
                d = dev - cpu; if (d < 0) d = -d
                printf "%-8s epoch %d %-10s cpu %.6f  device %.6f  |diff| %.6f  tol %.6f  %s\n", run, $1, name, cpu, dev, d, tol, d <= tol ? "ok" : "FAIL"
                if (d > tol) bad = 1
            }
            rows++
        }
        END { if (rows != 2) { print run ": expected 2 compared epochs, got " rows; bad = 1 } exit bad }'
}

shared teacher
shared student --teacher "$work/teacher-cpu/best.ckpt"
status=0
compare teacher || status=1
compare student || status=1
if ((status)); then
    echo "cuda-check: FAIL (runs kept in $work)" >&2
    exit 1
fi
echo "cuda-check: ok (device $device)"
rm -rf "$work"
