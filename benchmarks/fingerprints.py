"""Seeded fingerprints of the engine: posteriors and variable-projection fits.

Records the draws (as SHA-256 digests of their bytes) and the readable numbers
(summaries, step counts, fitted parameters, evaluation counts) of a fixed set of seeded
runs, so that a refactoring can be checked to leave every seeded number unchanged:

    python benchmarks/fingerprints.py record BEFORE.json     # on the old code
    python benchmarks/fingerprints.py record AFTER.json      # on the new code
    python benchmarks/fingerprints.py compare BEFORE.json AFTER.json

Run with ``OPENBLAS_NUM_THREADS=1`` (the suite's floating-point paths). Every posterior
runs without a time budget, so the numbers do not depend on the machine's speed. Not a
``bench_*`` script: ``make bench`` does not run it, and it writes only where it is told.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time

import numpy as np

import swarmfit
import swarmfit.posterior as sp
from swarmfit.problem import LinearPart, Problem


def _digest(a) -> str:
    return hashlib.sha256(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes()).hexdigest()[:16]


def _sample(problem, result=None, *, min_steps=None, chunk=None, moves=None, truncation_draws=None,
            **kw):
    """sample_posterior through whichever API the code has (keyword options before the
    renovation, Schedule / LinearPart fields after it)."""
    if hasattr(sp, "Schedule"):
        conv = {k: v for k, v in (("min_steps", min_steps), ("chunk", chunk)) if v is not None}
        if conv:
            kw["schedule"] = sp.Schedule(**conv)
        if truncation_draws is not None:
            problem.linear.truncation_draws = truncation_draws
    else:
        kw.update({k: v for k, v in (("min_steps", min_steps), ("chunk", chunk),
                                     ("truncation_draws", truncation_draws)) if v is not None})
    if moves is not None:
        kw["moves"] = moves
    return sp.sample_posterior(problem, result, max_time=None, **kw)


def _posterior_print(post) -> dict:
    s = post.summary()
    return {"samples": _digest(post.samples), "sigma": _digest(post.sigma), "chain": _digest(post.chain),
            "derived": {k: _digest(v) for k, v in post.derived.items()},
            "n_steps": int(post.n_steps), "burn": int(post.burn), "thin": int(post.thin),
            "tau": [float(t) for t in post.tau], "converged": bool(post.converged),
            "median": {k: float(v) for k, v in s["median"].items()},
            "lo": {k: float(v) for k, v in s["lo"].items()},
            "hi": {k: float(v) for k, v in s["hi"].items()},
            "info": {k: (v if isinstance(v, (int, float, str, bool)) else str(v))
                     for k, v in post.info.items() if k != "kept_log_prob"}}


# ----------------------------------------------------------------------------- problems
M = 40


def _linear(seed=0, with_linear=False):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, M)
    A = np.column_stack([np.ones(M), t])
    y = A @ np.array([1.0, 2.0]) + 0.3 * rng.standard_normal(M)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    if not with_linear:
        return Problem.from_residuals(lambda x: A @ x - y, [(-20, 20), (-20, 20)], jacobian=lambda x: A,
                                      batch_residuals=lambda X: X @ A.T - y, names=["b0", "b1"]), bhat, A, y
    lin = LinearPart(y=y, design=lambda th: np.broadcast_to(A, (th.shape[0],) + A.shape),
                     theta_bounds=[(0.0, 1.0)], batched=True,
                     to_full=lambda th, b: np.column_stack([th, b]),
                     from_full=lambda X: (X[..., :1], X[..., 1:]))
    p = Problem.from_residuals(lambda x: A @ x[1:] - y, [(0, 1), (-20, 20), (-20, 20)],
                               batch_residuals=lambda X: X[:, 1:] @ A.T - y,
                               names=["theta", "b0", "b1"], linear=lin)
    return p, np.r_[0.5, bhat], A, y


def _cut(seed=8):
    """A linear coefficient's bound through the middle of its posterior (rejection)."""
    p0, bhat, A, y = _linear(seed, with_linear=True)
    cut = float(bhat[2])
    p = Problem.from_residuals(lambda x: A @ x[1:] - y, [(0, 1), (-20, 20), (-20, cut)],
                               batch_residuals=lambda X: X[:, 1:] @ A.T - y, linear=p0.linear)
    return p, np.r_[0.5, bhat[1], cut]


TB = np.array([(0.2, 1.0), (1.0, 3.0), (3.0, 8.0)])


def _exponentials(seed=0):
    """Three exponentials, two rates and one amplitude on a bound, with a grid-like
    population (as tests/swarmfit/test_posterior.py builds)."""
    t = np.linspace(0.0, 4.0, 60)
    theta = np.array([0.2, 3.0, 5.0])
    beta = np.array([3.0, -2.0, 1.5])
    y = np.exp(-np.outer(t, theta)) @ beta + 0.02 * np.random.default_rng(seed).standard_normal(t.size)
    bounds = np.array([TB[0], (-3.0, 3.0), TB[1], (-10, 10), TB[2], (-10, 10)])

    def design(th):
        return np.exp(-t[None, :, None] * np.asarray(th)[:, None, :])

    lin = LinearPart(y=y, design=design, theta_bounds=TB, batched=True,
                     to_full=lambda th, b: np.stack([th[:, 0], b[:, 0], th[:, 1], b[:, 1], th[:, 2],
                                                     b[:, 2]], axis=1),
                     from_full=lambda X: (X[..., 0::2], X[..., 1::2]))
    def jacobian(x):
        E = np.exp(-np.outer(t, x[0::2]))
        J = np.empty((t.size, 6))
        J[:, 0::2], J[:, 1::2] = -t[:, None] * E * x[1::2], E
        return J

    p = Problem.from_residuals(lambda x: np.exp(-np.outer(t, x[0::2])) @ x[1::2] - y, bounds,
                               batch_residuals=lambda X: (design(X[:, 0::2]) @ X[:, 1::2, None])[..., 0] - y,
                               jacobian=jacobian, linear=lin)
    res = swarmfit.minimize(p, method="varpro", seed=seed)
    return p, res


def posteriors() -> dict:
    out = {}
    p, bhat, _, _ = _linear()
    out["linear-full"] = _posterior_print(_sample(p, x0=bhat, seed=11, mode="full"))
    out["linear-full-ensemble"] = _posterior_print(_sample(p, x0=bhat, seed=5, mode="full", moves="ensemble"))
    out["linear-full-de"] = _posterior_print(_sample(p, x0=bhat, seed=5, mode="full", moves="de",
                                                     min_steps=200))
    out["linear-full-short"] = _posterior_print(_sample(p, x0=bhat, seed=2, mode="full", min_steps=50, chunk=50))
    q, x0, _, _ = _linear(0, with_linear=True)
    out["linear-marginal"] = _posterior_print(_sample(q, x0=x0, seed=12))
    out["linear-marginal-ridge"] = _posterior_print(_sample(q, x0=x0, seed=13, linear_prior=5.0))
    c, x0c = _cut()
    out["cut-rejection"] = _posterior_print(_sample(c, x0=x0c, seed=4))
    c, x0c = _cut()
    out["cut-truncated"] = _posterior_print(_sample(c, x0=x0c, seed=4, truncation_draws=32))
    e, res = _exponentials()
    out["exp-full-population"] = _posterior_print(_sample(e, res, seed=3, mode="full"))
    out["exp-marginal-population"] = _posterior_print(_sample(e, res, seed=4, mode="marginal"))
    return out


def _stroke_clouds():
    from puttstat.synth.players import player_params, synth_stroke

    strokes = {}
    for name, mods, seed in (("P6", {}, 100), ("P3", {}, 2), ("P1", {0: 40.0, 3: 38.0, 7: 0.054}, 0),
                             ("P2", {}, 5), ("P5", {}, 7)):
        x = player_params(name).copy()
        for i, v in mods.items():
            x[i] = v
        strokes[f"{name}-{seed}"] = synth_stroke(x, np.random.default_rng(seed))[0]
    return strokes


def stroke_posteriors(strokes) -> dict:
    from puttstat.fit import fit_stroke
    from puttstat.posterior import stroke_posterior

    out = {}
    for key, seed, support in (("P6-100", 14, "wide"), ("P3-2", 2, "paper"), ("P2-5", 1, "wide")):
        post = stroke_posterior(fit_stroke(strokes[key], seed=seed), seed=seed, prior_bounds=support,
                                max_time=None)
        out[f"{key}-{support}-seed{seed}"] = _posterior_print(post.posterior)
    return out


def _fit_print(res) -> dict:
    pop = res.population
    return {"x": [float(v) for v in res.x], "fun": float(res.fun), "nfev": int(res.nfev),
            "njev": int(res.njev), "nit": int(res.nit), "stop_reason": res.stop_reason,
            "population": None if pop is None else _digest(pop)}


def varpro_fits(strokes) -> dict:
    from puttstat.fit import fit_stroke

    out = {}
    for key, cloud in strokes.items():
        for seed in (0, 1, 2):
            out[f"stroke-{key}-seed{seed}"] = _fit_print(fit_stroke(cloud, seed=seed).result)
    from puttstat.model import stroke_problem

    cloud = strokes["P2-5"]
    for opts in ({"search": "kronecker"}, {"search": "sobol"}, {"search": "dpso"}, {"polish": "full"},
                 {"polisher": "trf"}, {"n_polish": 2, "n_final": 1}):
        prob = stroke_problem(cloud.frame, cloud.x_cm, 3)
        res = swarmfit.minimize(prob, method="varpro", seed=3, options=opts)
        out["stroke-P2-5-" + ",".join(f"{k}={v}" for k, v in opts.items())] = _fit_print(res)
    for k in (1, 2, 4):
        prob = stroke_problem(cloud.frame, cloud.x_cm, k)
        out[f"stroke-P2-5-K{k}"] = _fit_print(swarmfit.minimize(prob, method="varpro", seed=4))
    e, res = _exponentials(1)
    out["exponentials"] = _fit_print(res)
    for opts in ({"search": "kronecker"}, {"polish": "full"}):
        out["exponentials-" + ",".join(f"{k}={v}" for k, v in opts.items())] = _fit_print(
            swarmfit.minimize(e, method="varpro", seed=2, options=opts))
    return out


def record(path: str) -> int:
    t0 = time.perf_counter()
    strokes = _stroke_clouds()
    prints = {"posterior": posteriors(), "stroke_posterior": stroke_posteriors(strokes),
              "varpro": varpro_fits(strokes)}
    with open(path, "w") as fh:
        json.dump(prints, fh, indent=1, sort_keys=True)
    n = sum(len(v) for v in prints.values())
    print(f"{n} fingerprints written to {path} in {time.perf_counter() - t0:.0f} s")
    return 0


def _diff(a, b, where="") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{where}/{k}: only in {'after' if k in b else 'before'}")
            else:
                out += _diff(a[k], b[k], f"{where}/{k}")
        return out
    return [] if a == b else [f"{where}: {a!r} -> {b!r}"]


def compare(before: str, after: str) -> int:
    with open(before) as fh:
        a = json.load(fh)
    with open(after) as fh:
        b = json.load(fh)
    diffs = _diff(a, b)
    for group in a:
        for run in a[group]:
            d = [x for x in diffs if x.startswith(f"/{group}/{run}/") or x == f"/{group}/{run}"]
            print(f"{group:17s} {run:45s} {'identical' if not d else f'{len(d)} differences'}")
            for line in d[:6]:
                print("    " + line[:160])
    print(f"{len(diffs)} differences")
    return 1 if diffs else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("record").add_argument("path")
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    args = ap.parse_args(argv)
    return record(args.path) if args.cmd == "record" else compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
