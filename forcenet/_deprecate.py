"""Old spellings of renamed parameters and functions, accepted with a DeprecationWarning.

forcenet speaks one vocabulary (docs/api-vocabulary.md): ``alpha`` is a significance level
(an interval's confidence is ``1 - alpha``) everywhere. The decorators here keep code written
against an old spelling working for one release while telling its author what to write.
"""

from __future__ import annotations

import functools
import warnings

from forcenet.errors import InputError

__all__ = [
    "check_alpha",
    "confidence_to_alpha",
    "renamed_function",
    "renamed_parameter",
    "significance_to_alpha",
    "warn_renamed_attribute",
]


def renamed_parameter(old: str, new: str, convert=None, hint: str = ""):
    """Accept keyword ``old`` for ``new``, warning; ``convert`` maps an old value to a new one.

    ``inspect.signature`` of the decorated function shows only the new spelling.

    Parameters
    ----------
    old, new : str
        The deprecated and the current keyword.
    convert : callable, optional
        Maps a value given as ``old`` to the value of ``new`` (default unchanged).
    hint : str
        Added to the warning (e.g. how the two values relate).

    Returns
    -------
    callable
        A decorator.
    """

    def decorate(func):
        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            if old in kwargs:
                if new in kwargs:
                    raise InputError(
                        f"{func.__name__}() got both {old}= (deprecated) and {new}=; "
                        f"pass only {new}="
                    )
                value = kwargs.pop(old)
                kwargs[new] = value if convert is None or value is None else convert(value)
                warnings.warn(
                    f"{func.__qualname__}({old}=...) is deprecated; pass {new}="
                    + (f" ({hint})" if hint else ""),
                    DeprecationWarning,
                    stacklevel=2,
                )
            return func(*args, **kwargs)

        return wrapper

    return decorate


def _one_minus(level):
    return 1.0 - float(level)


def confidence_to_alpha(func):
    """``level=0.95`` (a confidence) becomes ``alpha=0.05``, with a DeprecationWarning.

    Parameters
    ----------
    func : callable
        A function whose significance keyword is ``alpha``.

    Returns
    -------
    callable
        ``func`` also accepting the deprecated ``level``.
    """
    return renamed_parameter("level", "alpha", _one_minus, "alpha = 1 - confidence level")(func)


def significance_to_alpha(func):
    """``level=0.05`` (a significance) becomes ``alpha=0.05``, with a DeprecationWarning.

    Parameters
    ----------
    func : callable
        A function whose significance keyword is ``alpha``.

    Returns
    -------
    callable
        ``func`` also accepting the deprecated ``level``.
    """
    return renamed_parameter("level", "alpha")(func)


def renamed_function(func, old: str):
    """A callable under the old name ``old`` that warns and calls ``func``.

    Parameters
    ----------
    func : callable
        The function under its current name.
    old : str
        Its deprecated name.

    Returns
    -------
    callable
        The alias.
    """

    @functools.wraps(func)
    def alias(*args, **kwargs):
        warnings.warn(
            f"{old}() is deprecated; use {func.__module__}.{func.__name__}()",
            DeprecationWarning,
            stacklevel=2,
        )
        return func(*args, **kwargs)

    alias.__name__ = old
    alias.__qualname__ = old
    rest = (func.__doc__ or "").partition("\n")[2]
    alias.__doc__ = f"Deprecated name of :func:`{func.__module__}.{func.__name__}`.\n{rest}"
    return alias


def check_alpha(alpha, name: str = "alpha", allow_none: bool = False):
    """``alpha`` as a float in (0, 1) (or None when allowed), else an InputError.

    Parameters
    ----------
    alpha : float or None
        The significance level to check.
    name : str
        Its name in the error message.
    allow_none : bool
        Whether None passes (e.g. "no interval").

    Returns
    -------
    float or None
        ``alpha`` as a float.

    Raises
    ------
    InputError
        ``alpha`` is not a number in (0, 1).
    """
    if alpha is None and allow_none:
        return None
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number in (0, 1), got {alpha!r}") from None
    if not 0.0 < a < 1.0:
        raise InputError(f"{name} must lie in (0, 1), got {alpha!r}")
    return a


def warn_renamed_attribute(class_name: str, old: str, new: str) -> None:
    """Warn that ``cls.old`` is read under its deprecated name (call from the property).

    Parameters
    ----------
    class_name : str
        Class name.
    old : str
        Deprecated attribute name.
    new : str
        Current attribute name.
    """
    warnings.warn(
        f"{class_name}.{old} is deprecated; read {class_name}.{new}",
        DeprecationWarning,
        stacklevel=3,
    )
