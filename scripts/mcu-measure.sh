#!/usr/bin/env bash
# Measures the nanou firmware on an emulated MCU: instructions per inference (QEMU insn plugin,
# N vs 2N inferences so start-up cost cancels), stack high-water (painting), arena and flash.
#
# Usage: scripts/mcu-measure.sh MODEL.tflite [--target cortex-m|riscv] [--inferences N] [--fuse-upsampling] [--optimize speed|size] [--per-op]
# Prints key=value lines, then the firmware's own `nanou-report` line (of the 2N run).
# --per-op builds with `--cfg nanou_per_op` (every generated op keeps a function of its own,
# `opI_NAME`; v0 symbol names carry the kernels' const generics), so its numbers are of that
# build, and adds a table: instructions per inference by symbol (ops and the kernel helpers they
# call), from the insn_by_pc plugin's per-address counts, 2N minus N runs.
# --optimize size builds with the firmware feature optimize-size (`model!(…, optimize = size)`:
# one run-time-parametrised kernel instance per kernel kind); the profile's opt-level stays as
# the board crate sets it (3) unless CARGO_PROFILE_RELEASE_OPT_LEVEL overrides it.
# Instruction counts are a proxy for cycles on an in-order core: they are not milliseconds.
# Needs: scripts/mcu-setup.sh (QEMU, rust targets, plugin).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { echo "usage: $0 MODEL.tflite [--target cortex-m|riscv] [--inferences N] [--fuse-upsampling] [--optimize speed|size] [--per-op]" >&2; exit 2; }

model="" target="cortex-m" n=2 features=() per_op=0
while [[ $# -gt 0 ]]; do
    case "$1" in
        --target) target="${2:?--target needs a value}"; shift 2 ;;
        --inferences) n="${2:?--inferences needs a value}"; shift 2 ;;
        --fuse-upsampling) features+=(--features fuse-upsampling); shift ;;
        --optimize)
            case "${2:?--optimize needs speed or size}" in
                speed) ;;
                size) features+=(--features optimize-size) ;;
                *) echo "mcu-measure: --optimize takes speed or size, got '$2'" >&2; exit 2 ;;
            esac
            shift 2 ;;
        --per-op) per_op=1; shift ;;
        -h|--help) usage ;;
        -*) echo "mcu-measure: unknown option $1" >&2; usage ;;
        *) [[ -z "$model" ]] || usage; model="$1"; shift ;;
    esac
done
[[ -n "$model" ]] || usage
[[ -f "$model" ]] || { echo "mcu-measure: model file not found: $model" >&2; exit 1; }
[[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "mcu-measure: --inferences must be a positive integer, got '$n'" >&2; exit 2; }
model="$(cd "$(dirname "$model")" && pwd)/$(basename "$model")"

case "$target" in
    cortex-m)
        crate="$root/firmware/qemu-cortex-m"; triple="thumbv7em-none-eabihf"; bin="nanou-qemu-cortex-m"
        qemu=(qemu-system-arm -M mps2-an386) ;;
    riscv)
        crate="$root/firmware/qemu-riscv"; triple="riscv32imc-unknown-none-elf"; bin="nanou-qemu-riscv"
        qemu=(qemu-system-riscv32 -M virt -bios none) ;;
    *) echo "mcu-measure: unknown target '$target' (cortex-m|riscv)" >&2; exit 2 ;;
esac

plugin="$("$root/scripts/build-qemu-plugin.sh")"
work="$crate/target/mcu-measure"
target_dir="${CARGO_TARGET_DIR:-$crate/target}"
build_flags=(--release --quiet "${features[@]}")
if (( per_op )); then
    work="$crate/target/mcu-measure-per-op"
    # Its own target folder, so switching modes does not rebuild the normal one.
    target_dir="${CARGO_TARGET_DIR:-$crate/target}/per-op"
    # Appended to the crate's own target rustflags (cargo joins config arrays).
    build_flags+=(--config "target.$triple.rustflags=[\"--cfg\", \"nanou_per_op\", \"-C\", \"symbol-mangling-version=v0\"]")
    pc_plugin="$("$root/scripts/build-qemu-plugin.sh" insn_by_pc)"
fi
mkdir -p "$work"

# Builds the firmware for the model once; both runs use this very ELF (only the semihosting
# argument differs), so nothing but the inference count can change between them.
build() {
    (cd "$crate" && NANOU_MODEL="$model" CARGO_TARGET_DIR="$target_dir" cargo build "${build_flags[@]}") >&2
    cp "$target_dir/$triple/release/$bin" "$work/app.elf"
}

# Runs $work/app.elf for $1 inferences under QEMU with plugin $2 (default: insn); output in
# $work/run-$1.{out,log} (-$3 appended to the names when given).
run() {
    local elf="$work/app.elf" with="${2:-$plugin,inline=on}" tag="$1${3:+-$3}"
    if ! timeout 600 "${qemu[@]}" -nographic -semihosting-config "enable=on,target=native,arg=inferences=$1" \
        -kernel "$elf" -plugin "$with" -d plugin -D "$work/run-$tag.log" \
        >"$work/run-$tag.out" </dev/null; then
        echo "mcu-measure: QEMU failed for $elf:" >&2
        cat "$work/run-$tag.out" "$work/run-$tag.log" >&2
        exit 1
    fi
}

# Total executed instructions from the plugin log of run $1.
insns() {
    local v
    v="$(sed -n 's/^total insns: \([0-9][0-9]*\)$/\1/p' "$work/run-$1.log")"
    [[ -n "$v" ]] || { echo "mcu-measure: no 'total insns' in $work/run-$1.log" >&2; exit 1; }
    echo "$v"
}

# Value of key $2 in the nanou-report line of run $1.
report_field() {
    grep -o "nanou-report .*" "$work/run-$1.out" | tr ' ' '\n' | sed -n "s/^$2=//p"
}

# Sum of the sizes of ELF sections matching readelf type $2 and flag letter $3, in ELF $1.
section_bytes() {
    local total=0 size
    # readelf row after the "[Nr]" column: name type addr off size es flags ...
    for size in $(readelf -S -W "$1" | sed -n 's/^ *\[ *[0-9]*\] *//p' |
        awk -v type="$2" -v flag="$3" '$2 == type && index($7, flag) > 0 { print $5 }'); do
        total=$((total + 16#$size))
    done
    echo "$total"
}

# Sum of the sizes of the sections of ELF $1 named $2, $3, ...
named_section_bytes() {
    local elf="$1" total=0 size
    shift
    for size in $(readelf -S -W "$elf" | sed -n 's/^ *\[ *[0-9]*\] *//p' |
        awk -v names=" $* " 'index(names, " " $1 " ") > 0 { print $5 }'); do
        total=$((total + 16#$size))
    done
    echo "$total"
}

# Flash of the measurement harness in ELF $1, by symbol: start-up code and vector table,
# semihosting, the text formatting of the report and of panics, and the firmware's report,
# stack and command-line modules. The entry function (`main`) is not counted, as the compiler
# inlines the model's row pipeline into it. The rest of model_flash_bytes is the model and the
# engine (engine_flash_bytes): generated code, weights, kernels, the memcpy family, and the
# unnamed constants nm cannot attribute.
harness_flash_bytes() {
    local re='^(cortex_m|cortex_m_rt|cortex_m_semihosting|riscv|riscv_rt|riscv_semihosting)::|core::fmt|core::panicking|panic|rust_begin_unwind|as core::fmt::|^(__INTERRUPTS|__EXCEPTIONS|__RESET_VECTOR|Reset|__pre_init)$|^(HardFault|DefaultHandler|_start|_setup_interrupts|_default)|nanou_fw::(report|stack|cmdline)::|^nanou_qemu_[a-z_]+::fail$'
    local total=0 addr size type name
    while read -r addr size type name; do
        [[ "$type" =~ ^[tTrR]$ && "$name" =~ $re ]] && total=$((total + 16#$size))
    done < <(nm -S -C "$1")
    echo "$total"
}

# Prints instructions per inference by function symbol of ELF $1: the insn_by_pc counts of the
# 2N run ($3) minus those of the N run ($2), over $4, each address attributed to the symbol whose
# range holds it (Thumb symbols have bit 0 set). Largest first, with the share of the total.
per_op_table() {
    nm -S -C --defined-only "$1" | awk '$3 ~ /^[tTwW]$/' >"$work/symbols.txt"
    awk -v n="$4" '
        function hex(s,   v, i) { v = 0; for (i = 1; i <= length(s); i++) v = v * 16 + index("0123456789abcdef", substr(s, i, 1)) - 1; return v }
        FILENAME == ARGV[1] {
            ns++; lo[ns] = hex($1) - hex($1) % 2; hi[ns] = lo[ns] + hex($2)
            name = $0; sub(/^[0-9a-f]+ [0-9a-f]+ [tTwW] /, "", name); sym[ns] = name; next
        }
        { cnt[$2] += (FILENAME == ARGV[3] ? $3 : -$3) }
        END {
            for (pc in cnt) {
                if (cnt[pc] == 0) continue
                a = hex(pc); who = "(no symbol)"
                for (i = 1; i <= ns; i++) if (a >= lo[i] && a < hi[i]) { who = sym[i]; break }
                by[who] += cnt[pc]; total += cnt[pc]
            }
            printf "per_op_total=%d\n", total / n
            for (w in by) if (by[w] != 0) printf "per_op %11d %5.1f%% %s\n", by[w] / n, 100 * by[w] / total, w | "sort -k2,2nr"
        }' "$work/symbols.txt" "$2" "$3"
}

n2=$((2 * n))
build
run "$n"; run "$n2"
for k in "$n" "$n2"; do
    [[ "$(report_field "$k" inferences)" == "$k" ]] || {
        echo "mcu-measure: run $k: firmware did not take the inference count:" >&2
        cat "$work/run-$k.out" >&2; exit 1; }
done
grep -q "nanou-report " "$work/run-$n2.out" || {
    echo "mcu-measure: firmware printed no nanou-report line:" >&2; cat "$work/run-$n2.out" >&2; exit 1; }

i1="$(insns "$n")"; i2="$(insns "$n2")"
delta=$((i2 - i1))
if (( delta <= 0 )); then
    echo "mcu-measure: 2N run executed no more instructions than the N run ($i2 vs $i1)" >&2
    exit 1
fi
elf="$work/app.elf"
# PROGBITS+ALLOC = what is stored in flash (code, constants, .data's initial image);
# .data + .bss + .uninit = static RAM (by name: riscv-rt also emits NOBITS .heap/.stack
# placeholders spanning the free RAM, which are not static allocations).
flash=$(section_bytes "$elf" PROGBITS A)
text=$(section_bytes "$elf" PROGBITS X)
ram=$(named_section_bytes "$elf" .data .bss .uninit)
stack=$(report_field "$n2" stack_peak_bytes)
arena=$(report_field "$n2" arena_bytes)
fw_model=$(report_field "$n2" model)
if [[ "$fw_model" != "$(basename "$model" .tflite)" ]]; then
    echo "mcu-measure: note: the firmware ran workload '$fw_model', not $(basename "$model")" >&2
fi

echo "target=$target"
echo "model=$model"
echo "instructions_per_inference=$((delta / n))"
echo "instructions_startup=$((i1 - delta))"
echo "stack_peak_bytes=$stack"
echo "arena_bytes=$arena"
echo "static_ram_bytes=$ram"
echo "peak_ram_bytes=$((ram + stack))"
echo "flash_bytes=$flash"
echo "text_bytes=$text"
# The measurement firmware also stores its test image in flash; that is not part of the model.
image=$(nm -S "$elf" | awk '$4 ~ /workload5INPUT/ { print $2 }' | head -n1)
if [[ -n "$image" ]]; then
    echo "input_image_flash_bytes=$((16#$image))"
    echo "model_flash_bytes=$((flash - 16#$image))"
    harness=$(harness_flash_bytes "$elf")
    echo "harness_flash_bytes=$harness"
    echo "engine_flash_bytes=$((flash - 16#$image - harness))"
fi
grep -o "nanou-report .*" "$work/run-$n2.out"
if (( per_op )); then
    run "$n" "$pc_plugin" pc; run "$n2" "$pc_plugin" pc
    per_op_table "$elf" "$work/run-$n-pc.log" "$work/run-$n2-pc.log" "$n"
fi

# Pixel-level check against LiteRT's reference kernels (BUILTIN_REF) on the same test image
# (xorshift32, seed from firmware/nanou-fw/src/workload.rs). Python: $NANOU_ORACLE_PYTHON, else
# <repo>/.venv/bin/python; missing is an error unless NANOU_SKIP_ORACLE=1.
py="${NANOU_ORACLE_PYTHON:-$root/.venv/bin/python}"
seed="$(sed -n 's/^pub const INPUT_SEED: u32 = \(0x[0-9a-f_]*\);.*/\1/p' "$root/firmware/nanou-fw/src/workload.rs" | tr -d _)"
if [[ ! -x "$py" ]]; then
    if [[ "${NANOU_SKIP_ORACLE:-}" == "1" ]]; then
        echo "mcu-measure: note: NANOU_SKIP_ORACLE=1, LiteRT check skipped" >&2
        exit 0
    fi
    echo "mcu-measure: no oracle python at $py: run scripts/oracle-venv.sh (or set NANOU_SKIP_ORACLE=1)" >&2
    exit 1
fi
[[ -n "$seed" ]] || { echo "mcu-measure: cannot read INPUT_SEED from firmware/nanou-fw/src/workload.rs" >&2; exit 1; }
want="$("$py" - "$model" "$seed" <<'PY'
import sys
import numpy as np
from ai_edge_litert.interpreter import Interpreter, OpResolverType

model, seed = sys.argv[1], int(sys.argv[2], 0)
it = Interpreter(model_path=model, experimental_op_resolver_type=OpResolverType.BUILTIN_REF)
it.allocate_tensors()
inp, out = it.get_input_details()[0], it.get_output_details()[0]
s, vals = seed, []
for _ in range(int(np.prod(inp["shape"]))):
    s ^= (s << 13) & 0xFFFFFFFF
    s ^= s >> 17
    s ^= (s << 5) & 0xFFFFFFFF
    vals.append(s >> 24)
it.set_tensor(inp["index"], np.array(vals, dtype=np.uint8).view(np.int8).reshape(inp["shape"]))
it.invoke()
h = 0x811C9DC5
for b in it.get_tensor(out["index"]).reshape(-1).view(np.uint8).tobytes():
    h = ((h ^ b) * 0x01000193) & 0xFFFFFFFF
print(f"{h:08x}")
PY
)"
got="$(report_field "$n2" output_fnv1a)"
echo "litert_ref_fnv1a=$want"
if [[ "$got" == "$want" ]]; then
    echo "matches_litert=true"
else
    echo "matches_litert=false"
    echo "mcu-measure: firmware output ($got) differs from LiteRT BUILTIN_REF ($want)" >&2
    exit 1
fi
