"""One parameter vocabulary across the public API.

``alpha`` is a significance level everywhere (an interval's confidence is ``1 - alpha``);
no public function or method takes ``level``, and the old ``level=`` spellings still work
with a DeprecationWarning and give the same result.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import warnings

import numpy as np
import pytest

import forcenet
from forcenet import tails
from forcenet.network import attachment, comparison, models


def _public_callables():
    seen = set()
    for info in pkgutil.walk_packages(forcenet.__path__, "forcenet."):
        if any(part.startswith("_") for part in info.name.split(".")) or ".cli" in info.name:
            continue
        mod = importlib.import_module(info.name)
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name, None)
            if obj is None or id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isfunction(obj):
                yield f"{info.name}.{name}", obj
            elif inspect.isclass(obj):
                for meth_name, meth in vars(obj).items():
                    if not meth_name.startswith("_") and inspect.isfunction(meth):
                        yield f"{info.name}.{name}.{meth_name}", meth


def test_no_public_function_takes_level():
    offenders = [
        qual for qual, fn in _public_callables() if "level" in inspect.signature(fn).parameters
    ]
    assert not offenders, f"public callables taking `level` (use alpha): {offenders}"


def test_the_vocabulary_check_sees_methods_and_functions():
    found = {fn for _, fn in _public_callables()}
    assert inspect.unwrap(tails.analyze_tails) in {inspect.unwrap(f) for f in found}
    names = {q for q, _ in _public_callables()}
    assert any(q.endswith("TailAnalysis.best") for q in names)
    assert any(q.endswith("ChiSquareGoodnessOfFit.rejected") for q in names)


def test_significance_parameters_are_alpha():
    for fn in (
        tails.analyze_tails,
        tails.fit_family,
        tails.weak_force_exponent,
        attachment.fit_kernel,
        comparison.tail_type,
    ):
        assert "alpha" in inspect.signature(fn).parameters, fn.__qualname__


def _exp_sample(n=3000, seed=0):
    return 1.0 + np.random.default_rng(seed).exponential(0.5, n)


def test_old_level_spelling_warns_and_means_the_same():
    x = _exp_sample()
    new = tails.fit_family(x, "exponential", 1.0, alpha=0.1)
    with pytest.warns(DeprecationWarning, match=r"level=.*deprecated.*alpha"):
        old = tails.fit_family(x, "exponential", 1.0, level=0.9)
    assert old.ci == new.ci and old.level == new.level == 0.9

    res = tails.analyze_tails(x, xmin=1.0, weak=False, families=("exponential", "power_law"))
    with pytest.warns(DeprecationWarning):
        assert res.best(level=0.05) == res.best(alpha=0.05)

    h = models.nonlinear_preferential_attachment(400, 1, 1.0, rng=3)
    with pytest.warns(DeprecationWarning):
        old_fit = attachment.fit_kernel(h, level=0.9)
    assert old_fit.ci == attachment.fit_kernel(h, alpha=0.1).ci


def test_both_spellings_at_once_is_an_error():
    from forcenet.errors import InputError

    with pytest.raises(InputError, match="both level= .* and alpha="):
        tails.fit_family(_exp_sample(), "exponential", 1.0, alpha=0.1, level=0.9)


def test_renamed_attachment_names_warn():
    with pytest.warns(DeprecationWarning, match="nonlinear_preferential_attachment"):
        f = models.nonlinear_pa
    assert f is models.nonlinear_preferential_attachment
    with pytest.warns(DeprecationWarning, match="exponent"):
        h = models.nonlinear_preferential_attachment(200, 1, alpha=0.5, rng=3)
    fit = attachment.fit_kernel(h)
    with pytest.warns(DeprecationWarning, match="KernelFit.exponent"):
        assert fit.alpha == fit.exponent
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert "exponent" in fit.to_dict()
