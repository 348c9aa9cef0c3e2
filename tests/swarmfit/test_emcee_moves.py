"""swarmfit.emcee_moves: the ensemble independence move is a module-level class (it pickles),
keeps a Gaussian invariant; swarmfit.moves loads it only when used."""
import pickle
import subprocess
import sys

import emcee
import numpy as np

from swarmfit.emcee_moves import EnsembleIndependenceMove
from swarmfit.moves import ensemble_independence_move, named_moves


def test_the_factory_returns_the_module_level_class():
    move = ensemble_independence_move(scale=1.1, df=4.0)
    assert type(move) is EnsembleIndependenceMove
    assert (move.scale, move.df) == (1.1, 4.0)
    assert isinstance(move, emcee.moves.RedBlueMove)


def test_named_ensemble_moves_use_it():
    assert type(named_moves("ensemble")[0][0]) is EnsembleIndependenceMove


def test_pickle_round_trip_proposes_the_same():
    move = EnsembleIndependenceMove(scale=1.2, df=5.0)
    again = pickle.loads(pickle.dumps(move))
    assert type(again) is EnsembleIndependenceMove and (again.scale, again.df) == (1.2, 5.0)
    rng = np.random.default_rng(0)
    s, c = rng.normal(size=(8, 2)), [rng.normal(size=(8, 2))]
    q1, f1 = move.get_proposal(s, c, np.random.RandomState(3))
    q2, f2 = again.get_proposal(s, c, np.random.RandomState(3))
    assert np.array_equal(q1, q2) and np.array_equal(f1, f2)


def test_a_standard_normal_stays_invariant():
    p0 = np.random.default_rng(1).normal(size=(16, 2))
    sampler = emcee.EnsembleSampler(16, 2, lambda X: -0.5 * (X * X).sum(axis=1),
                                    moves=EnsembleIndependenceMove(), vectorize=True)
    sampler.random_state = np.random.RandomState(2).get_state()
    sampler.run_mcmc(p0, 500)
    draws = sampler.get_chain(discard=100, flat=True)
    assert np.allclose(draws.mean(axis=0), 0.0, atol=0.1) and np.allclose(draws.var(axis=0), 1.0, atol=0.15)


def test_importing_swarmfit_moves_does_not_import_emcee():
    code = "import sys, swarmfit.moves; print('emcee' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
