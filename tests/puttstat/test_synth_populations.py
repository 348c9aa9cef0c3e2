"""puttstat.synth.populations: players drawn inside Table 2's ranges, with their own variation."""
import numpy as np
import pytest

from puttstat.phases import phases_batch
from puttstat.synth.players import table2
from puttstat.synth.populations import (
    FREE_PHASES,
    VARIATION_RANGE,
    random_correlation,
    random_player,
    table2_ranges,
    write_strokes,
)


def test_ranges_span_the_papers_six_players():
    ranges = table2_ranges()
    for k in FREE_PHASES:
        values = [r[k] for r in table2()]
        assert ranges[k] == (min(values), max(values))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_correlation_is_a_correlation_matrix(seed):
    R = random_correlation(np.random.default_rng(seed))
    assert np.allclose(R, R.T) and np.allclose(np.diag(R), 1) and np.linalg.eigvalsh(R).min() > 0
    assert np.abs(R - np.eye(5)).max() > 0.05    # not independent


@pytest.fixture(scope="module")
def drawn():
    return random_player("Q1", 7)


def test_a_drawn_player_lies_inside_table2s_ranges(drawn):
    ranges = table2_ranges()
    assert all(ranges[k][0] <= drawn.player.target[k] <= ranges[k][1] for k in FREE_PHASES)
    assert VARIATION_RANGE[0] <= drawn.variation <= VARIATION_RANGE[1]


def test_a_drawn_players_curve_has_its_phases(drawn):
    ph = phases_batch(drawn.player.params[None], t_max=drawn.player.t_max)
    for k in ("backswing_frames", "downswing_frames", "follow_through_frames"):
        assert float(ph[k][0]) == pytest.approx(drawn.player.target[k], rel=0.03), k


def test_the_same_seed_draws_the_same_player(drawn):
    again = random_player("Q1", 7)
    assert np.array_equal(again.player.params, drawn.player.params) and again.variation == drawn.variation


def test_strokes_are_written_with_their_player(drawn, tmp_path):
    files = write_strokes(tmp_path, drawn, 2, seed=3)
    assert [p for _, p in files] == ["Q1", "Q1"] and all(f.read_text().startswith("# fps:") for f, _ in files)
