import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from puttstat import model
from swarmfit.errors import UserInputError

T = np.arange(0.0, 220.0)


def test_paper_bounds_and_names():
    b = model.bounds(3)
    np.testing.assert_allclose(b[:, 0], [0, 0, -math.pi] * 3)
    np.testing.assert_allclose(b[:, 1], [35, 0.03, math.pi, 35, 0.05, math.pi, 35, 0.05, math.pi])
    assert model.param_names(3) == ["a1", "b1", "c1", "a2", "b2", "c2", "a3", "b3", "c3"]
    for k in (1, 2, 4):
        assert model.bounds(k).shape == (3 * k, 2)
    with pytest.raises(UserInputError):
        model.bounds(5)


def test_batch_evaluation_matches_single():
    rng = np.random.default_rng(0)
    lo, hi = model.bounds(3).T
    X = lo + (hi - lo) * rng.random((7, 9))
    Y = model.curve(X, T)
    for i in range(7):
        np.testing.assert_allclose(Y[i], model.curve(X[i], T))
        direct = sum(X[i, 3 * k] * np.sin(X[i, 3 * k + 1] * T + X[i, 3 * k + 2]) for k in range(3))
        np.testing.assert_allclose(Y[i], direct, atol=1e-12)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    lo, hi = model.bounds(3).T
    for _ in range(5):
        x = lo + (hi - lo) * rng.random(9)
        J = model.jacobian(x, T)
        h = 1e-6 * np.maximum(1, np.abs(x))
        Jn = np.stack([(model.curve(x + h[i] * np.eye(9)[i], T) - model.curve(x - h[i] * np.eye(9)[i], T))
                       / (2 * h[i]) for i in range(9)], axis=1)
        np.testing.assert_allclose(J, Jn, rtol=1e-5, atol=1e-5 * np.abs(J).max())


def test_derivative_matches_finite_differences():
    x = np.array([10.0, 0.02, 0.3, 4.0, 0.04, -1.0, 2.0, 0.045, 2.0])
    d = model.curve_derivative(x, T)
    dn = (model.curve(x, T + 1e-5) - model.curve(x, T - 1e-5)) / 2e-5
    np.testing.assert_allclose(d, dn, atol=1e-7)


params3 = st.tuples(*[st.tuples(st.floats(-35, 35), st.floats(1e-4, 0.03 if i == 0 else 0.05),
                                st.floats(-10, 10)) for i in range(3)])


@settings(max_examples=150, deadline=None)
@given(params3, st.permutations([1, 2]), st.lists(st.booleans(), min_size=3, max_size=3),
       st.lists(st.integers(-2, 2), min_size=3, max_size=3))
def test_canonical_form_property(p, perm, flips, wraps):
    x = np.array(p, dtype=float).ravel()
    c = model.canonical(x)
    # same curve
    np.testing.assert_allclose(model.curve(c, T), model.curve(x, T), atol=1e-9 * (1 + np.abs(x[0::3]).sum()))
    # idempotent
    np.testing.assert_allclose(model.canonical(c), c, atol=1e-12)
    # in the box
    lo, hi = model.bounds(3).T
    assert np.all(c >= lo - 1e-12) and np.all(c <= hi + 1e-12)
    # equivalent parameters (swap components 2 and 3, flip signs, add 2 pi k) -> same vector
    comps = [x[0:3].copy(), x[3:6].copy(), x[6:9].copy()]
    order = [0] + list(perm)
    y = []
    for j, i in enumerate(order):
        a, b, ph = comps[i]
        if flips[j]:
            a, ph = -a, ph + math.pi
        y += [a, b, ph + 2 * math.pi * wraps[j]]
    cy = model.canonical(np.array(y))
    assert np.allclose(cy, c, atol=1e-8) or _equal_up_to_phase_wrap(cy, c), (cy, c)


def _equal_up_to_phase_wrap(u, v):
    d = np.abs(u - v)
    d[2::3] = np.minimum(d[2::3], 2 * math.pi - d[2::3])
    return bool(np.all(d < 1e-8))


def test_canonical_batch_and_special_components():
    X = np.array([[1.0, 0.01, 0.0, -2.0, 0.04, 0.0, 1.0, 0.02, 3.0],
                  [0.0, 0.01, 2.0, 1.0, 0.0, -2.0, 1.0, 0.02, 0.0]])
    C = model.canonical(X)
    np.testing.assert_allclose(C[0], model.canonical(X[0]))
    assert C[0, 4] == 0.02 and C[0, 7] == 0.04  # b2 <= b3 after sorting
    assert C[1, 2] == 0.0                        # zero amplitude -> phase 0
    # b = 0 component is the constant 1 * sin(-2): stored as |value|, phase -pi/2
    k = int(np.flatnonzero(C[1, 1::3] == 0)[0])
    assert math.isclose(C[1, 3 * k], abs(math.sin(-2.0))) and math.isclose(C[1, 3 * k + 2], -math.pi / 2)
    np.testing.assert_allclose(model.curve(C, T), model.curve(X, T), atol=1e-12)


def test_linear_part_round_trip_and_projection():
    x = np.array([12.0, 0.02, -0.5, 3.0, 0.035, 1.0, 1.5, 0.045, 2.0])
    theta, beta = model.to_linear(x)
    np.testing.assert_allclose(model.from_linear(theta, beta), model.canonical(x))
    p = model.stroke_problem(T, model.curve(x, T))
    A = p.linear.design(theta)
    np.testing.assert_allclose(A @ beta, model.curve(x, T), atol=1e-10)
    # batched design
    AA = p.linear.design(np.stack([theta, theta]))
    assert AA.shape == (2, T.size, 6)


def test_stroke_problem_objective_residuals_jacobian():
    rng = np.random.default_rng(2)
    x = np.array([12.0, 0.02, -0.5, 3.0, 0.035, 1.0, 1.5, 0.045, 2.0])
    y = model.curve(x, T) + rng.normal(0, 0.5, T.size)
    p = model.stroke_problem(T, y, name="s.csv")
    X = np.stack([x, x * 0.9])
    F = p.fun(X)
    np.testing.assert_allclose(F[0], np.mean((model.curve(x, T) - y) ** 2))
    np.testing.assert_allclose(F, [p.scale * np.sum(p.residuals(z) ** 2) for z in X])
    np.testing.assert_allclose(p.grad(x), 2 / T.size * model.jacobian(x, T).T @ p.residuals(x))
    assert p.names[0] == "a1" and p.dim == 9


@pytest.mark.parametrize("frames,x,msg", [
    (np.arange(5.0), np.zeros(5), "need at least 10 points"),
    (np.array([0.0, 1, 1, 2, 3, 4, 5, 6, 7, 8, 9]), np.zeros(11), "strictly increasing"),
    (np.arange(12.0), np.r_[np.zeros(11), np.nan], "NaN or infinite"),
])
def test_stroke_problem_bad_data(frames, x, msg):
    with pytest.raises(UserInputError, match=msg) as e:
        model.stroke_problem(frames, x, name="bad.csv")
    assert "bad.csv" in str(e.value)


def test_canonical_of_a_batch_equals_canonical_row_by_row():
    """The batch path sorts only the rows whose frequencies 2..K are out of order (ties
    go through the full key); every row must come out as it does alone."""
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(-35, 35, 40), rng.uniform(0, 0.03, 40), rng.uniform(-7, 7, 40),
                         rng.uniform(-35, 35, 40), rng.uniform(0, 0.05, 40), rng.uniform(-7, 7, 40),
                         rng.uniform(-35, 35, 40), rng.uniform(0, 0.05, 40), rng.uniform(-7, 7, 40)])
    X[:5, 7] = X[:5, 4]                                   # equal frequencies: tie-breaking
    batch = model.canonical(X)
    rows = np.array([model.canonical(x) for x in X])
    np.testing.assert_array_equal(batch, rows)
    assert np.all(batch[:, 4] <= batch[:, 7])


def test_frequency_bounds_are_physical_and_scale_with_the_frame_rate():
    # the paper's bounds are per frame at 210 fps: the same rad/s at every camera
    for fps in (60.0, 120.0, 210.0, 500.0):
        b = model.bounds(3, fps=fps)
        np.testing.assert_allclose(b[1::3, 1] * fps, [0.03 * 210, 0.05 * 210, 0.05 * 210])
        np.testing.assert_array_equal(b[0::3], model.bounds(3)[0::3])   # amplitudes, phases unchanged
        np.testing.assert_array_equal(b[2::3], model.bounds(3)[2::3])
        p = model.stroke_problem(T, np.zeros(T.size), 3, fps=fps)
        np.testing.assert_array_equal(p.bounds, b)
        np.testing.assert_array_equal(p.linear.theta_bounds, b[1::3])
    x = np.array([10.0, 0.02, 0.5, 3.0, 0.045, -1.0])
    x120 = model.rescale_frame_rate(x, 210.0, 120.0)
    np.testing.assert_allclose(model.curve(x120, T * 120 / 210), model.curve(x, T))
    for bad in (0, -1.0, float("nan"), "fast"):
        with pytest.raises(UserInputError, match="fps"):
            model.bounds(3, fps=bad)


@pytest.mark.parametrize("fps", [0.5, 2e6, 1e300, float("inf")])
def test_check_fps_refuses_a_rate_outside_its_range(fps):
    with pytest.raises(UserInputError, match="--fps must be between 1 and 1e\\+06 frames per second"):
        model.check_fps(fps, "--fps")


def test_check_fps_and_positive_number_keep_their_ends():
    assert model.check_fps(1) == 1.0 and model.check_fps("1e6") == 1e6
    with pytest.raises(UserInputError, match="must be a positive number of frames per second"):
        model.check_fps(-3)
    with pytest.raises(UserInputError, match="x must be between 0 and 5 s, got 6"):
        model.positive_number(6, "x", "s", within=(0, 5))
    assert model.positive_number(5, "x", within=(0, 5)) == 5.0


@pytest.mark.parametrize("value", [True, False, [1], "abc", None])
def test_check_fps_is_the_one_message_for_every_bad_frame_rate(value):
    with pytest.raises(UserInputError, match="^config.json: fps must be a positive number of frames per second, got"):
        model.check_fps(value, "config.json: fps")
