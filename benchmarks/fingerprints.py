"""Seeded fingerprints of the engine: posteriors and variable-projection fits.

Records the draws (as SHA-256 digests of their bytes) and the readable numbers
(summaries, step counts, fitted parameters, evaluation counts) of a fixed set of seeded
runs, so that a refactoring can be checked to leave every seeded number unchanged:

    python benchmarks/fingerprints.py record BEFORE.json     # on the old code
    python benchmarks/fingerprints.py record AFTER.json      # on the new code
    python benchmarks/fingerprints.py compare BEFORE.json AFTER.json
    python benchmarks/fingerprints.py record AFTER.json --groups puttstat   # puttstat only (~25 s)

Groups: ``posterior`` and ``varpro`` (engine), ``stroke_posterior``, ``puttstat_fits``
(seeded ``puttstat.fit.fit_stroke`` fits, their phases and feature covariances, a stroke
posterior's features) and ``attribution`` (a small seeded synthetic study: fits, outlier
flags, signatures, the trained model, its cross-validated evaluation with the baselines,
fresh strokes with a seventh player, direct model fits with options). ``compare``
compares the groups both files hold.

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
        if truncation_draws is not None:
            problem.linear.truncation_draws = truncation_draws
        if "max_time" in sp.Schedule.__dataclass_fields__:   # the time budget moved into Schedule
            kw["schedule"] = sp.Schedule(max_time=None, **conv)
            return sp.sample_posterior(problem, result, moves=moves or "auto", **kw)
        if conv:
            kw["schedule"] = sp.Schedule(**conv)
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



# ----------------------------------------------------------------------------- puttstat
def _attr(name):
    """A public name of the attribution code, wherever the code keeps it (one module
    ``puttstat.attribute`` before the renovation, its split modules after it)."""
    import importlib

    for mod in ("puttstat.attribute", "puttstat.attribution.features", "puttstat.attribution.training",
                "puttstat.attribution.evaluation", "puttstat.attribution.unknown",
                "puttstat.attribution.estimator"):
        try:
            m = importlib.import_module(mod)
        except ImportError:
            continue
        if hasattr(m, name):
            return getattr(m, name)
    raise ImportError(name)


def _num(v):
    """JSON-able readable numbers (floats kept exactly; arrays of more than 12 numbers as digests)."""
    if isinstance(v, dict):
        return {str(k): _num(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        a = np.asarray(v, dtype=object) if not isinstance(v, np.ndarray) else v
        if a.size > 12 and all(isinstance(x, (int, float, np.number)) and not isinstance(x, bool) for x in a.flat):
            return {"digest": _digest(np.asarray(a, dtype=float)), "shape": list(a.shape)}
        return [_num(x) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if np.isfinite(v) else str(float(v))
    return v if v is None or isinstance(v, str) else str(v)


def stroke_fits(strokes) -> dict:
    """Seeded :func:`puttstat.fit.fit_stroke` fits (methods, sinusoid counts), their phases
    and their feature vectors with Laplace covariances (delta and draws), and a stroke
    posterior's features."""
    from puttstat.fit import fit_stroke
    from puttstat.posterior import stroke_posterior

    stroke_features = _attr("stroke_features")
    out = {}
    for key, method, k, seed in (("P6-100", "varpro", 3, 5), ("P3-2", "varpro", 3, 9), ("P1-0", "varpro", 3, 1),
                                 ("P5-7", "varpro", 2, 3), ("P2-5", "dpso", 3, 2)):
        fit = fit_stroke(strokes[key], method=method, components=k, seed=seed)
        rec = {"x": [float(v) for v in fit.x], "mse": float(fit.mse), "phases": _num(fit.phases),
               "nfev": int(fit.result.nfev), "mirrored": bool(fit.mirrored)}
        if k == 3:
            x, cov = stroke_features(fit)
            xd, covd = stroke_features(fit, laplace="draws", n_draws=128, seed=seed)
            rec.update(features=_num(x), cov_delta=_digest(cov), cov_delta_diag=_num(np.diag(cov)),
                       cov_draws=_digest(covd), features_draws=_digest(xd))
            for fs in ("params", "both"):
                names = _attr("feature_set")(fs, 3)
                xf, cf = stroke_features(fit, names=names)
                rec[f"features_{fs}"] = _digest(xf)
                rec[f"cov_{fs}"] = _digest(cf)
        out[f"{key}-{method}-K{k}-seed{seed}"] = rec
    fit = fit_stroke(strokes["P3-2"], seed=4)
    post = stroke_posterior(fit, seed=4, max_time=None, max_steps=1500, max_draws=300)
    x, cov = stroke_features(fit, posterior=post)
    out["P3-2-posterior-seed4"] = {"posterior": _digest(post.samples), "features": _num(x), "cov": _digest(cov),
                                   "cov_diag": _num(np.diag(cov)), "ess": float(post.ess),
                                   "acceptance": float(post.acceptance)}
    return out


def _model_print(model) -> dict:
    return {"classes": list(model.classes), "means": _digest(model.means), "covs": _digest(model.covs),
            "counts": [int(c) for c in model.counts], "priors": _num(model.priors),
            "temperature": float(model.temperature), "floor": float(model.floor),
            "shrinkage": float(model.shrinkage), "pooled_gamma": float(model.pooled_gamma),
            "unknown_threshold": _num(model.unknown_threshold), "log_features": list(model.log_features),
            "circular": list(model.circular),
            "info": _num({k: v for k, v in model.info.items() if k not in ("study", "detect_config")})}


def _study_print(res, X_fresh=None, S_fresh=None) -> dict:
    from puttstat.signature import signature_table

    fits = res.fits
    get = (lambda r, k: r[k]) if isinstance(fits[0], dict) else getattr
    table = signature_table(res.signatures)
    ev = dict(res.evaluation)
    out = {"params": _digest([get(r, "params") for r in fits]),
           "features": _digest([get(r, "features") for r in fits]),
           "feature_cov": _digest([get(r, "feature_cov") for r in fits]),
           "outliers": [[bool(get(r, k)) for k in ("outlier", "outlier_paper", "outlier_calibrated")] for r in fits],
           "robust_d2": _digest([get(r, "robust_d2") for r in fits]),
           "signatures": _digest(table.select_dtypes("number").to_numpy()),
           "signature_rows": _num(table.set_index("player").select_dtypes("number").round(12).to_dict("index")),
           "model": _model_print(res.model),
           "evaluation": _num(ev)}
    if X_fresh is not None:
        p = res.model.predict_proba(X_fresh, S_fresh)
        out["fresh_proba"] = _digest(p)
        out["fresh_proba_first"] = _num(p[:3])
        out["fresh_d2"] = _digest(res.model.distance2(X_fresh, S_fresh))
    return out


def attribution(tmp) -> dict:
    """A small seeded synthetic study (4 players x 6 trials, Laplace covariances, baselines),
    fresh strokes of known players and of a seventh, and direct model fits with options."""
    from pathlib import Path

    from puttstat.study import run_study
    try:
        from puttstat.trials import featurize_files
    except ImportError:  # before the renovation
        from puttstat.study import featurize_files
    try:
        from puttstat.trials import FIT_EXECUTION
        one_worker = {"execution": FIT_EXECUTION.replace(workers=1)}
    except ImportError:  # before the execution settings object
        one_worker = {"workers": 1}
    from puttstat.synth.study import SEVENTH, synth_test_strokes, write_synth_study

    tmp = Path(tmp)
    data = write_synth_study(tmp / "data", n_trials=6, variation=0.12, seed=31, players=["P1", "P2", "P4", "P6"])
    res = run_study(data, tmp / "model", seed=3, posterior=False, figures=False, baselines=True, **one_worker)
    tests = synth_test_strokes(tmp / "fresh", players=["P1", "P2", "P4", "P6"], n_per_player=3, variation=0.12,
                               seed=32)
    seventh = synth_test_strokes(tmp / "seventh", players=[SEVENTH], n_per_player=3, variation=0.12, seed=33)
    rec = featurize_files([p for p, _ in tests + seventh], seed=7, **one_worker)
    get = (lambda r, k: r[k]) if isinstance(rec[0], dict) else getattr
    rec = [r for r in rec if get(r, "ok")]
    Xf, Sf = np.array([get(r, "features") for r in rec]), np.array([get(r, "feature_cov") for r in rec])
    labels = {str(p): n for p, n in tests + seventh}
    yf = np.array([labels[get(r, "file")] for r in rec])
    out = {"study": _study_print(res, Xf, Sf)}
    written = {}
    for name in ("fits.csv", "signatures.csv", "evaluation.json", "model.json"):
        text = (tmp / "model" / name).read_text().replace(str(tmp), "TMP")
        written[name] = hashlib.sha256(text.encode()).hexdigest()[:16]
    with np.load(tmp / "model" / "trials.npz") as z:
        written["trials.npz"] = {k: _digest(z[k]) if z[k].dtype.kind == "f" else z[k].tolist() for k in sorted(z)}
    out["study_files"] = written
    X = np.array([get(r, "features") for r in res.fits])
    S = np.array([get(r, "feature_cov") for r in res.fits])
    y = np.array([get(r, "player") for r in res.fits])
    out["fresh"] = _num(_attr("evaluate_fresh")(X, y, S, Xf, yf, Sf, unknown_label=SEVENTH, seed=5))
    fit_attribution = _attr("fit_attribution")
    for key, opts in (("default-nocov", {}),
                      ("full-0.3-T2", {"structure": "full", "shrinkage": 0.3, "temperature": 2.0}),
                      ("diagonal", {"structure": "diagonal"}),
                      ("nolog-nodeconv", {"log_transform": False, "deconvolve": False}),
                      ("empirical-q10", {"priors": "empirical", "unknown_quantile": 0.1, "cv": 3})):
        m = fit_attribution(X, y, None if key == "default-nocov" else S, feature_names=res.model.feature_names,
                            seed=11, **opts)
        out[f"fit-{key}"] = {"model": _model_print(m), "proba": _digest(m.predict_proba(Xf, Sf)),
                             "unknown": [bool(v) for v in m.is_unknown(Xf, Sf)]}
    rng = np.random.default_rng(4)
    Xp = np.column_stack([rng.normal(size=(40, 2)) + np.repeat([[0, 0], [2, 1]], 20, axis=0),
                          rng.uniform(-np.pi, np.pi, 40)])
    yp = np.repeat(["a", "b"], 20)
    m = fit_attribution(Xp, yp, feature_names=["f1", "f2", "c1"], seed=2)
    out["fit-circular"] = {"model": _model_print(m), "proba": _digest(m.predict_proba(Xp))}
    ev = _attr("evaluate_attribution")(X, y, S, n_splits=3, seed=9, baselines=False,
                                       feature_names=res.model.feature_names)
    out["evaluate-3fold"] = _num(ev)
    d2, flags, thr = _attr("pooled_mahalanobis_unknown")(X, np.searchsorted(res.model.classes, y), Xf, seed=2)
    out["pooled-mahalanobis"] = {"d2": _digest(d2), "flags": [bool(f) for f in flags], "threshold": float(thr)}
    clf = _attr("SignatureClassifier")(random_state=3).fit(X, y, S)
    out["sklearn-classifier"] = {"proba": _digest(clf.predict_proba(Xf, Sf)), "model": _model_print(clf.model_)}
    return out


GROUPS = ("posterior", "stroke_posterior", "varpro", "puttstat_fits", "attribution")


def record(path: str, groups=GROUPS) -> int:
    import tempfile

    t0 = time.perf_counter()
    strokes = _stroke_clouds()
    makers = {"posterior": posteriors, "stroke_posterior": lambda: stroke_posteriors(strokes),
              "varpro": lambda: varpro_fits(strokes), "puttstat_fits": lambda: stroke_fits(strokes)}
    prints = {}
    for g in groups:
        t1 = time.perf_counter()
        if g == "attribution":
            with tempfile.TemporaryDirectory() as tmp:  # its random name never enters a fingerprint
                prints[g] = json.loads(json.dumps(attribution(tmp)).replace(tmp, "TMP"))
        else:
            prints[g] = makers[g]()
        print(f"  {g}: {len(prints[g])} fingerprints in {time.perf_counter() - t1:.1f} s", file=sys.stderr)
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
    common = [g for g in a if g in b]
    for g in sorted(set(a) ^ set(b)):
        print(f"{g}: recorded only in {'after' if g in b else 'before'} (not compared)")
    diffs = _diff({g: a[g] for g in common}, {g: b[g] for g in common})
    for group in common:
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
    r = sub.add_parser("record")
    r.add_argument("path")
    r.add_argument("--groups", default=",".join(GROUPS),
                   help=f"comma-separated groups to record (default all: {','.join(GROUPS)}); "
                        "'puttstat' = puttstat_fits,attribution")
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    args = ap.parse_args(argv)
    if args.cmd == "compare":
        return compare(args.before, args.after)
    groups = [g for x in args.groups.split(",") for g in
              (("puttstat_fits", "attribution") if x == "puttstat" else (x,))]
    unknown = sorted(set(groups) - set(GROUPS))
    if unknown:
        ap.error(f"--groups: unknown {unknown}")
    return record(args.path, groups)


if __name__ == "__main__":
    sys.exit(main())
