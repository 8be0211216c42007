"""``eyeinhand servo-check``: does the ViSP binding work, and does it agree with the numpy twin?

1. compares the two backends on random cases (1-5 points, random cameras, all three interaction
   matrix types, constant and adaptive gains): velocity, error and interaction matrix;
2. simulates closed-loop convergence of a point under a pinhole camera from random starts, with each
   available backend, and checks that |e| decays as exp(-lambda t) (fitted rate vs lambda);
3. times one control-law call per backend.

Prints one JSON object with ``--json`` (keys: ok, visp_available, visp_version, cases, max_abs_diff, max_rel_diff,
us_visp, us_numpy, convergence_runs, converged, decay_rate_max_rel_err, and ``case`` with ``--case``),
else a short summary. Exit status 0 when every check passed, 1 otherwise. Settings: the
``servo_check`` section of config/visual_servo_control.yaml.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from eyeinhand import config
from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import ConfigError
from eyeinhand.servo.backends import IbvsLaw, load_visp_module, make_backend, visp_available
from eyeinhand.servo.closed_loop import simulate
from eyeinhand.servo.ibvs import Gain, InteractionType, LawSettings, check_points

SPEC = [
    config.Param("camera", dict, "camera of --case: width, height, fx, fy, cx, cy (px)"),
    config.Param("lambda", float, "gain of --case and of the convergence runs, 1/s", 1e-9, 1.0),
    config.Param("cases", int, "random backend-comparison cases, >= 200", 200, 1_000_000),
    config.Param("convergence_runs", int, "closed-loop runs per backend, >= 50", 50, 100_000),
    config.Param("seed", int, "random seed", 0),
    config.Param("tolerance", float, "max |visp - numpy|", 0.0, 1.0),
    config.Param("decay_rate_tolerance", float, "max relative error of the fitted decay rate", 0.0, 1.0),
    config.Param("timing_calls", int, "control-law calls timed per backend", 1, 10_000_000),
]


def settings_from_config() -> dict:
    values = config.check(SPEC, config.defaults("visual_servo_control").get("servo_check", {}),
                          where="visual_servo_control.yaml servo_check")
    cam = values["camera"]
    try:
        values["camera"] = PinholeCamera(int(cam["width"]), int(cam["height"]), float(cam["fx"]), float(cam["fy"]),
                                         float(cam["cx"]), float(cam["cy"]), name="servo_check")
    except (KeyError, TypeError, ValueError) as err:
        raise ConfigError(f"visual_servo_control.yaml servo_check.camera: bad or missing {err}") from None
    return values


def random_case(rng: np.random.Generator, index: int) -> tuple[LawSettings, np.ndarray, np.ndarray, np.ndarray,
                                                                np.ndarray]:
    """One random case: camera (fx != fy, cx != cy), gain, matrix type (cycled), N = 1..5 points."""
    width, height = int(rng.integers(320, 1281)), int(rng.integers(240, 961))
    camera = PinholeCamera(width, height, rng.uniform(300, 900), rng.uniform(300, 900),
                           width / 2 + rng.uniform(-20, 20), height / 2 + rng.uniform(-20, 20), name="random")
    if index % 2:
        l_inf = rng.uniform(0.05, 0.6)
        gain = Gain.adaptive(rng.uniform(l_inf + 0.05, 1.0), l_inf, rng.uniform(0.5, 30.0))
    else:
        gain = Gain.constant(rng.uniform(0.01, 1.0))
    kinds = list(InteractionType)
    settings = LawSettings(camera, gain, kinds[index % 3], float(10.0 ** rng.uniform(-9, -3)))
    n = int(rng.integers(1, 6))
    size = np.array([width - 1, height - 1], dtype=float)
    uv = rng.uniform(0.0, 1.0, (n, 2)) * size
    uv_desired = rng.uniform(0.0, 1.0, (n, 2)) * size
    return settings, uv, rng.uniform(0.15, 3.0, n), uv_desired, rng.uniform(0.15, 3.0, n)


def compare_backends(count: int, seed: int) -> tuple[float, float]:
    """(max |visp - numpy|, max |visp - numpy| / max(1, |v|_inf)) over velocity, error, interaction
    matrix and gain of ``count`` random cases. Nearly degenerate point sets (large condition numbers,
    large velocities) occur naturally; the relative figure shows they differ by round-off only."""
    rng = np.random.default_rng(seed)
    worst = worst_rel = 0.0
    for index in range(count):
        settings, uv, depth, uv_desired, depth_desired = random_case(rng, index)
        results = []
        for name in ("visp", "numpy"):
            law = IbvsLaw(settings, name)
            law.set_desired(uv_desired, depth_desired)
            results.append(law.compute(uv, depth))
        a, b = results
        diff = max(float(np.abs(a.velocity - b.velocity).max()), float(np.abs(a.error - b.error).max()),
                   float(np.abs(a.interaction - b.interaction).max()), abs(a.lambda_ - b.lambda_))
        worst = max(worst, diff)
        worst_rel = max(worst_rel, diff / max(1.0, float(np.abs(b.velocity).max())))
    return worst, worst_rel


def convergence(backend: str, camera: PinholeCamera, lam: float, runs: int, seed: int) -> list:
    """``runs`` closed-loop runs of one point from random starts to the principal point."""
    rng = np.random.default_rng(seed)
    desired = np.array([[camera.cx, camera.cy]])
    law = IbvsLaw(LawSettings(camera, Gain.constant(lam)), backend)
    law.set_desired(desired, [0.4])
    out = []
    for _ in range(runs):
        uv = rng.uniform(0.05, 0.95, 2) * np.array([camera.width - 1, camera.height - 1])
        depth = rng.uniform(0.25, 1.0)
        x, y = camera.to_normalized(uv[0], uv[1])
        out.append(simulate(law, camera, np.array([[x * depth, y * depth, depth]]), desired))
    return out


def time_backend(backend: str, camera: PinholeCamera, lam: float, calls: int) -> float:
    """Microseconds per backend control-law call (one point, validation excluded), best of 3 batches."""
    backend_obj, _ = make_backend(backend, LawSettings(camera, Gain.constant(lam)))
    backend_obj.set_desired(np.array([[camera.cx, camera.cy]]), np.array([0.4]))
    uv, depth = np.array([[camera.cx + 80.0, camera.cy - 50.0]]), np.array([0.4])
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(calls):
            backend_obj.compute(uv, depth)
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e6


def one_case(camera: PinholeCamera, lam: float, u: float, v: float, depth: float, backend: str) -> list[float]:
    """The 6-vector for one point at pixel (u, v), depth Z, desired at the principal point, current matrix."""
    check_points([[u, v]], [depth], camera, "case")
    law = IbvsLaw(LawSettings(camera, Gain.constant(lam)), backend)
    law.set_desired([[camera.cx, camera.cy]], [depth])
    return [float(c) for c in law.compute([[u, v]], [depth]).velocity]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--case", nargs=3, type=float, metavar=("U", "V", "Z"),
                        help="also give both backends' velocity for one point at pixel (U, V), depth Z (m)")


def run(args: argparse.Namespace) -> int:
    cfg = settings_from_config()
    camera, lam = cfg["camera"], cfg["lambda"]
    have_visp = visp_available()
    backends = ["visp", "numpy"] if have_visp else ["numpy"]
    case = None
    if args.case is not None:  # first, so that a bad case fails at once
        u, v, depth = args.case
        case = {name: (one_case(camera, lam, u, v, depth, name) if name in backends else None)
                for name in ("visp", "numpy")}
    report: dict = {"visp_available": have_visp,
                    "visp_version": load_visp_module().visp_version if have_visp else None}
    report["cases"] = cfg["cases"] if have_visp else 0
    report["max_abs_diff"], report["max_rel_diff"] = (compare_backends(cfg["cases"], cfg["seed"]) if have_visp
                                                      else (None, None))
    timings = {name: time_backend(name, camera, lam, cfg["timing_calls"]) for name in backends}
    report["us_visp"] = timings.get("visp")
    report["us_numpy"] = timings["numpy"]
    runs = []
    for name in backends:
        runs += convergence(name, camera, lam, cfg["convergence_runs"], cfg["seed"] + 1)
    report["convergence_runs"] = len(runs)
    report["converged"] = sum(r.converged for r in runs)
    report["max_final_error_px"] = max(r.final_error_px for r in runs)
    report["decay_rate_max_rel_err"] = max(abs(r.decay_rate / lam - 1.0) for r in runs)
    if case is not None:
        report["case"] = case
    report["ok"] = bool(have_visp and report["max_abs_diff"] <= cfg["tolerance"]
                        and report["converged"] == report["convergence_runs"]
                        and report["decay_rate_max_rel_err"] <= cfg["decay_rate_tolerance"])
    if args.json:
        print(json.dumps(report))
    else:
        print(f"ViSP backend: {'ViSP ' + report['visp_version'] if have_visp else 'NOT available'}")
        if have_visp:
            print(f"backends agree on {report['cases']} random cases: max |visp - numpy| = "
                  f"{report['max_abs_diff']:.3g} (relative {report['max_rel_diff']:.3g})")
        print("control-law call: " + ", ".join(f"{k} {t:.1f} us" for k, t in timings.items()))
        print(f"closed loop: {report['converged']}/{report['convergence_runs']} converged, decay rate within "
              f"{report['decay_rate_max_rel_err']:.2g} of lambda = {lam}")
        if args.case is not None:
            for name, vec in report["case"].items():
                print(f"case {name}: {vec}")
        print("OK" if report["ok"] else "FAILED")
    return 0 if report["ok"] else 1
