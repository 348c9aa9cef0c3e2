"""The deprecated old paths and names (microcal.aliases): the same objects, with a DeprecationWarning naming the new."""
import importlib
import pickle
import sys
import warnings

import pytest

import microcal.focus.fit
from microcal.aliases import renamed


def _fresh_import(name):
    sys.modules.pop(name, None)
    with pytest.warns(DeprecationWarning, match=rf"{name} is deprecated \(kept for one release\): import "):
        return importlib.import_module(name)


def test_an_old_module_path_is_the_new_module_with_a_warning():
    old = _fresh_import("microcal.focuscal")
    assert old is microcal.focus.fit
    with pytest.warns(DeprecationWarning, match=r"fit_calibration is deprecated \(kept for one release\): use "
                                                r"microcal.focus.fit.fit_focus"):
        assert old.fit_calibration is microcal.focus.fit.fit_focus


def test_an_old_function_name_of_a_package_warns_and_unknown_names_still_fail():
    import microcal.distortion as d

    with pytest.warns(DeprecationWarning, match="microcal.distortion.repeat_distortion"):
        assert d.repeat_fits is d.repeat_distortion
    with pytest.raises(AttributeError, match="no_such_name"):
        d.no_such_name  # noqa: B018


def test_an_object_pickled_under_the_old_path_loads_as_the_new_class():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        old = importlib.import_module("microcal.undistort")
    from microcal.distortion.model import identity_params
    from microcal.distortion.undistort import DistortionModel

    model = old.DistortionModel(identity_params(), (10, 8), 5.0)
    data = pickle.dumps(model, protocol=0).replace(b"microcal.distortion.undistort", b"microcal.undistort")
    assert b"microcal.undistort" in data
    assert type(pickle.loads(data)) is DistortionModel


def test_renamed_serves_only_the_names_it_maps():
    getter = renamed("microcal.focus.fit", {"old": "fit_focus"})
    with pytest.warns(DeprecationWarning):
        assert getter("old") is microcal.focus.fit.fit_focus
    with pytest.raises(AttributeError):
        getter("fit_focus")


def test_the_colour_modules_old_paths_are_the_colour_packages_modules():
    import microcal.colour
    import microcal.colour.models
    import microcal.colour.posterior

    assert _fresh_import("microcal.colourpost") is microcal.colour.posterior
    assert _fresh_import("microcal.colourmodels") is microcal.colour.models
    with pytest.warns(DeprecationWarning, match="microcal.colour.fit_ccm is deprecated"):
        assert microcal.colour.fit_ccm is microcal.colour.fit_colour
    assert microcal.colour.colour_posterior is microcal.colour.posterior.colour_posterior
