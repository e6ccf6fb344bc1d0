import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from numpy.testing import assert_allclose  # noqa: E402

from forcenet import plot  # noqa: E402
from forcenet.io.synthetic import make_packing  # noqa: E402
from forcenet.network import attachment, chains, distributions, models  # noqa: E402
from forcenet.network import comparison as compare  # noqa: E402


def test_degree_distributions_one_curve_per_graph():
    h = models.barabasi_albert(500, 2, rng=1)
    d = {
        "BA": distributions.degree_distribution(h.graph()),
        "packing": distributions.degree_distribution(make_packing(200, seed=1)),
    }
    ax = plot.degree_distributions(d)
    assert len(ax.get_lines()) == 2
    assert ax.get_xscale() == "log"
    y = ax.get_lines()[0].get_ydata()
    assert y[0] == 1.0 and np.all(np.diff(y) <= 0)  # a CCDF


def test_attachment_kernel_line_has_the_ml_slope():
    h = models.nonlinear_preferential_attachment(1500, 2, 0.5, rng=2)
    fit = attachment.fit_kernel(h)
    ax = plot.attachment_kernel(attachment.newman_kernel(h), fit)
    line = ax.get_lines()[1]
    x, y = line.get_xdata(), line.get_ydata()
    slope = np.polyfit(np.log(x), np.log(y), 1)[0]
    assert_allclose(slope, fit.exponent, rtol=1e-9, atol=0)


def test_heterogeneity_curves_and_kernel_exponents():
    s1 = models.force_urn([1.0, 2.0, 4.0], [7.0, 70.0])
    curves = {"urn": compare.heterogeneity(s1)}
    ax = plot.heterogeneity_curves(curves)
    assert ax.get_xscale() == "log"  # load spans 11x
    assert_allclose(ax.get_lines()[0].get_ydata(), curves["urn"].gini, rtol=0, atol=0)
    traj = [
        make_packing(200, seed=5, compression=c, pressure=1000.0 * (1 + 10 * c))
        for c in (0.02, 0.04, 0.06)
    ]
    tab = compare.compare_with_models(traj, models=("barabasi-albert",), rng=1)
    ax = plot.kernel_exponents(tab)
    assert len(ax.get_yticklabels()) == 2


def test_force_chain_picture_draws_every_link_twice():
    s = make_packing(300, seed=4)
    fc = chains.force_chains(s)
    ax = plot.force_chain_picture(s, fc)
    segs = ax.collections[-1].get_segments()
    assert len(segs) == 2 * fc.links.size
    assert "force chains" in ax.get_title()
