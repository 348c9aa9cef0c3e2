"""Optional dependencies: which extra installs a module, and one error that says so.

The core install (``pip install swarmfit-toolkit``) fits a stroke, a posterior and every
microscope calibration. Videos, PDF/HTML reports, Dask, nlopt's algorithms, the COCO suites and
the scikit-learn attribution models come with extras (``[video]``, ``[report]``, ``[dask]``,
``[nlopt]``, ``[coco]``, ``[ml]``; ``[all]`` installs every one). Code that needs one of them
imports it through :func:`import_optional`, so a user without the extra reads which ``pip
install`` line to run (a :class:`MissingExtraError`, which the command lines turn into one
line on stderr and exit code 2) instead of a traceback.

Examples
--------
>>> import_optional("json", "reading a file").__name__    # any importable module comes back
'json'
>>> EXTRAS["typst"]
'report'
>>> install_line("ml")
"pip install 'swarmfit-toolkit[ml]'"
"""
from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

from .errors import UserInputError

__all__ = ["EXTRAS", "DISTRIBUTION", "MissingExtraError", "import_optional", "install_line", "require"]

#: the name this project is installed under (what ``pip install`` takes)
DISTRIBUTION = "swarmfit-toolkit"

#: top-level module -> the extra of pyproject.toml that installs it
EXTRAS: dict[str, str] = {
    "av": "video",
    "jinja2": "report",
    "typst": "report",
    "dask": "dask",
    "distributed": "dask",
    "nlopt": "nlopt",
    "cocoex": "coco",
    "sklearn": "ml",
}


class MissingExtraError(UserInputError):
    """An optional dependency is not installed; the message names the ``pip install`` line.

    Parameters
    ----------
    module : str
        The module that could not be imported (its top-level package names the extra).
    purpose : str
        What needs it, the message's subject.
    parameter : str, optional
        The parameter the error is about (a command line shows its flag instead).

    Examples
    --------
    >>> str(MissingExtraError("typst", "a PDF report"))
    "a PDF report needs the optional package 'typst', which is not installed: pip install 'swarmfit-toolkit[report]'"
    """

    def __init__(self, module: str, purpose: str, parameter: str | None = None):
        package = module.split(".")[0]
        extra = EXTRAS.get(package)
        how = install_line(extra) if extra else f"pip install {package}"
        super().__init__(f"{purpose} needs the optional package {package!r}, which is not installed: {how}",
                         parameter=parameter)
        self.module, self.extra = module, extra


def install_line(extra: str) -> str:
    """The ``pip install`` command that adds ``extra`` to this project's install.

    Parameters
    ----------
    extra : str
        A key of ``[project.optional-dependencies]`` in pyproject.toml.

    Returns
    -------
    str

    Examples
    --------
    >>> install_line("video")
    "pip install 'swarmfit-toolkit[video]'"
    """
    return f"pip install '{DISTRIBUTION}[{extra}]'"


def import_optional(module: str, purpose: str, parameter: str | None = None) -> ModuleType:
    """Import ``module`` (dotted names allowed), or raise :class:`MissingExtraError` naming its extra.

    Parameters
    ----------
    module : str
        The module to import, e.g. ``"av"`` or ``"sklearn.linear_model"``.
    purpose : str
        What needs it, as the error's subject (``"reading a video"``).
    parameter : str, optional
        The parameter the error is about (a command line shows its flag instead).

    Returns
    -------
    types.ModuleType

    Raises
    ------
    MissingExtraError
        When the module's package is not installed (an error raised while a present package
        imports is not hidden: it propagates as it is).

    Examples
    --------
    >>> import_optional("os.path", "paths").__name__ in ("posixpath", "ntpath")
    True
    >>> try:
    ...     import_optional("sklearn_not_here", "a test")
    ... except MissingExtraError as exc:
    ...     print(exc)
    a test needs the optional package 'sklearn_not_here', which is not installed: pip install sklearn_not_here
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        top = module.split(".")[0]
        if exc.name is not None and exc.name.split(".")[0] != top:
            raise   # the package is there but one of its own dependencies is missing: say that as it is
        raise MissingExtraError(module, purpose, parameter=parameter) from None


def require(modules, purpose: str) -> None:
    """Check, without importing them, that the optional ``modules`` are installed.

    A command calls it before its work starts, so a missing extra is said at once rather than
    after an hour of fits (finding a module costs microseconds; importing scikit-learn a second).

    Parameters
    ----------
    modules : iterable of str
        Top-level module names (:data:`EXTRAS`' keys).
    purpose : str
        What needs them, as the error's subject.

    Raises
    ------
    MissingExtraError
        For the first module that is not installed.

    Examples
    --------
    >>> require(["json", "os"], "a test")
    >>> try:
    ...     require(["typst_not_here"], "a test")
    ... except MissingExtraError as exc:
    ...     print(exc.module)
    typst_not_here
    """
    for module in modules:
        try:
            found = importlib.util.find_spec(module.split(".")[0]) is not None
        except (ImportError, ValueError):   # a finder that refuses the name
            found = False
        if not found:
            raise MissingExtraError(module, purpose)
