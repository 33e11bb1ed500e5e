#!/usr/bin/env bash
# One-command GPU check of `nanou train --device cuda`, for a machine with an NVIDIA GPU:
#   scripts/cuda-check.sh [NANOU_CUDA_BINARY]
# Without an argument it builds `nanou` with `--features cuda` first (that build needs burn's
# LLVM bundle, see the README). It trains a 2-epoch teacher and a 2-epoch student on the CPU
# and on the GPU from the same data, config and seed, and fails unless every GPU epoch's
# train loss, validation loss and validation mIoU are within tolerance of the CPU run's.
#
# The tolerance: the two runs cannot agree step by step, because burn draws the initial
# weights with each backend's own generator (the CPU backend on the host, CubeCL on the GPU)
# and GPU reductions add in another order. Training on the GPU is right when it lands as close
# to the CPU run as a CPU run with another seed does: each value must be within twice the
# seed-to-seed gap of that epoch, or 5 % of the CPU value (0.02 for mIoU) where two seeds
# happen to agree. A wrong kernel (a sign, a missing gradient, NaN) misses that by far.
# The student distils from the CPU teacher in every run, so its check is of the student alone.
#
# CUDA_CHECK_DEVICE=cpu runs the same comparison with the "GPU" run on the CPU (it must pass
# exactly): a check of this script on a machine without a GPU.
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
train() { # phase name seed device [extra...]
    local phase=$1 name=$2 seed=$3 dev=$4
    shift 4
    "$nanou" train "$phase" --data "$work/data" --out "$work/$name" --config "$cfg" --epochs 2 --seed "$seed" --device "$dev" "$@" \
        >"$work/$name.log" 2>&1 || { cat "$work/$name.log" >&2; echo "cuda-check: FAIL: $name did not train" >&2; exit 1; }
}
teacher="$work/teacher-cpu/best.ckpt"
time_of() { local t0=$SECONDS; "$@"; echo $((SECONDS - t0)); }
s_cpu=$(time_of train teacher teacher-cpu 1 cpu)
train teacher teacher-cpu2 2 cpu
s_gpu=$(time_of train teacher teacher-gpu 1 "$device")
train student student-cpu 1 cpu --teacher "$teacher"
train student student-cpu2 2 cpu --teacher "$teacher"
train student student-gpu 1 "$device" --teacher "$teacher"

# compare RUN: each epoch's train_loss, val_loss and val_miou of RUN-gpu against RUN-cpu.
compare() {
    paste -d, "$work/$1-cpu/metrics.csv" "$work/$1-cpu2/metrics.csv" "$work/$1-gpu/metrics.csv" | awk -F, -v run="$1" '
        NR == 1 { next }
        {
            for (c = 2; c <= 4; c++) {
                ref = $c; other = $(c + 6); gpu = $(c + 12); name = (c == 2 ? "train_loss" : c == 3 ? "val_loss" : "val_miou")
                floor = (c == 4 ? 0.02 : 0.05 * (ref < 0 ? -ref : ref))
                gap = other - ref; if (gap < 0) gap = -gap
                tol = 2 * gap; if (tol < floor) tol = floor
                d = gpu - ref; if (d < 0) d = -d
                ok = (d <= tol)
                printf "%-8s epoch %d %-10s cpu %.5f  gpu %.5f  |diff| %.5f  tol %.5f  %s\n", run, $1, name, ref, gpu, d, tol, ok ? "ok" : "FAIL"
                if (!ok) bad = 1
            }
        }
        END { exit bad }'
}
status=0
compare teacher || status=1
compare student || status=1
echo "cuda-check: device $device; 2-epoch teacher took ${s_cpu} s on the CPU, ${s_gpu} s on $device"
if ((status)); then
    echo "cuda-check: FAIL (runs kept in $work)" >&2
    exit 1
fi
echo "cuda-check: ok"
rm -rf "$work"
