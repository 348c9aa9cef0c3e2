"""``microcal colour`` and ``microcal colour-apply``.

``microcal colour MEASURED.csv REFERENCE.csv [--outliers K] [--method M] [--encoding linear|srgb8]
[--runs N] [--seed S] [--posterior] [--json | --report] [-o CCM.json] [--save DIR]``
    Fits the 3x3 colour-correction matrix (microscope paper, section 5). JSON keys
    ``ccm, outliers, total_abs_error_255, delta_e00 {mean, max}, patches`` and with
    ``--posterior`` ``posterior`` (and ``bootstrap``), with ``--runs`` ``runs``. ``--report``
    prints the matrix and, with ``--posterior``, the posterior's report
    (:func:`swarmfit.fit_report.fit_report`) instead of the summary.

``microcal colour-apply IMAGE --ccm CCM.json -o OUT``
    Applies the matrix to an image in the encoding it was fitted in (clipped; 8 or 16 bits kept,
    OUT a ``.png`` or ``.tif``/``.tiff``).
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from swarmfit.cli.framework import declare_paths, examples, note
from swarmfit.cli.vocabulary import SEED_DEFAULT, add_report_option, check_report, print_json, refuse_options
from swarmfit.errors import UserInputError
from swarmfit.inputs import check_distinct_files
from swarmfit.io import check_writable, json_document, read_json, write_json_atomic

from ..choices import COLOUR_ENCODINGS, COLOUR_METHODS, COLOUR_MODELS
from .runs import add_runs_options, run_options

if TYPE_CHECKING:  # annotations only
    import numpy as np
    import pandas as pd

    from .. import colour as col


__all__ = ["register", "run_colour", "run_colour_apply"]


def register(subparsers) -> None:
    """Add ``colour`` and ``colour-apply`` to the ``microcal`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``microcal`` sub-commands.
    """
    p = subparsers.add_parser("colour", help="fit a 3x3 colour-correction matrix",
                              description="Fit corrected = CCM @ rgb on linear RGB from a chart's measured "
                                          "and reference patches (CSV columns patch, r, g, b; patches "
                                          "numbered or named, the ColorChecker's names standing for its "
                                          "numbers; microscope paper, section 5, Tables 5-8).",
                              epilog=examples("microcal colour measured.csv reference.csv --outliers 1 -o ccm.json",
                                              "microcal colour measured.csv reference.csv --model auto --method "
                                              "ciede2000 --json",
                                              "microcal colour measured.csv reference.csv --outliers 1 --method pso "
                                              "--runs 3 --seed 2 --json --save results"))
    p.add_argument("measured", metavar="MEASURED.csv")
    p.add_argument("reference", metavar="REFERENCE.csv")
    p.add_argument("--outliers", type=int, default=0, metavar="K", help="patches that may be dropped (default 0)")
    p.add_argument("--method", default="trimmed", choices=COLOUR_METHODS,
                   help="trimmed (exact best subset, default), pinv (Table 6), pso (Table 7 settings), ciede2000 "
                        "(mean CIEDE2000 minimised from least squares)")
    p.add_argument("--model", default="3x3", choices=COLOUR_MODELS,
                   help="3x3 (default), affine (3x3 + offset), rp2/rp3 (root-polynomial, Finlayson 2015), "
                        "cheung5..cheung11 (Cheung 2004 "
                        "terms), auto (lowest leave-one-patch-out CIEDE2000)")
    p.add_argument("--encoding", default="srgb8", choices=COLOUR_ENCODINGS,
                   help="srgb8, srgb16, srgb: 0-255, 0-65535, 0-1 values through the IEC 61966-2-1 sRGB curve "
                        "(default srgb8); gamma2.2-8: the paper's (v/255)^2.2; linear: linear values as given "
                        "(out of gamut too)")
    p.add_argument("--reference-encoding", default=None, choices=COLOUR_ENCODINGS, metavar="ENCODING",
                   help="the reference table's encoding when it differs (e.g. linear beside srgb8 camera values; "
                        "default --encoding)")
    p.add_argument("--posterior", action="store_true", help="90%% intervals from an emcee posterior and a bootstrap")
    p.add_argument("--likelihood", default="gaussian", choices=("gaussian", "student-t"),
                   help="posterior noise model (student-t: heavy tails, every patch kept)")
    p.add_argument("-o", "--output", default=None, metavar="CCM.json")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_report_option(p, "the matrix (intervals: the posterior's)")
    p.add_argument("--seed", type=int, default=SEED_DEFAULT, help="seed (default %(default)s)")
    add_runs_options(p, "repeat with N derived seeds (pso; the closed forms give one answer)")
    p.add_argument("--save", default=None, metavar="DIR", help="save inputs, settings and results here")
    p.set_defaults(func=run_colour)
    declare_paths(p, inputs=["measured", "reference"], files=["output"], folders=["save"],
                  stdio={"measured": ".csv", "reference": ".csv", "output": ".json"})

    q = subparsers.add_parser("colour-apply", help="apply a colour-correction matrix to an image",
                              description="Apply CCM.json (from microcal colour) to an RGB image in the "
                                          "encoding it was fitted in; values clipped, bit depth kept.",
                              epilog=examples("microcal colour-apply image.png --ccm ccm.json -o corrected.png",
                                              "microcal colour-apply image.png --ccm ccm.json -o corrected.tif --json"))
    q.add_argument("image", metavar="IMAGE")
    q.add_argument("--ccm", required=True, metavar="CCM.json")
    q.add_argument("-o", "--output", required=True, metavar="OUT")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    refuse_options(q, "--seed", "--runs", reason="nothing colour-apply does is random: it takes no seed and "
                                                 "gives one answer (drop the option)")
    q.add_argument("--save", default=None, metavar="DIR", help="save inputs, settings and results here")
    q.set_defaults(func=run_colour_apply)
    declare_paths(q, inputs=["image", "ccm"], files=["output"], folders=["save"])


def _result_json(fit: col.CCMFit, patch: np.ndarray, M, R) -> dict:
    import numpy as np

    from .. import colour as col
    from ..colour.models import TERM_NAMES

    metrics = col.colour_metrics(fit.ccm, M, R, fit.model)
    de = metrics["delta_e00"]
    extra = {"models": fit.info["models"]} if "models" in fit.info else {}
    return {"ccm": np.asarray(fit.ccm).tolist(), "method": fit.method, "model": fit.model,
            "terms": TERM_NAMES[fit.model], "loo_delta_e00": float(fit.info["loo_delta_e00"]), **extra,
            "outliers": [_label(patch[i]) for i in sorted(fit.dropped)],
            "total_abs_error_255": metrics["total_abs_error_255"],
            "delta_e00": {"mean": float(np.mean(de)), "max": float(np.max(de))},
            "loss": float(fit.loss),
            "patches": [{"patch": _label(p), "delta_e00": float(d), "abs_error_255": float(a)}
                        for p, d, a in zip(patch, de, metrics["abs_error_255"])]}


def _label(p) -> int | str:
    """A patch label for JSON: its number, or its name."""
    return p if isinstance(p, str) else int(p)


def _patch_table(patches: list[dict], fit: col.CCMFit, M: np.ndarray, R: np.ndarray) -> pd.DataFrame:
    """Per patch: errors, whether dropped, and measured / corrected / reference display RGB (0-1, sRGB)."""
    import pandas as pd

    from .. import colour as col

    frame = pd.DataFrame(patches)
    frame["dropped"] = [i in set(fit.dropped) for i in range(len(frame))]
    for role, lin in (("measured", M), ("corrected", col.predict(fit.ccm, M, fit.model)), ("reference", R)):
        shown = col.encode(lin, "srgb")
        for k, c in enumerate("rgb"):
            frame[f"{role}_{c}"] = shown[:, k]
    return frame


def _runs(args, M, R, patch) -> tuple[col.CCMFit, list[dict]]:
    """``--runs``: :func:`microcal.colour.repeat_colour` (PSO through the runner, checkpointed with
    ``--save``), the best fit and one row per run."""
    import numpy as np

    from .. import colour as col

    if args.method != "pso":
        fits = col.repeat_colour(M, R, args.method, args.outliers, args.runs, seed=args.seed, where=args.measured,
                                 model=args.model)
    else:
        with run_options(args, "colour", inputs={"measured": args.measured, "reference": args.reference},
                         settings={"method": args.method, "outliers": args.outliers, "encoding": args.encoding,
                                   "runs": args.runs}, seed=args.seed) as runner:
            fits = col.repeat_colour(M, R, args.method, args.outliers, args.runs, seed=args.seed,
                                     where=args.measured, **runner.keywords())
    rows = []
    for f in fits:
        m = col.colour_metrics(f.ccm, M, R, f.model)
        rows.append({"seed": f.info["seed"], "loss": float(f.loss), "total_abs_error_255": m["total_abs_error_255"],
                     "delta_e00_mean": float(np.mean(m["delta_e00"])),
                     "outliers": " ".join(str(_label(patch[i])) for i in f.dropped),
                     "fit_time_s": float(f.info.get("time_s", 0.0))})
    best = int(np.argmin([f.loss for f in fits]))
    return fits[best], rows


def run_colour(args) -> int:
    """Run ``microcal colour`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal colour``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    import pandas as pd  # lazy: numpy and pandas only when a command runs; --help stays fast

    from .. import colour as col
    from ..results import save_task

    check_report(args)
    if args.runs is not None and args.runs < 1:
        raise UserInputError(f"--runs: expected a positive number of runs, got {args.runs}")
    if args.posterior and args.model != "3x3":
        raise UserInputError(f"--posterior: the posterior is of the 3x3 matrix; drop --model {args.model}")
    if args.output:
        check_writable(args.output)
    check_distinct_files([args.measured, args.reference], "the measured and the reference patch table")
    measured = col.read_patches(args.measured)
    reference = col.read_patches(args.reference)
    patch, M, R = col.check_patches(measured, reference, args.encoding, (args.measured, args.reference),
                                    args.reference_encoding)
    with warnings.catch_warnings():   # a search worse than the closed form: said once, as a note
        warnings.simplefilter("ignore", RuntimeWarning)
        if args.runs:
            fit, runs = _runs(args, M, R, patch)
        else:
            fit, runs = col.fit_colour(M, R, args.method, args.outliers, model=args.model, seed=args.seed,
                                       where=args.measured), None
    if fit.info.get("warning"):
        note(args, "warning: " + fit.info["warning"])
    out = _result_json(fit, patch, M, R)
    out["encoding"] = args.encoding
    if args.reference_encoding not in (None, args.encoding):
        out["reference_encoding"] = args.reference_encoding
    post = None
    if args.posterior:   # emcee and pandas, only for --posterior
        from ..colour.posterior import ccm_bootstrap, colour_summary, sample_colour_posterior

        post = sample_colour_posterior(M, R, fit, seed=args.seed, likelihood=args.likelihood)
        out["posterior"] = colour_summary(post, M, R)
        out["posterior"]["likelihood"] = args.likelihood
        out["bootstrap"] = ccm_bootstrap(M, R, fit, seed=args.seed)
    if runs is not None:
        out["runs"] = runs
    if args.output:
        out = json_document(out, args.seed)              # the file is what --json prints
        write_json_atomic(args.output, out)
    if args.save:
        tables = {"patches": _patch_table(out["patches"], fit, M, R)}
        if runs:
            tables["runs"] = pd.DataFrame(runs)
        save_task(args.save, "colour", result=out, inputs={"measured": args.measured, "reference": args.reference},
                  settings={"method": args.method, "model": args.model, "outliers": args.outliers,
                            "encoding": args.encoding, "reference_encoding": args.reference_encoding or args.encoding,
                            "posterior": bool(args.posterior), "likelihood": args.likelihood,
                            "runs": args.runs},
                  seed=args.seed, tables=tables, command=args.command_line)
    if args.report:
        from swarmfit.fit_report import fit_report

        print(fit_report(fit.estimate()) + ("" if post is None else "\n" + fit_report(post)))
    elif args.json:
        print_json(args, out)
    else:
        rows = "\n".join("  " + "  ".join(f"{v:8.4f}" for v in row) for row in out["ccm"])
        model = "" if fit.model == "3x3" else f", model {fit.model}: {' '.join(out['terms'])}"
        print(f"CCM ({fit.method}{model}, {args.outliers} outliers allowed; dropped {out['outliers'] or 'none'}):\n"
              f"{rows}\ntotal abs error (0-255): {out['total_abs_error_255']:.1f}; CIEDE2000 mean "
              f"{out['delta_e00']['mean']:.2f}, max {out['delta_e00']['max']:.2f}; leaving one patch out "
              f"{out['loo_delta_e00']:.2f}")
    return 0


def _read_ccm(path: str) -> tuple[np.ndarray, str, str]:
    import numpy as np

    from .. import colour as col
    from ..colour.models import TERM_NAMES

    data = read_json(path, "colour-correction matrix")
    try:
        ccm = np.asarray(data["ccm"], dtype=float)
        encoding = str(data.get("encoding", "srgb8"))
        model = str(data.get("model", "3x3"))
    except (KeyError, TypeError, ValueError):
        raise UserInputError(f"{path}: not a colour-correction matrix (needs 'ccm', three rows of three)") from None
    if model not in TERM_NAMES:
        raise UserInputError(f"{path}: unknown model {model!r}; expected one of {', '.join(TERM_NAMES)}")
    width = len(TERM_NAMES[model])
    if ccm.shape != (3, width) or not np.all(np.isfinite(ccm)):
        raise UserInputError(f"{path}: 'ccm' must be three rows of {'three' if width == 3 else width} finite numbers"
                             f"{'' if model == '3x3' else f' (model {model})'}")
    if encoding not in col.ENCODINGS:
        raise UserInputError(f"{path}: unknown encoding {encoding!r}")
    return ccm, encoding, model


def run_colour_apply(args) -> int:
    """Run ``microcal colour-apply`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal colour-apply``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from .. import colour as col
    from ..images import (  # lazy: numpy and pandas only when a command runs; --help stays fast
        check_output_format,
        read_raw,
        write_raw,
    )
    from ..results import save_task

    ccm, encoding, model = _read_ccm(args.ccm)
    out_path = Path(args.output)
    check_writable(out_path, folder=False)
    if args.save:
        check_writable(args.save, folder=True)
    image = read_raw(args.image)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise UserInputError(f"{args.image}: expected an RGB(A) image, got shape {image.shape}")
    check_output_format(out_path, image.dtype)   # lossless and at the input's depth, before any work
    corrected = col.apply_ccm(image, ccm, encoding, model)
    write_raw(out_path, corrected)
    result = {"image": args.image, "output": str(out_path), "encoding": encoding, "dtype": str(corrected.dtype),
              "shape": list(corrected.shape)}
    if args.save:
        save_task(args.save, "colour", result=result, inputs={"image": args.image, "ccm": args.ccm},
                  settings={"encoding": encoding}, name="colour-apply", command=args.command_line)
    if args.json:
        print_json(args, result)
    else:
        print(f"wrote {out_path} ({corrected.dtype}, {encoding})")
    return 0
