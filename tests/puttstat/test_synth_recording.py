"""puttstat.synth.recording: strokes in a row, each starting from rest at address."""
import numpy as np

from puttstat.synth.players import sample_player_params
from puttstat.synth.recording import ADDRESS_PX, recording_trajectory, strokes_trajectory
from swarmfit.rng import make_rng


def test_one_start_per_player_at_the_last_address_frame():
    x_px, starts = recording_trajectory(["P1", "P3", "P5"], seed=0, rest_frames=50)
    assert len(starts) == 3 and starts[0] == 49
    for s in starts:
        assert np.all(x_px[s - 49:s + 1] == ADDRESS_PX)   # at rest up to the start
        assert x_px[s + 5] != ADDRESS_PX                  # moving after it


def test_the_same_seed_gives_the_same_recording():
    a, _ = recording_trajectory(["P2"], seed=4)
    b, _ = recording_trajectory(["P2"], seed=4)
    c, _ = recording_trajectory(["P2"], seed=5)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_strokes_in_a_row_concatenate():
    one, _ = recording_trajectory(["P1"], seed=0)
    p = sample_player_params("P1", make_rng(0)[1])
    two, starts = strokes_trajectory([p, p])
    assert np.array_equal(two, np.concatenate([one, one])) and starts[1] == one.size + starts[0]
