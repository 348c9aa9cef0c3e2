"""Posterior benchmark: time per stroke with converged chains (goal <= 2 s per stroke).

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_posterior.py            # 30 strokes (5 per Table-2 player)
    python benchmarks/bench_posterior.py --quick    # 6 strokes

On synthetic strokes of the six Table-2 players (noise 0.6-1.0 cm, 5-20 % gaps and a
clustered gap at impact, :func:`puttstat.synth.players.synth_stroke`), each fitted with
the default :func:`puttstat.fit.fit_stroke`, this measures in one run:

* **ours**: :func:`puttstat.posterior.stroke_posterior` (marginal sampler over the 3
  sorted frequencies; adaptation, then a frozen fitted independence proposal + DE moves;
  the kept stage extended until it is longer than 50 tau): wall time per stroke (median,
  max), fraction of converged chains, median and max tau, minimum ESS, steps per stroke
  and how many strokes needed a refitted proposal;
* **anchor**: emcee's default stretch move on the full 10-D posterior (9 parameters +
  log sigma, flat priors in the bounds; :func:`swarmfit.posterior.sample_posterior` with
  ``mode="full", moves="stretch"``) on the first strokes, with the same 50-tau rule and a
  time cap: its time to convergence (or the cap) and the ratio anchor / ours.

Goal: median time per stroke <= 2 s with >= 90 % converged chains. Exit code 1 when missed.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

GOAL_S = 2.0
GOAL_CONVERGED = 0.9


def strokes(n: int, seed: int):
    """``n`` fitted synthetic strokes, players cycled."""
    from puttstat.fit import fit_stroke
    from puttstat.synth.players import players, sample_player_params, synth_stroke
    from swarmfit.errors import UserInputError
    from swarmfit.rng import spawn_seeds

    names = [p.name for p in players()]
    out = []
    for i, s in enumerate(spawn_seeds(seed, n)):
        rng = np.random.default_rng(s)
        for _ in range(50):
            try:
                cloud, truth = synth_stroke(sample_player_params(names[i % 6], rng), rng)
                break
            except UserInputError:
                continue
        else:
            raise RuntimeError(f"stroke {i}: 50 draws of {names[i % 6]} gave no valid stroke")
        out.append((names[i % 6], fit_stroke(cloud, seed=int(rng.integers(2**31)))))
    return out


def posterior_seeds(seed: int, n: int) -> list[int]:
    """The seed of every stroke's posterior, ours and the anchor's alike."""
    from swarmfit.rng import child_seeds

    return child_seeds(seed, "posteriors", n)


def ours(fits, seed: int) -> list[dict]:
    from puttstat.posterior import stroke_posterior

    rows = []
    for (name, fit), s in zip(fits, posterior_seeds(seed, len(fits))):
        t0 = time.perf_counter()
        post = stroke_posterior(fit, seed=s)
        rows.append({"player": name, "time_s": time.perf_counter() - t0, "converged": post.converged,
                     "tau": post.tau, "ess": post.ess, "steps": post.posterior.n_steps,
                     "readapt": int(post.info.get("readaptations", 0))})
    return rows


def anchor(fits, seed: int, cap_s: float) -> list[dict]:
    from puttstat.model import stroke_problem
    from swarmfit.posterior import Schedule, sample_posterior

    rows = []
    for (name, fit), s in zip(fits, posterior_seeds(seed, len(fits))):
        p = stroke_problem(fit.frames, fit.x_cm, 3)
        t0 = time.perf_counter()
        post = sample_posterior(p, x0=np.clip(fit.x, p.lower, p.upper), seed=s, mode="full",
                                moves="stretch", max_draws=1000,
                                schedule=Schedule(max_steps=10**6, max_time=cap_s))
        rows.append({"player": name, "time_s": time.perf_counter() - t0, "converged": post.converged,
                     "tau": float(post.tau.max())})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="6 strokes, 1 anchor stroke")
    ap.add_argument("--strokes", type=int, default=None)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--anchor-cap", type=float, default=60.0, help="time cap (s) of each anchor run")
    args = ap.parse_args(argv)
    n = args.strokes or (6 if args.quick else 30)
    n_anchor = 1 if args.quick else 3

    t0 = time.perf_counter()
    fits = strokes(n, args.seed)
    print(f"bench_posterior: {n} synthetic Table-2 strokes fitted in {time.perf_counter() - t0:.1f} s")
    rows = ours(fits, args.seed)
    times = np.array([r["time_s"] for r in rows])
    conv = np.mean([r["converged"] for r in rows])
    print(f"ours (marginal, 50 tau): median {np.median(times):.2f} s/stroke, max {times.max():.2f} s, "
          f"converged {conv:.0%}, median tau {np.median([r['tau'] for r in rows]):.1f} steps "
          f"(max {max(r['tau'] for r in rows):.1f}), min ESS {min(r['ess'] for r in rows):.0f}, "
          f"median {np.median([r['steps'] for r in rows]):.0f} steps, "
          f"{sum(r['readapt'] > 0 for r in rows)} of {len(rows)} refitted their proposal")
    for r in rows:
        print(f"  {r['player']}: {r['time_s']:.2f} s, tau {r['tau']:.1f}, {r['steps']} steps, "
              f"{'converged' if r['converged'] else 'NOT converged'}")
    arows = anchor(fits[:n_anchor], args.seed, args.anchor_cap)
    for r, o in zip(arows, rows):
        state = "converged" if r["converged"] else f"not converged at the {args.anchor_cap:g} s cap"
        print(f"anchor (emcee stretch, full 10-D) {r['player']}: {r['time_s']:.2f} s ({state}, tau "
              f"{r['tau']:.0f}); ratio anchor/ours {r['time_s'] / o['time_s']:.1f}")
    ok = np.median(times) <= GOAL_S and conv >= GOAL_CONVERGED
    print(f"goal: median <= {GOAL_S:g} s per stroke with >= {GOAL_CONVERGED:.0%} converged: "
          f"{'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
