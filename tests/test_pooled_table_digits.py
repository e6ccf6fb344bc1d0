"""The pooled table prints enough digits to show its verdict.

An ensemble row read "elastic_response 1 [1, 1] ... differs from 1": a slope of
0.99994 with a CI of [0.99991, 0.99997] printed to 4 significant digits. The row now
prints the estimate, the interval and the verdict's interval with as many digits as it
takes for the interval to exclude the prediction as printed.
"""

from __future__ import annotations

import re

from forcenet.pooling import pool
from forcenet.report.pooled import pooled_markdown


def row(md: str, name: str) -> list[str]:
    line = next(x for x in md.splitlines() if x.startswith(f"| {name} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", text)]


def test_a_ci_just_below_one_is_printed_below_one():
    r = pool(
        [0.99992, 0.99994, 0.99996], [1e-5, 1e-5, 1e-5], prediction=1.0, name="elastic_response"
    )
    assert r.ci[1] < 1.0 and "differs from 1" in r.verdict
    cells = row(pooled_markdown([r]), "elastic_response")
    est, ci, verdict = cells[2], cells[3], cells[8]
    lo, hi = numbers(ci)
    assert lo < hi < 1.0, ci  # printed, the interval excludes 1 as the verdict says
    assert float(est) != 1.0 and lo < float(est) < hi
    assert verdict.startswith("differs from 1 at 95%")
    vlo, vhi = numbers(verdict.split("CI", 1)[1])
    assert (vlo, vhi) == (lo, hi)


def test_ordinary_rows_keep_four_digits():
    r = pool([0.91, 1.02, 0.97], [0.03, 0.04, 0.05], prediction=1.0, name="hydrostatic_growth")
    cells = row(pooled_markdown([r]), "hydrostatic_growth")
    assert cells[2] == f"{r.estimate:.4g}" and cells[3] == f"[{r.ci[0]:.4g}, {r.ci[1]:.4g}]"
    assert cells[8] == r.verdict
