"""Shared feature arrays of the attribution tests (Gaussian classes; LDA's own world)."""
import numpy as np

CENTRES = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 1.0], [0.0, 3.0, -1.0], [2.0, 2.0, 2.5]])


def gaussian_classes(n_per=25, seed=0, centres=CENTRES, scale=1.0):
    rng = np.random.default_rng(seed)
    X = np.vstack([rng.normal(c, scale, size=(n_per, len(c))) for c in centres])
    y = np.repeat([f"P{i + 1}" for i in range(len(centres))], n_per)
    return X, y


def shared_covariance_world(seed, n_per):
    """Six classes with one shared, correlated covariance (LDA's own assumptions), centred
    so that no feature keeps one sign (no log scale)."""
    rng = np.random.default_rng(1234)  # the same world for every seed
    A = rng.normal(size=(5, 5)) * 0.5 + np.eye(5)
    centres = rng.normal(size=(6, 5)) * 1.6
    centres -= centres.mean(axis=0)
    data = np.random.default_rng(seed)
    X = np.vstack([c + data.normal(size=(n_per, 5)) @ A.T for c in centres])
    return X, np.repeat([f"P{i + 1}" for i in range(6)], n_per)
