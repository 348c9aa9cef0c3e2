"""Rigid 2-D point-cloud registration without known correspondences.

Finds ``theta`` and ``t`` with ``B ~ R(theta) A + t`` when B holds only part of A (points
dropped and replaced), with position noise and extra points: the microscope paper's
section 4.4 (Ryan et al. 2022, Appl. Sci. 12, 7827, "2D Point Cloud Matching").

Methods (:data:`METHODS`)
-------------------------
``"robust"`` (default, deterministic)
    A coarse rotation search with translation voting, then trimmed ICP. For every angle of
    a grid (``angle_step_deg``, over ``+-max_angle_deg``, by default the full circle) each
    pair (a, b) of 40 evenly picked A points and all B points votes for the translation
    ``b - R a`` in a 2-D histogram (bins of ``bin_px``, counted over 2x2 blocks so that a
    cluster on a bin edge is not split); for the best angles the translation is the median
    over all pairs in the winning block, and these few (angle, translation) peaks are
    refined by trimmed ICP (nearest
    neighbours by scipy's cKDTree, the closest ``trim`` share of pairs, closed-form
    rotation (Kabsch), until it no longer moves); the lowest trimmed loss (sum of the
    closest ``trim`` share of squared distances) wins.
``"pso"``
    The paper's PSO (section 4.4.1): 50 particles, c1 = 2, c2 = 0.3, w = 0.9, velocity
    clamped at 30 % of the range, 1000 iterations, rotation within ``+-max_angle_deg``
    (default 20, the paper's range) and translation within a 300-pixel range; the loss is
    the paper's: the sum of squared distances from each transformed A point to its nearest
    B point.
``"pso-trimmed"``
    The same swarm on the trimmed loss (the closest ``trim`` share of the squared distances).
``"icp"``
    Plain ICP from the identity (every point paired with its nearest neighbour): the
    textbook baseline, which fails whenever the start is far from the truth.

Inliers are the A points whose nearest B point, after the final transform, lies within
``max(3.5 sigma, 1e-9)`` with ``sigma`` estimated from the median trimmed distance
(a Rayleigh median is 1.1774 sigma); ``rms`` is over the inliers.

Examples
--------
>>> from microcal.synth.points import registration_case
>>> case = registration_case(seed=1)
>>> r = fit_points(case.a, case.b)
>>> bool(abs(r.theta_deg - case.theta_deg) < 0.5), r.inliers > 60
(True, True)
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

import swarmfit
from swarmfit.csvio import check_magnitude
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.problem import Problem
from swarmfit.study import ProblemSpec

from .aliases import renamed
from .choices import choose
from .repeats import repeat_options

__all__ = ["METHODS", "PAPER_PSO", "Registration", "fit_points", "repeat_points", "registration_problem",
           "kabsch", "transform", "rms_against", "check_cloud", "LARGEST_PIXEL"]

__getattr__ = renamed(__name__, {"register_points": "fit_points", "repeat_registration": "repeat_points"})

#: the largest pixel coordinate of a cloud: far beyond any image (a gigapixel mosaic is some 4e4 px wide)
LARGEST_PIXEL = 1e7

#: section 4.4.1's PSO: NP = 50, c1 = 2 (personal best: swarmfit's rho2), c2 = 0.3 (global
#: best: rho1), w = 0.9, velocity clamped at 30 % of the range, I_max = 1000
PAPER_PSO = {"particles": 50, "rho2": 2.0, "rho1": 0.3, "rho3": 0.0, "w": 0.9, "vmax": None,
             "vmax_frac": 0.3, "max_iter": 1000}
#: largest translation-vote histogram (angles x cells; int64 counts, about 400 MB)
MAX_VOTE_CELLS = 5e7
_RAYLEIGH_MEDIAN = float(np.sqrt(2 * np.log(2)))


@dataclass
class Registration:
    """A registration ``B ~ R(theta_deg) A + (tx, ty)``.

    Attributes
    ----------
    theta_deg, tx, ty : float
    rms : float
        Root-mean-square nearest-neighbour distance over the inliers, pixels.
    inliers : int
    time_s : float
    method : str
    nfev : int
        Loss evaluations (PSO) or ICP iterations (robust, icp).
    seed : int or None
    """

    theta_deg: float
    tx: float
    ty: float
    rms: float
    inliers: int
    time_s: float
    method: str
    nfev: int = 0
    seed: int | None = None

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform ``points`` (n, 2).

        Parameters
        ----------
        points : ndarray, shape (n, 2)
            Points in A's frame.

        Returns
        -------
        ndarray, shape (n, 2)
            The points in B's frame.
        """
        return transform(points, self.theta_deg, (self.tx, self.ty))

    def as_json(self) -> dict:
        """The JSON keys of ``microcal register-points``.

        Returns
        -------
        dict
            ``theta_deg, tx, ty, rms, inliers, fit_time_s, method, nfev, seed``.
        """
        return {"theta_deg": self.theta_deg, "tx": self.tx, "ty": self.ty, "rms": self.rms,
                "inliers": self.inliers, "fit_time_s": self.time_s, "method": self.method,
                "nfev": self.nfev, "seed": self.seed}


def _rot(theta_deg) -> np.ndarray:
    a = np.deg2rad(theta_deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def transform(points: np.ndarray, theta_deg: float, t) -> np.ndarray:
    """``R(theta_deg) p + t`` for each row ``p``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        The points.
    theta_deg : float
        Rotation angle in degrees.
    t : (float, float)
        Translation.

    Returns
    -------
    ndarray, shape (n, 2)
        The transformed points.

    Examples
    --------
    >>> transform(np.array([[1.0, 0.0]]), 90.0, (1.0, 1.0)).round(12).tolist()
    [[1.0, 2.0]]
    """
    return np.asarray(points, dtype=float) @ _rot(theta_deg).T + np.asarray(t, dtype=float)


def kabsch(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """Least-squares rotation angle (degrees) and translation mapping paired ``a`` onto ``b``.

    Parameters
    ----------
    a, b : ndarray, shape (n, 2)
        Paired points, row ``i`` of ``a`` matching row ``i`` of ``b``.

    Returns
    -------
    theta : float
        Rotation angle in degrees.
    t : ndarray, shape (2,)
        Translation, with ``b ~ R(theta) a + t``.

    Examples
    --------
    >>> a = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    >>> th, t = kabsch(a, transform(a, 30.0, (2.0, -1.0)))
    >>> round(th, 9), t.round(9).tolist()
    (30.0, [2.0, -1.0])
    """
    ca, cb = a.mean(0), b.mean(0)
    A, B = a - ca, b - cb
    num = np.sum(A[:, 0] * B[:, 1] - A[:, 1] * B[:, 0])
    den = np.sum(A[:, 0] * B[:, 0] + A[:, 1] * B[:, 1])
    theta = float(np.degrees(np.arctan2(num, den)))
    return theta, cb - _rot(theta) @ ca


def rms_against(truth, theta_deg: float, t, points: np.ndarray) -> float:
    """RMS distance between the estimated and the true transform of ``points`` (``truth``
    has ``true_apply``), the success measure of the issue (under 2 px).

    Parameters
    ----------
    truth : object
        Has ``true_apply(points)`` (:class:`microcal.synth.points.RegistrationCase`).
    theta_deg : float
        Estimated rotation, degrees.
    t : (float, float)
        Estimated translation.
    points : ndarray, shape (n, 2)
        Where the two transforms are compared.

    Returns
    -------
    float
        RMS distance in pixels.
    """
    est = transform(points, theta_deg, t)
    return float(np.sqrt(np.mean(np.sum((est - truth.true_apply(points)) ** 2, axis=1))))


def check_cloud(points: np.ndarray, where: str) -> np.ndarray:
    """A point cloud checked for registration: at least 3 finite pixel positions, not all in one place.

    A coordinate beyond :data:`LARGEST_PIXEL` is not a pixel (a typo, another unit): one such
    point drags ICP's and the swarm's translation to 1e100 px with exit 0. Points that all
    coincide (to 1e-9 of their magnitude) leave the rotation undetermined: any angle fits them
    equally well, so the answer would be arbitrary.

    Parameters
    ----------
    points : array_like, shape (n, 2)
    where : str
        The cloud's name or file, for messages.

    Returns
    -------
    ndarray, shape (n, 2)

    Raises
    ------
    UserInputError
        Too few points, a non-finite or too large coordinate (naming its row), or every point at
        the same place.

    Examples
    --------
    >>> check_cloud([[5, 5], [5, 5], [5, 5]], "a.csv")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: a.csv: all 3 points are at (5, 5): the rotation is not determined
    """
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(P) < 3:
        raise UserInputError(f"{where}: {len(P)} points; registration needs at least 3")
    if not np.all(np.isfinite(P)):
        raise UserInputError(f"{where}: non-finite coordinates")
    check_magnitude(P, where, ["x", "y"], largest=LARGEST_PIXEL, why="not a pixel coordinate")
    spread = float(np.max(np.abs(P - P[0])))
    if spread <= 1e-9 * max(1.0, float(np.max(np.abs(P)))):
        raise UserInputError(f"{where}: all {len(P)} points are at ({P[0, 0]:g}, {P[0, 1]:g}): "
                             f"the rotation is not determined")
    return P


def _check_clouds(a, b) -> tuple[np.ndarray, np.ndarray]:
    return check_cloud(a, "cloud A"), check_cloud(b, "cloud B")


# ------------------------------------------------------------------ trimmed ICP
def _icp(A: np.ndarray, tree: cKDTree, B: np.ndarray, theta: float, t: np.ndarray, *, trim: float,
         max_iter: int = 60, tol: float = 1e-7) -> tuple[float, np.ndarray, int]:
    keep_n = max(3, int(round(trim * len(A))))
    for it in range(1, max_iter + 1):
        d, j = tree.query(transform(A, theta, t))
        keep = np.argpartition(d, keep_n - 1)[:keep_n] if keep_n < len(A) else np.arange(len(A))
        new_theta, new_t = kabsch(A[keep], B[j[keep]])
        moved = abs(new_theta - theta) + np.abs(new_t - t).max()
        theta, t = new_theta, new_t
        if moved < tol:
            break
    return theta, t, it


def _inlier_stats(A: np.ndarray, tree: cKDTree, theta: float, t, trim: float) -> tuple[int, float]:
    d, _ = tree.query(transform(A, theta, t))
    kept = np.sort(d)[:max(3, int(round(trim * len(A))))]
    sigma = np.median(kept) / _RAYLEIGH_MEDIAN
    inl = d <= max(3.5 * sigma, 1e-9)
    return int(inl.sum()), float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf")


# ------------------------------------------------------------------ voting
def _rotated(A0: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(np.deg2rad(angles)), np.sin(np.deg2rad(angles))
    return (c[:, None] * A0[:, 0] - s[:, None] * A0[:, 1],
            s[:, None] * A0[:, 0] + c[:, None] * A0[:, 1])                 # (n_ang, nA) each


def _vote(A: np.ndarray, B: np.ndarray, angles: np.ndarray, bin_px: float, n_best: int,
          n_vote: int = 40):
    """The ``n_best`` (angle, translation) peaks of the translation votes, best first.

    Stage 1 scores every angle by the largest 2x2-bin block of the votes of ``n_vote``
    evenly picked A points; stage 2 takes, for the best angles, the median translation of
    all pairs in the winning block.
    """
    ca = A.mean(0)
    A0 = A - ca
    sub = A0[np.linspace(0, len(A0) - 1, min(n_vote, len(A0))).round().astype(int)]
    rx, ry = _rotated(sub, angles)
    reach = np.abs(sub).max()
    x0, y0 = B[:, 0].min() - reach - bin_px, B[:, 1].min() - reach - bin_px
    inv = 1.0 / bin_px
    fx, fy = (B[:, 0].max() + reach - x0) * inv + 2, (B[:, 1].max() + reach - y0) * inv + 2
    if len(angles) * float(fx) * float(fy) > MAX_VOTE_CELLS:  # Python floats: inf, no warning
        raise UserInputError(f"clouds A and B span {max(fx, fy) * bin_px:.3g} px: too wide for the "
                             f"translation vote at bin_px={bin_px:g} (pixel coordinates expected)")
    nx, ny = int(fx), int(fy)
    # single precision and one int32 cell index: the votes are the whole cost of the search
    bx = ((B[:, 0] - x0) * inv).astype(np.float32)
    by = ((B[:, 1] - y0) * inv).astype(np.float32)
    ix = (bx[None, None, :] - (rx * inv).astype(np.float32)[:, :, None]).astype(np.int32)
    iy = (by[None, None, :] - (ry * inv).astype(np.float32)[:, :, None]).astype(np.int32)
    ix *= ny
    ix += iy
    ix += (np.arange(len(angles), dtype=np.int32) * (nx * ny))[:, None, None]
    hist = np.bincount(ix.ravel(), minlength=len(angles) * nx * ny).reshape(len(angles), nx, ny)
    block = hist[:, :-1, :-1] + hist[:, 1:, :-1] + hist[:, :-1, 1:] + hist[:, 1:, 1:]
    per_angle = block.reshape(len(angles), -1)
    best_cell = per_angle.argmax(axis=1)
    score = per_angle[np.arange(len(angles)), best_cell]
    peaks = []
    for ai in np.argsort(-score, kind="stable")[:n_best]:
        cx, cy = divmod(int(best_cell[ai]), ny - 1)
        fx, fy = _rotated(A0, angles[ai:ai + 1])
        dx = B[:, 0][None, :] - fx[0][:, None] - x0
        dy = B[:, 1][None, :] - fy[0][:, None] - y0
        sel = (dx >= cx * bin_px) & (dx < (cx + 2) * bin_px) & (dy >= cy * bin_px) & (dy < (cy + 2) * bin_px)
        shift = np.array([np.median(dx[sel]) + x0, np.median(dy[sel]) + y0])
        theta = float(angles[ai])
        peaks.append((theta, shift - _rot(theta) @ ca))
    return peaks


def _robust(A, B, *, max_angle_deg, angle_step_deg, bin_px, trim, n_best, n_vote=40):
    tree = cKDTree(B)
    span = min(float(max_angle_deg), 180.0)
    angles = np.arange(-span, span + 1e-9, angle_step_deg)
    if span == 180.0:
        angles = angles[:-1] if np.isclose(angles[-1] - angles[0], 360.0) else angles
    best, evals = None, 0
    for theta0, t0 in _vote(A, B, angles, bin_px, n_best, n_vote):
        theta, t, it = _icp(A, tree, B, theta0, t0, trim=trim, max_iter=30, tol=1e-3)   # screening
        evals += it
        d, _ = tree.query(transform(A, theta, t))
        loss = float(np.sum(np.sort(d)[:max(3, int(round(trim * len(A))))] ** 2))
        if best is None or loss < best[2]:
            best = (theta, t, loss)
    theta, t, it = _icp(A, tree, B, best[0], best[1], trim=trim)                   # polish the winner
    best, evals = (theta, t), evals + it
    inl, rms = _inlier_stats(A, tree, best[0], best[1], trim)
    return (best[0], best[1], inl, rms), evals, tree


# ------------------------------------------------------------------ PSO
def registration_problem(a: np.ndarray, b: np.ndarray, *, loss: str = "squared", trim: float = 0.7,
                         max_angle_deg: float = 20.0, shift_range: float = 300.0) -> Problem:
    """The paper's registration loss as a vectorised :class:`swarmfit.Problem`.

    Parameters ``(theta_deg, dx, dy)``: ``B ~ R(theta) (A - c) + c + (dx, dy)`` with ``c``
    A's centroid, ``theta`` within ``+-max_angle_deg`` and ``dx, dy`` within
    ``+-shift_range / 2``.

    Parameters
    ----------
    a, b : ndarray, shape (n, 2)
    loss : {"squared", "trimmed"}
        The paper's sum of squared nearest-neighbour distances, or its closest ``trim`` share.
    trim : float
    max_angle_deg, shift_range : float

    Returns
    -------
    Problem
        ``extra["to_transform"](x) -> (theta_deg, t)`` in the ``B ~ R A + t`` convention.

    Examples
    --------
    >>> from microcal.synth.points import registration_case
    >>> c = registration_case(seed=2, dropout=0.0, noise_px=0.0, n_extra=0)
    >>> p = registration_problem(c.a, c.b)
    >>> ca = c.a.mean(0); x = [c.theta_deg, *(c.true_apply(ca[None])[0] - ca)]
    >>> float(p.fun(np.array([x]))[0]) < 1e-18
    True
    """
    A, B = _check_clouds(a, b)
    if loss not in ("squared", "trimmed"):
        raise UserInputError(f"loss: expected 'squared' or 'trimmed', got {loss!r}")
    tree = cKDTree(B)
    ca = A.mean(0)
    A0 = A - ca
    keep_n = max(3, int(round(trim * len(A))))

    def fun(X: np.ndarray) -> np.ndarray:
        c, s = np.cos(np.deg2rad(X[:, 0])), np.sin(np.deg2rad(X[:, 0]))
        px = c[:, None] * A0[:, 0] - s[:, None] * A0[:, 1] + (ca[0] + X[:, 1:2])
        py = s[:, None] * A0[:, 0] + c[:, None] * A0[:, 1] + (ca[1] + X[:, 2:3])
        d, _ = tree.query(np.column_stack([px.ravel(), py.ravel()]))
        d2 = (d ** 2).reshape(len(X), -1)
        if loss == "trimmed":
            d2 = np.partition(d2, keep_n - 1, axis=1)[:, :keep_n]
        return d2.sum(axis=1)

    def to_transform(x) -> tuple[float, np.ndarray]:
        theta = float(x[0])
        return theta, ca + np.asarray(x[1:3], dtype=float) - _rot(theta) @ ca

    half = shift_range / 2
    problem = Problem(fun=fun, bounds=[(-max_angle_deg, max_angle_deg), (-half, half), (-half, half)],
                      names=["theta_deg", "dx", "dy"], name="registration")
    problem.extra["to_transform"] = to_transform
    return problem


def fit_points(a: np.ndarray, b: np.ndarray, *, method: str = "robust", seed=None,
               max_angle_deg: float | None = None, angle_step_deg: float = 3.0, bin_px: float = 12.0,
               trim: float = 0.7, n_best: int = 5, max_iter: int | None = None) -> Registration:
    """Register cloud ``a`` onto cloud ``b`` (module docstring).

    Parameters
    ----------
    a, b : ndarray, shape (n, 2), (m, 2)
    method : str
        One of :data:`METHODS`.
    seed : int or Generator, optional
        For the PSO methods.
    max_angle_deg : float, optional
        Rotation range searched: default 180 (any rotation) for ``"robust"``, 20 (the
        paper's range) for the PSO methods.
    angle_step_deg, bin_px, n_best : float, float, int
        The robust search's angle grid, vote bin and number of peaks refined.
    trim : float
        Share of pairs kept by the trimmed ICP and the trimmed loss.
    max_iter : int, optional
        PSO iterations (default the paper's 1000).

    Returns
    -------
    Registration
    """
    A, B = _check_clouds(a, b)
    register = choose(METHODS, method)
    if not 0 < trim <= 1:
        raise UserInputError(f"trim: expected a share in (0, 1], got {trim}")
    t0 = time.perf_counter()
    settings = {"method": method, "seed": seed, "max_angle_deg": max_angle_deg, "angle_step_deg": angle_step_deg,
                "bin_px": bin_px, "trim": trim, "n_best": n_best, "max_iter": max_iter}
    theta, t, inl, rms, nfev, seed_used = register(A, B, settings)
    return Registration(theta_deg=float(theta), tx=float(t[0]), ty=float(t[1]), rms=rms, inliers=inl,
                        time_s=time.perf_counter() - t0, method=method, nfev=int(nfev), seed=seed_used)


def _register_robust(A, B, settings):
    """``robust``: rotations voted on a grid, the best peaks refined by trimmed ICP."""
    max_angle = settings["max_angle_deg"]
    (theta, t, inl, rms), nfev, _ = _robust(A, B, max_angle_deg=180.0 if max_angle is None else max_angle,
                                            angle_step_deg=settings["angle_step_deg"], bin_px=settings["bin_px"],
                                            trim=settings["trim"], n_best=settings["n_best"])
    return theta, t, inl, rms, nfev, None


def _register_icp(A, B, settings):
    """``icp``: plain ICP from the identity."""
    tree = cKDTree(B)
    theta, t, nfev = _icp(A, tree, B, 0.0, np.zeros(2), trim=1.0)
    inl, rms = _inlier_stats(A, tree, theta, t, settings["trim"])
    return theta, t, inl, rms, nfev, None


def _register_pso(A, B, settings):
    """``pso`` and ``pso-trimmed``: the paper's PSO on the squared or the trimmed loss."""
    max_angle = settings["max_angle_deg"]
    problem = registration_problem(A, B, loss="squared" if settings["method"] == "pso" else "trimmed",
                                   trim=settings["trim"], max_angle_deg=20.0 if max_angle is None else max_angle)
    opts = dict(PAPER_PSO)
    if settings["max_iter"] is not None:
        opts["max_iter"] = int(settings["max_iter"])
    res = swarmfit.minimize(problem, method="pso", seed=settings["seed"], options=opts)
    theta, t = problem.extra["to_transform"](res.x)
    inl, rms = _inlier_stats(A, cKDTree(B), theta, t, settings["trim"])
    return theta, t, inl, rms, res.nfev, res.seed


#: the registrations, name -> ``fn(A, B, settings) -> (theta, t, inliers, rms, nfev, seed)``; the names are
#: :data:`microcal.choices.POINTS_METHODS`
METHODS = {"robust": _register_robust, "pso": _register_pso, "pso-trimmed": _register_pso, "icp": _register_icp}


def repeat_points(a: np.ndarray, b: np.ndarray, *, method: str = "robust", runs: int = 10, seed: int = 0,
                  max_angle_deg: float | None = None, max_iter: int | None = None, trim: float = 0.7,
                  execution: Execution | None = None, checkpoint: Any = None, executor: Any = None,
                  n_workers: int | None = None, progress: bool | None = None) -> list[Registration]:
    """Repeated seeded registrations; the PSO methods through :func:`swarmfit.repeat`.

    The deterministic methods (``"robust"``, ``"icp"``) give the same transform every run
    (each run is timed anew).

    Parameters
    ----------
    a, b, method, max_angle_deg, max_iter, trim
        As :func:`fit_points`.
    runs : int
    seed : int
        Study seed (run seeds derive from it as in :func:`swarmfit.repeat`).
    execution : swarmfit.execution.Execution, optional
        Where the PSO runs go (:func:`swarmfit.repeat`; the problem is sent as a
        :class:`swarmfit.study.ProblemSpec`, built there): executor, workers, progress bar.
    checkpoint : swarmfit.runner.Checkpoint, optional
        Saves each finished PSO run.
    executor, n_workers, progress
        Deprecated (one release): pass ``execution=``.

    Returns
    -------
    list of Registration
        In run order.

    Examples
    --------
    >>> from microcal.synth.points import registration_case
    >>> c = registration_case(seed=3)
    >>> rs = repeat_points(c.a, c.b, method="pso", runs=2, seed=1, max_iter=60)
    >>> len(rs), rs[0].seed != rs[1].seed, rs[0].nfev
    (2, True, 3000)
    """
    execution = execution_from_legacy("microcal.points.repeat_points", execution, executor=executor,
                                      n_workers=n_workers, progress=progress)
    A, B = _check_clouds(a, b)
    if method not in ("pso", "pso-trimmed"):
        return [fit_points(A, B, method=method, max_angle_deg=max_angle_deg, trim=trim)
                for _ in range(runs)]
    kwargs = {"a": A, "b": B, "loss": "squared" if method == "pso" else "trimmed", "trim": trim,
              "max_angle_deg": 20.0 if max_angle_deg is None else max_angle_deg}
    problem = registration_problem(**kwargs)
    opts = dict(PAPER_PSO)
    if max_iter is not None:
        opts["max_iter"] = int(max_iter)
    study = swarmfit.repeat(["pso"], ProblemSpec(problem.name, registration_problem, kwargs), runs=runs, seed=seed,
                            options=opts, keep_traces=False, checkpoint=checkpoint, **repeat_options(execution))
    tree = cKDTree(B)
    out = []
    for _, row in study.table.sort_values("run").iterrows():
        theta, t = problem.extra["to_transform"](np.asarray(row["x"]))
        inl, rms = _inlier_stats(A, tree, theta, t, trim)
        out.append(Registration(theta_deg=float(theta), tx=float(t[0]), ty=float(t[1]), rms=rms, inliers=inl,
                                time_s=float(row["time_s"]), method=method, nfev=int(row["nfev"]),
                                seed=int(row["seed"])))
    return out
