#!/usr/bin/env python3
"""Times LiteRT 2.3.0 on a .tflite model, single thread, in one run:
XNNPACK (the default delegate), builtin optimized kernels without delegates, and BUILTIN_REF.

Usage: litert_bench.py [MODEL.tflite] [--iters N] [--input NPY] [--configs a,b] [--json]
Prints the min and median µs per invoke of each configuration (after warm-up), on the first
sample of the int8 --input .npy (default: seeded random bytes).
"""
import argparse
import json
import os
import statistics
import time

import numpy as np
from ai_edge_litert.interpreter import Interpreter, OpResolverType

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIGS = [
    ("xnnpack", OpResolverType.AUTO),
    ("builtin_optimized", OpResolverType.BUILTIN_WITHOUT_DEFAULT_DELEGATES),
    ("builtin_ref", OpResolverType.BUILTIN_REF),
]


def min_median_us(model, resolver, iters, x):
    interp = Interpreter(model_path=model, experimental_op_resolver_type=resolver, num_threads=1)
    interp.allocate_tensors()
    inp = interp.get_input_details()[0]["index"]
    interp.set_tensor(inp, x)
    for _ in range(max(10, iters // 10)):
        interp.invoke()
    times = []
    for _ in range(iters):
        t0 = time.perf_counter_ns()
        interp.invoke()
        times.append((time.perf_counter_ns() - t0) / 1000.0)
    return min(times), statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model", nargs="?", default=os.path.join(ROOT, "tests/fixtures/models/TinyAgri.tflite"))
    ap.add_argument("--iters", type=int, default=300)
    ap.add_argument("--input", help="int8 .npy (N × input shape); its first sample is timed")
    ap.add_argument("--configs", default=",".join(n for n, _ in CONFIGS), help="comma-separated subset of " + ", ".join(n for n, _ in CONFIGS))
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    probe = Interpreter(model_path=a.model)
    d = probe.get_input_details()[0]
    if a.input:
        x = np.load(a.input)[:1].reshape(d["shape"]).astype(np.int8)
    else:
        x = np.random.default_rng(0).integers(-128, 128, size=d["shape"], dtype=np.int8)
    wanted = a.configs.split(",")
    unknown = set(wanted) - {n for n, _ in CONFIGS}
    if unknown:
        ap.error(f"unknown --configs {sorted(unknown)}")
    res = {name: min_median_us(a.model, r, a.iters if name != "builtin_ref" else max(30, a.iters // 5), x) for name, r in CONFIGS if name in wanted}
    if a.json:
        print(json.dumps({"model": a.model, "min_us": {k: v[0] for k, v in res.items()}, "median_us": {k: v[1] for k, v in res.items()}}))
    else:
        for k, (lo, med) in res.items():
            print(f"{k:>18}: {lo:8.0f} min, {med:8.0f} median µs/invoke (1 thread)")


if __name__ == "__main__":
    main()
