"""swarmfit.optimizers, the old name of swarmfit.optimisers kept for one release: it and its modules
still import, as the new modules themselves, with a DeprecationWarning naming the new package."""
import importlib
import sys

import pytest

import swarmfit.optimisers
import swarmfit.optimisers.pso


@pytest.fixture
def fresh(monkeypatch):
    for name in [n for n in sys.modules if n == "swarmfit.optimizers" or n.startswith("swarmfit.optimizers.")]:
        monkeypatch.delitem(sys.modules, name)


def test_the_old_package_warns_and_names_the_new_one(fresh):
    with pytest.warns(DeprecationWarning, match="swarmfit.optimizers is deprecated.*import swarmfit.optimisers"):
        old = importlib.import_module("swarmfit.optimizers")
    assert old.resolve is swarmfit.optimisers.resolve and old.__all__ == swarmfit.optimisers.__all__


def test_its_modules_are_the_new_modules(fresh):
    with pytest.warns(DeprecationWarning):
        from swarmfit.optimizers.pso import run
    old = importlib.import_module("swarmfit.optimizers.pso")
    assert old is swarmfit.optimisers.pso and run is swarmfit.optimisers.pso.run
    assert old.__spec__.name == "swarmfit.optimisers.pso"   # its own spec, not the old name's


def test_a_module_that_never_existed_is_still_missing(fresh):
    with pytest.warns(DeprecationWarning), pytest.raises(ModuleNotFoundError):
        importlib.import_module("swarmfit.optimizers.no_such_family")
