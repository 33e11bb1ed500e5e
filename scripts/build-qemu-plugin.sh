#!/usr/bin/env bash
# Builds QEMU's TCG `insn` plugin (instruction counter) against the installed QEMU, or with
# `insn_by_pc` our own plugin (scripts/qemu-plugins/insn_by_pc.c: executions per guest address,
# for scripts/mcu-measure.sh --per-op) against the same QEMU's plugin header.
#
# Debian ships no plugin binaries, and a plugin must be built against the plugin API header of
# the *same* QEMU version, so we fetch the upstream tarball of the installed Debian version and
# compile only tests/tcg/plugins/insn.c. Idempotent: prints the path of libinsn.so and exits
# early when it is already built for this QEMU version.
#
# Usage: scripts/build-qemu-plugin.sh [insn|insn_by_pc]   (prints the .so path on stdout)
# Env:   NANOU_QEMU_PLUGIN_DIR  cache folder (default <repo>/target/qemu-plugin)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cache="${NANOU_QEMU_PLUGIN_DIR:-$root/target/qemu-plugin}"
plugin="${1:-insn}"
case "$plugin" in
    insn|insn_by_pc) ;;
    *) echo "build-qemu-plugin: unknown plugin '$plugin' (insn|insn_by_pc)" >&2; exit 2 ;;
esac

if ! command -v qemu-system-arm >/dev/null; then
    echo "build-qemu-plugin: qemu-system-arm is not installed; run scripts/mcu-setup.sh" >&2
    exit 1
fi
version="$(dpkg-query -W -f='${Version}' qemu-system-arm)"
# Debian version "1:10.0.2+ds-2+deb13u1~bpo12+1" -> upstream "10.0.2".
upstream="${version#*:}"
upstream="${upstream%%+*}"
upstream="${upstream%%-*}"
# The build flags are part of the cache key, so a changed recipe rebuilds.
so="$cache/$upstream-noassert/libinsn.so"
own="$root/scripts/qemu-plugins/insn_by_pc.c"
if [[ "$plugin" == insn_by_pc ]]; then
    header="$(ls -d "$cache"/src/qemu-"$upstream"*/include/qemu 2>/dev/null | head -n1 || true)"
    if [[ -z "$header" ]]; then
        # The header comes with the insn plugin's source: build that first.
        "$0" insn >/dev/null
        header="$(ls -d "$cache"/src/qemu-"$upstream"*/include/qemu | head -n1)"
    fi
    so="$cache/$upstream-noassert/libinsn_by_pc.so"
    if [[ ! -f "$so" || "$own" -nt "$so" ]]; then
        mkdir -p "$(dirname "$so")"
        gcc -O2 -Wall -shared -fPIC $(pkg-config --cflags glib-2.0) -I"$header" "$own" -o "$so.tmp" \
            $(pkg-config --libs glib-2.0)
        mv "$so.tmp" "$so"
    fi
    echo "$so"
    exit 0
fi
if [[ -f "$so" ]]; then
    echo "$so"
    exit 0
fi

mkdir -p "$cache/src" "$(dirname "$so")"
cd "$cache/src"
if ! ls qemu_"$upstream"*.orig.tar.* >/dev/null 2>&1; then
    # The .dsc/.debian parts of a backport may be gone from the mirror; the upstream tarball is
    # all we need, so tolerate apt-get's failure and check for the tarball instead.
    apt-get source --download-only "qemu=$version" >&2 || true
fi
tarball="$(ls qemu_"$upstream"*.orig.tar.* 2>/dev/null | head -n1 || true)"
if [[ -z "$tarball" ]]; then
    echo "build-qemu-plugin: could not download the qemu $version source (needs a deb-src entry;" \
        "scripts/mcu-setup.sh adds one)" >&2
    exit 1
fi
# The plugin's location moved between QEMU releases (tests/plugin -> tests/tcg/plugins).
members="$(tar -tf "$tarball" | grep -E '/(tests/plugin|tests/tcg/plugins|contrib/plugins)/insn\.c$|/include/qemu/qemu-plugin\.h$')"
# shellcheck disable=SC2086
tar -xf "$tarball" $members
srcdir="$(echo "$members" | head -n1 | cut -d/ -f1)"
insn_c="$(echo "$members" | grep 'insn\.c$' | head -n1)"

# G_DISABLE_ASSERT: insn.c's vcpu_init self-test asserts that every register reads back
# non-empty, which fails on riscv32 `virt` (some CSRs read as 0 bytes) and aborts QEMU. The
# assertion tests the plugin API, not the instruction count, so it is compiled out.
gcc -O2 -DG_DISABLE_ASSERT -shared -fPIC $(pkg-config --cflags glib-2.0) -I"$srcdir/include/qemu" \
    "$insn_c" -o "$so.tmp" $(pkg-config --libs glib-2.0)
mv "$so.tmp" "$so"
echo "$so"
