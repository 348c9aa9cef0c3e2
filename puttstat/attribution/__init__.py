"""Who made this stroke? P(player | stroke) from the players' signatures.

The golf paper (Sect. 6.2, last paragraph) ends with "a given putting stroke has a higher
probability of belonging to a player instead of another" but never computes it. This
package does, for small studies (15-30 trials per player):

Features
    By default the six phase quantities of a fitted stroke (Table 2 columns that are not
    sums of others): ``backswing_frames``, ``neg_amplitude``, ``downswing_frames``,
    ``follow_through_frames``, ``pos_amplitude``, ``impact_speed``. They describe the
    curve, not the parametrisation, so they do not suffer from the label switching and
    phase wrapping of raw sinusoid parameters (two parameter sets giving the same curve
    give the same features); ``impact_frame``, ``putt_frames`` and ``time_s`` are sums of
    these and would make covariances singular. The canonical parameters themselves
    (:func:`~puttstat.attribution.features.feature_set` ``"params"``/``"both"``; angles handled as circular) are
    available, but a stroke's sinusoids partly cancel (amplitudes of 15-30 cm for a
    20 cm backswing), so quite different parameter vectors draw nearly the same curve:
    on the synthetic Table 2 players, fitted parameters classified at chance level
    where the phase quantities reached ~98 % accuracy.
Class model
    Durations, amplitudes and speeds are modelled on a log scale (``log |x|``: they vary
    multiplicatively from trial to trial); then one Gaussian per player on the features, ``N(mu_c, Sigma_c)``, with
    ``Sigma_c = (1 - lam) S_c + lam P``: the class sample covariance shrunk toward the
    pooled within-class covariance ``P``, itself Ledoit-Wolf shrunk toward a scaled
    identity (in standardised units), so no covariance is ever singular. ``lam`` is
    chosen by stratified cross-validated log loss over a grid (``shrinkage="auto"``),
    together with the structure: full covariances, or diagonal ones (variances only,
    the naive-Bayes family) (``structure="auto"``): the most pooled candidate within two
    standard errors of the best (``lam = 1``, full, is LDA's shared covariance).
    The mean's own uncertainty inflates the covariance by ``1 + 1/n_c``.
Stroke uncertainty
    A stroke's features are not exact: each stroke carries a feature covariance
    ``Sigma_x`` (from its posterior samples, or a Laplace approximation of its fit).
    The predictive likelihood is ``N(x; mu_c, (1 + 1/n_c) Sigma_c + Sigma_x)``. With
    ``deconvolve=True`` the training strokes' mean covariance is first subtracted from
    each class covariance (their spread already contains their own fit noise), with an
    eigenvalue floor, so the noise is not counted twice.
Calibration
    ``P(c | x) = (1 - eps) softmax((log L_c + log pi_c) / T) + eps / C``; the temperature
    ``T`` (temperature scaling, searched in [0.5, 50]) and the small uniform floor
    ``eps`` (0.001-0.03: no player is ever given less than ``eps / C``, which bounds the
    cost of a stroke unlike its player's training strokes) minimise the log loss of
    out-of-fold predictions on the training data.
Unknown player
    ``D2 = min_c`` squared Mahalanobis distance of ``x`` to the players under the
    predictive covariances. A stroke is "unknown" when ``D2`` exceeds the ``1 - q``
    quantile (``q = unknown_quantile``, default 0.03) of the out-of-fold ``D2`` of the
    training strokes: about ``q`` of known players' strokes are flagged. The threshold and
    ``q`` are stored in ``model.json``.

Modules (each public name lives in one of them)
    :mod:`~puttstat.attribution.features` (a fitted stroke's features and their covariance),
    :mod:`~puttstat.attribution.gaussians` (the class Gaussians and their likelihoods),
    :mod:`~puttstat.attribution.crossval` (folds, out-of-fold predictions, the search),
    :mod:`~puttstat.attribution.calibration` (temperature and floor, the log losses),
    :mod:`~puttstat.attribution.unknown` (our unknown-player threshold and the plain baseline's),
    :mod:`~puttstat.attribution.training` (:func:`~puttstat.attribution.training.fit_attribution`),
    :mod:`~puttstat.attribution.model` (:class:`~puttstat.attribution.model.AttributionModel`,
    ``model.json``), :mod:`~puttstat.attribution.baselines` (scikit-learn baselines),
    :mod:`~puttstat.attribution.evaluation` (metrics, cross-validation, fresh strokes),
    :mod:`~puttstat.attribution.stacking` (the stacked candidate: convex weights over every
    candidate's out-of-fold probabilities) and
    :mod:`~puttstat.attribution.estimator` (the scikit-learn estimator ``SignatureClassifier`` and
    the transformer ``StrokeFeatures``, raw strokes -> features; their classes in
    :mod:`~puttstat.attribution.sklearn_estimator`). Both are importable from
    ``puttstat.attribution`` itself: ``make_pipeline(StrokeFeatures(), SignatureClassifier())``
    takes raw strokes.

Import cost matters here: ``puttstat attribute`` loads a model with numpy only
(:mod:`~puttstat.attribution.model`); scikit-learn is imported only by the baselines and the
estimator, when used.

Examples
--------
>>> import numpy as np
>>> from puttstat.attribution.training import fit_attribution
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, size=(20, 2)) for m in (0.0, 4.0)])
>>> y = np.repeat(["P1", "P2"], 20)
>>> model = fit_attribution(X, y, feature_names=["f1", "f2"], seed=0)
>>> p = model.predict_proba(np.array([[0.0, 0.0], [4.0, 4.0]]))
>>> p.argmax(axis=1).tolist(), bool(np.allclose(p.sum(axis=1), 1))
([0, 1], True)
"""

__all__ = ["SignatureClassifier", "StrokeFeatures"]  # noqa: F822 (imported lazily: scikit-learn is heavy)


def __getattr__(name):  # PEP 562: scikit-learn is imported only when the estimator is used
    if name in __all__:
        from . import estimator

        return getattr(estimator, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
