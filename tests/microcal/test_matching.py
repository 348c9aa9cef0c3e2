"""Template matching (microcal.matching) on real photographs with known offsets."""
import numpy as np
import pytest

from microcal.images import channel_stack
from microcal.matching import METHODS, match_stacks, match_template, ncc_map, sad_at, sad_map, table4
from microcal.synth.matching import TABLE4_TRUTH, template_case
from swarmfit.errors import UserInputError

SMALL = dict(size=(320, 180), template_size=(52, 90))


@pytest.fixture(scope="module")
def rocket_small():
    return template_case("rocket", position=(129, 56), seed=3, **SMALL)


def _random_case(seed, shape=(70, 110), tsize=(18, 25)):
    rng = np.random.default_rng(seed)
    image = rng.random(shape + (3,)).astype(np.float32)
    y, x = int(rng.integers(0, shape[0] - tsize[0] + 1)), int(rng.integers(0, shape[1] - tsize[1] + 1))
    template = np.clip(image[y:y + tsize[0], x:x + tsize[1]] + rng.normal(0, 0.05, tsize + (3,)), 0, 1)
    return image, template.astype(np.float32), x, y


@pytest.mark.parametrize("channel", ["value", "hue", "saturation", "hsv", "grey"])
def test_sea_finds_the_exhaustive_minimum(channel):
    for seed in range(8):
        image, template, _, _ = _random_case(seed)
        t, i = channel_stack(template, channel), channel_stack(image, channel)
        full = sad_map(i, t)
        r = match_stacks(t, i, "sea")
        assert (r.y, r.x) == np.unravel_index(full.argmin(), full.shape)
        assert r.loss * t.size == pytest.approx(full.min(), rel=1e-6)


def test_sea_is_exact_on_photographs_with_random_positions():
    for seed, name in enumerate(["coffee", "astronaut", "chelsea", "immunohistochemistry"]):
        case = template_case(name, size=(200, 150), template_size=(40, 50), position=None,
                             noise=0.03, seed=seed)
        t, i = channel_stack(case.template, "value"), channel_stack(case.image, "value")
        full = sad_map(i, t)
        r = match_stacks(t, i, "sea")
        assert (r.x, r.y) == (case.x, case.y)
        assert (r.y, r.x) == np.unravel_index(full.argmin(), full.shape)
        assert r.nfev < full.size / 4  # most positions are never compared pixel by pixel


def test_sad_map_and_sad_at_agree():
    image, template, _, _ = _random_case(11)
    t, i = channel_stack(template, "hsv"), channel_stack(image, "hsv")
    full = sad_map(i, t)
    ys, xs = np.array([0, 5, 52]), np.array([0, 17, 85])
    np.testing.assert_allclose(sad_at(i, t, ys, xs), full[ys, xs], rtol=1e-6)


@pytest.mark.parametrize("channel", ["grey", "hsv"])
def test_ncc_map_matches_scikit_image(channel):
    from skimage.feature import match_template as skimage_match

    image, template, _, _ = _random_case(5)
    t, i = channel_stack(template, channel), channel_stack(image, channel)
    ours = ncc_map(i, t)
    ref = skimage_match(i.astype(np.float64), t.astype(np.float64))[..., 0]
    np.testing.assert_allclose(ours, ref, atol=2e-5)


@pytest.mark.parametrize("method", [m for m in METHODS if m not in ("pso", "pso-ramp", "dpso")])
def test_deterministic_searches_find_the_true_position(method, rocket_small):
    r = match_template(rocket_small.template, rocket_small.image, method=method)
    assert (r.x, r.y) == (rocket_small.x, rocket_small.y)
    assert r.nfev > 0 and r.time_s > 0 and r.method == method


@pytest.mark.slow
@pytest.mark.parametrize("method", ["pso", "pso-ramp", "dpso"])
def test_swarm_searches_exact_in_ten_of_ten_seeded_runs(method, rocket_small):
    t, i = channel_stack(rocket_small.template, "value"), channel_stack(rocket_small.image, "value")
    found = [match_stacks(t, i, method, seed=s, cycles=600) for s in range(10)]
    assert [(r.x, r.y) for r in found] == [(rocket_small.x, rocket_small.y)] * 10
    assert len({r.nfev for r in found}) > 1 or method != "dpso"  # the seeds differ


def test_swarm_search_repeats_with_its_seed(rocket_small):
    t, i = channel_stack(rocket_small.template, "value"), channel_stack(rocket_small.image, "value")
    a, b = (match_stacks(t, i, "pso", seed=4, cycles=200) for _ in range(2))
    assert (a.x, a.y, a.loss, a.nfev, a.seed) == (b.x, b.y, b.loss, b.nfev, b.seed)
    assert 50 * 200 < a.nfev <= 50 * 200 + 8 * 50  # the swarm's calls plus the final descent


@pytest.mark.slow
def test_table4_reproduction_on_the_papers_geometry():
    case = template_case("rocket", seed=0)  # 640 x 360 image, 105 x 180 template at (258, 112)
    table = table4(case.template, case.image, TABLE4_TRUTH, runs=10, seed=0, cycles=400)
    assert len(table) == 10 and table["variable_exact"].all() and table["fixed_exact"].all()
    assert (table["fixed_ms"] > 0).all() and table["seed"].nunique() == 10


def test_bad_inputs_are_one_line_errors():
    image = np.zeros((20, 30, 3), np.float32)
    with pytest.raises(UserInputError, match="larger than the image"):
        match_template(np.zeros((25, 10, 3), np.float32), image)
    with pytest.raises(UserInputError, match="channels"):
        match_template(np.zeros((5, 5), np.float32), image)
    with pytest.raises(UserInputError, match="method: unknown 'nope'; expected one of sea, "):
        match_template(image[:5, :5], image, method="nope")
    with pytest.raises(UserInputError, match="no hue channel"):
        match_template(image[:5, :5, 0], image[..., 0], channel="hue")
    with pytest.raises(UserInputError, match="^cycles: "):
        match_template(image[:5, :5], image, method="pso", cycles=1)


def test_template_equal_to_image_has_one_position():
    image = np.random.default_rng(0).random((12, 9)).astype(np.float32)
    for method in ("sea", "exhaustive", "ncc", "pyramid", "pso"):
        r = match_template(image, image, method=method, channel="grey", seed=1, cycles=5)
        assert (r.x, r.y) == (0, 0)


def test_a_template_or_image_without_detail_is_refused():
    from microcal.matching import check_detail

    rng = np.random.default_rng(0)
    check_detail(rng.random((6, 6, 1)).astype(np.float32), "t.png")
    check_detail(np.r_[np.zeros(35), 1 / 65535].reshape(6, 6, 1), "t.png")      # one 16-bit level is detail
    with pytest.raises(UserInputError, match=r"^t.png: no detail in the hue channel \(every pixel 0\)"):
        check_detail(np.zeros((6, 6, 1), np.float32), "t.png", "hue")


def test_repeat_match_gives_each_run_its_derived_seed_as_one_search_would():
    from microcal.matching import repeat_match
    from swarmfit.rng import spawn_seeds

    img = np.random.default_rng(0).random((40, 50, 1))
    runs = repeat_match(img[5:15, 7:19], img, "pso", runs=2, seed=1, cycles=20)
    assert [r.seed for r in runs] == spawn_seeds(1, 2)
    one = match_stacks(img[5:15, 7:19], img, "pso", seed=runs[0].seed, cycles=20)
    assert (one.x, one.y, one.nfev) == (runs[0].x, runs[0].y, runs[0].nfev)
    exact = repeat_match(img[5:15, 7:19], img, "sea", runs=2)
    assert [(r.x, r.y, r.seed) for r in exact] == [(7, 5, None)] * 2
