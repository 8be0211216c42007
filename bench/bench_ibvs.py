#!/usr/bin/env python3
"""Benchmark: microseconds per IBVS control-law call, ViSP backend vs numpy backend, in one run.

Each backend computes v = -lambda L^+ (s - s*) for the same random cases (1, 3 and 5 points,
current interaction matrix, the paper's camera); the number is the best of several batches, raw
backend calls (input validation excluded) and through the validated IbvsLaw front door. Also
reports the largest |visp - numpy| over the timed cases. The last line is one JSON object with
ibvs_us_visp, ibvs_us_numpy, ibvs_max_abs_diff (1 point) and the per-size figures.

Run: scripts/eyeinhand exec python bench/bench_ibvs.py [--calls N]
"""
import argparse
import json
import time

import numpy as np

from eyeinhand.servo.backends import IbvsLaw
from eyeinhand.servo.check import settings_from_config
from eyeinhand.servo.ibvs import Gain, LawSettings


def best_us(fn, calls, repeats=5):
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e6


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000, help="calls per batch (default 2000)")
    args = parser.parse_args()
    cfg = settings_from_config()
    camera, lam = cfg["camera"], cfg["lambda"]
    rng = np.random.default_rng(cfg["seed"])
    out = {}
    for n in (1, 3, 5):
        size = np.array([camera.width - 1, camera.height - 1])
        uv, uv_desired = rng.uniform(0, 1, (n, 2)) * size, rng.uniform(0, 1, (n, 2)) * size
        if n == 1:
            uv_desired = np.array([[camera.cx, camera.cy]])
        depth, depth_desired = rng.uniform(0.2, 1.5, n), np.full(n, 0.4)
        laws = {}
        for name in ("visp", "numpy"):
            laws[name] = IbvsLaw(LawSettings(camera, Gain.constant(lam)), name)
            laws[name].set_desired(uv_desired, depth_desired)
        raw = {name: best_us(lambda b=law.backend, uv=uv, z=depth: b.compute(uv, z), args.calls)
               for name, law in laws.items()}
        full = {name: best_us(lambda law=law, uv=uv, z=depth: law.compute(uv, z), args.calls)
                for name, law in laws.items()}
        diff = float(np.abs(laws["visp"].compute(uv, depth).velocity - laws["numpy"].compute(uv, depth).velocity).max())
        print(f"{n} point(s): visp {raw['visp']:.1f} us, numpy {raw['numpy']:.1f} us per call "
              f"(ratio numpy/visp {raw['numpy'] / raw['visp']:.1f}); with validation: visp {full['visp']:.1f} us, "
              f"numpy {full['numpy']:.1f} us; max |visp - numpy| = {diff:.2g}")
        suffix = "" if n == 1 else f"_{n}pt"
        out[f"ibvs_us_visp{suffix}"] = round(raw["visp"], 2)
        out[f"ibvs_us_numpy{suffix}"] = round(raw["numpy"], 2)
        out[f"ibvs_max_abs_diff{suffix}"] = diff
        if n == 1:
            out["ibvs_us_visp_validated"] = round(full["visp"], 2)
            out["ibvs_us_numpy_validated"] = round(full["numpy"], 2)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
