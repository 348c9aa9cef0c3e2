"""Library errors named by the command line's flags.

The library names its parameters in errors (``"method: unknown 'x'; expected one of ..."``,
:func:`microcal.choices.check_choice`); a command shows the flag the user typed
(``"--method: unknown 'x'; ..."``). :func:`flag_errors` wraps a command's ``run_*`` function with
the parameters it maps.

Examples
--------
>>> from swarmfit.errors import UserInputError
>>> @flag_errors("max_iter")
... def run(args):
...     raise UserInputError("max_iter: expected a positive integer, got 0")
>>> run(None)
Traceback (most recent call last):
...
swarmfit.errors.UserInputError: --max-iter: expected a positive integer, got 0
"""
from __future__ import annotations

import functools
from typing import Callable

from swarmfit.errors import UserInputError

__all__ = ["flag_errors", "flag_message"]


def flag_message(message: str, parameters: tuple[str, ...]) -> str:
    """``message`` with a leading ``"<parameter>: "`` of ``parameters`` written as its flag.

    Parameters
    ----------
    message : str
        A library error's message.
    parameters : tuple of str
        The library parameters that are this command's options (``max_iter`` is ``--max-iter``).

    Returns
    -------
    str
        The message the command line prints.

    Examples
    --------
    >>> flag_message("order: expected 3, 4, 5 or auto, got 7", ("order", "method"))
    '--order: expected 3, 4, 5 or auto, got 7'
    >>> flag_message("cal.csv: row 3: not a number", ("order",))
    'cal.csv: row 3: not a number'
    """
    head, sep, rest = message.partition(": ")
    if sep and head in parameters:
        return f"--{head.replace('_', '-')}: {rest}"
    return message


def flag_errors(*parameters: str) -> Callable[[Callable], Callable]:
    """Decorate a command's ``run_*(args)``: a :class:`~swarmfit.errors.UserInputError` naming one of
    ``parameters`` leaves it naming the flag (same exception, same class, message rewritten).

    Parameters
    ----------
    *parameters : str
        Library parameters that are the command's options.

    Returns
    -------
    callable
        The decorator.
    """
    def decorate(run: Callable) -> Callable:
        @functools.wraps(run)
        def wrapped(*args, **kwargs):
            try:
                return run(*args, **kwargs)
            except UserInputError as exc:
                if exc.args and isinstance(exc.args[0], str):
                    exc.args = (flag_message(exc.args[0], parameters),) + exc.args[1:]
                raise

        return wrapped

    return decorate
