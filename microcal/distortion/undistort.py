"""Using a fitted distortion model: model files, corrected images, ruler lengths with
posterior intervals (the microscope paper's Table 13 validation, section 6.4.2).

Examples
--------
>>> from microcal.synth.distortion import synthetic_grid, synthetic_ruler
>>> g = synthetic_grid(seed=0)
>>> fit = fit_distortion(g.detected, g.reference, g.size)
>>> ruler = synthetic_ruler(g.params, g.size, n=3, seed=1)
>>> L = ruler_lengths(DistortionModel(fit.params, g.size, fit.rho), ruler["distorted"])
>>> bool(np.abs(L["corrected_px"] - ruler["length"]).max() < 0.3)
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.io import read_json

from .fit import DistortionFit, fit_distortion  # noqa: F401 (the examples use fit_distortion)
from .model import PARAM_NAMES, apply_model, identity_params, invert_model, norm_radius  # noqa: F401 (examples)

__all__ = ["MODEL_FORMAT", "MODEL_VERSION", "DistortionModel", "model_json", "load_model", "undistort_image",
           "ruler_lengths", "check_in_frame", "check_point_spread"]

# ------------------------------------------------------------------ points
def check_in_frame(values: np.ndarray, size, where: str, columns) -> None:
    """Refuse pixel coordinates far outside the image a distortion model belongs to.

    The model is a polynomial in the radius (up to ``r**8``) fitted on points inside the image;
    beyond one image size around it (x outside ``-W .. 2W``, y outside ``-H .. 2H``) a correction
    is an extrapolation that grows without bound: a mistyped coordinate (1e8, a value in mm), not
    a point of the image. Naming it beats a length of 1e55 px or an overflow.

    Parameters
    ----------
    values : ndarray, shape (n, len(columns))
        Pixel coordinates, as read.
    size : (int, int)
        The image's width and height.
    where : str
        The file, for messages.
    columns : sequence of str
        The columns' names; those starting with ``x`` are horizontal, the others vertical.

    Raises
    ------
    UserInputError
        ``FILE: row R: COLUMN is V px, far outside the WxH image (LO .. HI)``.

    Examples
    --------
    >>> check_in_frame(np.array([[10.0, 20.0], [1e8, 5.0]]), (64, 48), "p.csv", ["x", "y"])
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: p.csv: row 2: x is 1e+08 px, far outside the 64x48 image (-64 .. 128)
    """
    W, H = size
    values = np.asarray(values, dtype=float).reshape(-1, len(columns))
    for j, name in enumerate(columns):
        extent = W if str(name).lower().startswith("x") else H
        outside = np.flatnonzero(np.abs(values[:, j] - extent / 2) > 1.5 * extent)
        if outside.size:
            i = int(outside[0])
            raise UserInputError(f"{where}: row {i + 1}: {name} is {values[i, j]:g} px, far outside the "
                                 f"{W}x{H} image ({-extent:g} .. {2 * extent:g})")


def check_point_spread(points: np.ndarray, where: str, need: int = 8) -> None:
    """Refuse fit points that cannot determine the distortion model: too few distinct points,
    or all of them on one line (a homography, and the radial terms, need a spread over the plane).

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Detected or reference points, pixels.
    where : str
        The file, for messages.
    need : int
        Fewest distinct points (the 15-parameter model: 8).

    Raises
    ------
    UserInputError
        Naming the file and the degeneracy.

    Examples
    --------
    >>> line = np.column_stack([np.arange(10.0), 2 * np.arange(10.0)])
    >>> check_point_spread(line, "det.csv")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: det.csv: all 10 points lie on one line: the distortion model is not determined
    """
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    distinct = len(np.unique(P, axis=0))
    if distinct < need:
        raise UserInputError(f"{where}: only {distinct} distinct point{'s' * (distinct != 1)}; the distortion "
                             f"model needs at least {need}")
    s = np.linalg.svd(P - P.mean(axis=0), compute_uv=False)
    if s[1] <= 1e-9 * s[0]:
        raise UserInputError(f"{where}: all {len(P)} points lie on one line: the distortion model is not determined")


# ------------------------------------------------------------------ model files
MODEL_FORMAT = "microcal-distortion-model"
MODEL_VERSION = 1


@dataclass
class DistortionModel:
    """A saved model: parameters, the image size they belong to and optional posterior draws.

    Attributes
    ----------
    params : ndarray, shape (15,)
    size : (int, int)
    rho : float
    draws : ndarray, shape (n, 15) or None
        Posterior draws of the parameters (for intervals on corrected points and lengths).
    """

    params: np.ndarray
    size: tuple[int, int]
    rho: float
    draws: np.ndarray | None = None

    def correct(self, points: np.ndarray) -> np.ndarray:
        """Corrected positions of distorted ``points`` ``(m, 2)``.

        Parameters
        ----------
        points : ndarray, shape (m, 2)
            Points in the distorted image.

        Returns
        -------
        ndarray, shape (m, 2)
            The corrected points.
        """
        return apply_model(self.params, points, self.size, self.rho)

    def distort(self, points: np.ndarray) -> np.ndarray:
        """Distorted positions whose correction is ``points`` ``(m, 2)`` (:func:`invert_model`).

        Parameters
        ----------
        points : ndarray, shape (m, 2)
            Corrected points.

        Returns
        -------
        ndarray, shape (m, 2)
        """
        return invert_model(self.params, points, self.size, self.rho)

    def correct_interval(self, points: np.ndarray, level: float = 0.9) -> tuple[np.ndarray, np.ndarray]:
        """Central ``level`` intervals ``(lo, hi)``, each ``(m, 2)``, of the corrected
        coordinates of ``points`` over the posterior draws.

        Parameters
        ----------
        points : ndarray, shape (m, 2)
            Points in the distorted image.
        level : float
            Central probability of the intervals.

        Returns
        -------
        lo, hi : ndarray, shape (m, 2)
            Interval ends per coordinate.

        Raises
        ------
        UserInputError
            The model has no posterior draws.

        Examples
        --------
        >>> m = DistortionModel(identity_params(), (100, 80), 57.3, draws=np.tile(identity_params(), (5, 1)))
        >>> [a.tolist() for a in m.correct_interval(np.array([[1.0, 2.0]]))]
        [[[1.0, 2.0]], [[1.0, 2.0]]]
        """
        if self.draws is None:
            raise UserInputError("the model has no posterior draws (fit it with --posterior)")
        Q = apply_model(self.draws, points, self.size, self.rho)
        tail = 100 * (1 - level) / 2
        lo, hi = np.percentile(Q, [tail, 100 - tail], axis=0)
        return lo, hi


def model_json(fit: DistortionFit, draws: np.ndarray | None = None, extra: dict | None = None) -> dict:
    """The model file's content for ``fit`` (see :func:`load_model`).

    Parameters
    ----------
    fit : microcal.distortion.DistortionFit
        The fitted model.
    draws : ndarray, shape (n, 15), optional
        Posterior draws to keep for intervals.
    extra : dict, optional
        More fields (the fit's settings and statistics).

    Returns
    -------
    dict
        ``format, version, model, image_size, norm_radius, norm_radius_rule, params, ...``:
        the JSON that :func:`load_model` reads.

    Examples
    --------
    >>> from microcal.synth.distortion import synthetic_grid
    >>> g = synthetic_grid(5, 5, 150.0, seed=0)
    >>> doc = model_json(fit_distortion(g.detected, g.reference, g.size))
    >>> doc["format"], doc["image_size"], doc["norm_radius"]
    ('microcal-distortion-model', [1920, 1080], 1100.1)
    """
    doc = {
        "format": MODEL_FORMAT, "version": MODEL_VERSION,
        "model": "radial k1..k4 about (image centre + (ox, oy)) then homography h11..h33 about the "
                 "image centre (microscope paper, section 6)",
        "image_size": [int(fit.size[0]), int(fit.size[1])],
        "norm_radius": float(fit.rho),
        "norm_radius_rule": "r = R / norm_radius; norm_radius = 1100.1 * half-diagonal / "
                            "half-diagonal of 1920x1080 (1100.1 for 1920x1080, the paper's value)",
        "coordinates": "pixels, pixel centres at integer coordinates, image centre ((W-1)/2, (H-1)/2)",
        "params": fit.params_dict(), "method": fit.method, "loss": fit.loss,
        "max_px_error": fit.max_px_error, "mean_px_error": fit.mean_px_error, "n_points": fit.n_points,
    }
    if draws is not None:
        doc["posterior_draws"] = np.asarray(draws, dtype=float).tolist()
    doc.update(extra or {})
    return doc


def load_model(path, view: str | None = None) -> DistortionModel:
    """Read a model file written by ``microcal distortion -o``, or a camera file of ``microcal
    calibrate -o`` (``--model pinhole``: a :class:`~microcal.calibration.camera.PinholeModel`;
    ``--model paper``: the lens with the identity homography); one-line errors.

    Parameters
    ----------
    path : str or os.PathLike
        The model JSON file.
    view : str, optional
        With a model fitted to views (``microcal distortion`` with a ``view`` column): that view's
        own 15 parameters (its homography into its reference frame, the shared lens); default
        the file's ``params`` (the lens alone, identity homography).

    Returns
    -------
    DistortionModel

    Raises
    ------
    UserInputError
        Missing or unreadable file, another format or version, or damaged fields.

    Examples
    --------
    >>> import tempfile, os, json
    >>> p = os.path.join(tempfile.mkdtemp(), "m.json")
    >>> _ = open(p, "w").write(json.dumps({"format": "other"}))
    >>> load_model(p)
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: ...m.json: not a microcal distortion model (format 'other')
    """
    doc = read_json(path, "model file")
    if isinstance(doc, dict) and "format" not in doc and doc.get("model") in ("pinhole", "paper"):
        if view is not None:
            raise UserInputError(f"{path}: --view {view}: a camera file of microcal calibrate has no views' models")
        return _camera_model(doc, path)
    if not isinstance(doc, dict) or doc.get("format") != MODEL_FORMAT:
        fmt = doc.get("format") if isinstance(doc, dict) else None
        raise UserInputError(f"{path}: not a microcal distortion model (format {fmt!r})")
    if doc.get("version") != MODEL_VERSION:
        raise UserInputError(f"{path}: model version {doc.get('version')!r}; this microcal reads {MODEL_VERSION}")
    if view is not None:
        doc = {**doc, "params": _view_params(doc, view, path)}
    try:
        params = np.array([float(doc["params"][n]) for n in PARAM_NAMES])
        size = (int(doc["image_size"][0]), int(doc["image_size"][1]))
        rho = float(doc["norm_radius"])
        draws = doc.get("posterior_draws")
        draws = None if draws is None else np.asarray(draws, dtype=float).reshape(-1, 15)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise UserInputError(f"{path}: incomplete distortion model ({type(exc).__name__}: {exc})") from None
    if not (np.all(np.isfinite(params)) and rho > 0 and min(size) > 0):
        raise UserInputError(f"{path}: distortion model with non-finite parameters or a bad size")
    return DistortionModel(params=params, size=size, rho=rho, draws=draws)


def _view_params(doc: dict, view: str, path) -> dict:
    """The ``params`` of view ``view`` of a shared-lens model file (one-line errors)."""
    views = doc.get("views")
    if not isinstance(views, list) or not views:
        raise UserInputError(f"{path}: --view {view}: the model was not fitted to views (no 'view' column)")
    names = [str(v.get("view")) for v in views if isinstance(v, dict)]
    for v in views:
        if isinstance(v, dict) and str(v.get("view")) == view:
            if not isinstance(v.get("params"), dict) or "k1" not in v["params"]:
                raise UserInputError(f"{path}: view {view}: no model of its own (written before issue 20's fix); "
                                     "fit it again")
            return v["params"]
    raise UserInputError(f"{path}: --view {view}: no such view; the model's views: {', '.join(names)}")


def _camera_model(doc: dict, path):
    """The model of a ``microcal calibrate`` camera file: a pinhole camera
    (:class:`microcal.calibration.camera.PinholeModel`) or, with ``--model paper``, the lens with
    the identity homography (distorted to undistorted pixels)."""
    if doc["model"] == "pinhole":
        from ..calibration.camera import PinholeModel, camera_arrays

        K, dist, size = camera_arrays(doc, str(path))
        if not (np.all(np.isfinite(dist)) and K[0, 0] > 0 and K[1, 1] > 0 and min(size) > 0):
            raise UserInputError(f"{path}: camera with non-finite coefficients, a focal length <= 0 or a bad size")
        return PinholeModel(K, dist, size)
    try:
        params = identity_params()
        params[9:] = [float(doc["params"][n]) for n in PARAM_NAMES[9:]]
        size = (int(doc["image_size"][0]), int(doc["image_size"][1]))
        rho = float(doc["norm_radius"])
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise UserInputError(f"{path}: incomplete paper-model camera file ({type(exc).__name__}: {exc})") from None
    if not (np.all(np.isfinite(params)) and rho > 0 and min(size) > 0):
        raise UserInputError(f"{path}: camera file with non-finite parameters or a bad size")
    return DistortionModel(params=params, size=size, rho=rho)


def undistort_image(image: np.ndarray, model: DistortionModel, *, order: int = 1) -> np.ndarray:
    """Resample ``image`` into the corrected frame (scikit-image ``warp``).

    Each output pixel ``q`` takes the input at the distorted position whose correction is
    ``q`` (:func:`invert_model`); outside the input it is 0.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C)
        Its size must be the model's.
    model : DistortionModel
    order : int
        Interpolation order (1: bilinear).

    Returns
    -------
    ndarray
        Same shape and dtype as ``image``.

    Examples
    --------
    >>> m = DistortionModel(identity_params(), (32, 24), norm_radius(32, 24))
    >>> im = np.arange(24 * 32, dtype=float).reshape(24, 32)
    >>> bool(np.allclose(undistort_image(im, m), im))
    True
    """
    from skimage.transform import warp  # heavy; only the image path needs it

    H, W = image.shape[:2]
    if (W, H) != tuple(model.size):
        raise UserInputError(f"image is {W}x{H} but the model was fitted on {model.size[0]}x{model.size[1]}")

    def inverse_map(coords: np.ndarray) -> np.ndarray:  # (x, y) of output -> (x, y) of input
        return model.distort(coords)

    out = warp(image, inverse_map, order=order, preserve_range=True, mode="constant", cval=0)
    if np.issubdtype(image.dtype, np.integer):
        info = np.iinfo(image.dtype)
        out = np.clip(np.rint(out), info.min, info.max)
    return out.astype(image.dtype)


# ------------------------------------------------------------------ rulers
def ruler_lengths(model: DistortionModel, segments: np.ndarray, *, level: float = 0.9) -> dict[str, np.ndarray]:
    """Lengths of ruler segments before and after correction (the paper's Table 13).

    Parameters
    ----------
    model : DistortionModel
    segments : ndarray, shape (n, 4)
        ``x1, y1, x2, y2`` in the distorted image.
    level : float
        Central interval probability when the model has posterior draws.

    Returns
    -------
    dict
        ``raw_px``, ``corrected_px`` and, with draws, ``lo_px``, ``hi_px``.

    Examples
    --------
    >>> m = DistortionModel(identity_params(), (1920, 1080), 1100.1)
    >>> ruler_lengths(m, np.array([[0.0, 0.0, 3.0, 4.0]]))["corrected_px"].tolist()
    [5.0]
    """
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    raw = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    ends = np.concatenate([seg[:, :2], seg[:, 2:]])
    n = len(seg)
    q = model.correct(ends)
    out = {"raw_px": raw, "corrected_px": np.hypot(*(q[n:] - q[:n]).T)}
    if model.draws is not None:
        Q = apply_model(model.draws, ends, model.size, model.rho)              # (d, 2n, 2)
        L = np.hypot(*(Q[:, n:] - Q[:, :n]).transpose(2, 0, 1))             # (d, n)
        tail = 100 * (1 - level) / 2
        out["lo_px"], out["hi_px"] = np.percentile(L, [tail, 100 - tail], axis=0)
    return out
