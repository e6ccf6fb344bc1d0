"""Preferential attachment: do nodes with more contacts (or more force) gain new ones faster?

An *attachment event* is one end of a new edge landing on a node that was present
before. Events that share the same state of the network - the new contacts between
two frames of a trajectory, or the edges of one arriving node in a growing graph -
form a *group*; within a group the nodes at risk and their current degree ``k`` (or
strength ``s``) are fixed. :class:`AttachmentData` stores exactly the sufficient
statistics (per group and value: how many nodes were at risk, how many events chose
one of them), so the same estimators run on contact-network trajectories
(:func:`attachment_data` of a trajectory) and on the growth histories of
:mod:`forcenet.network.models`.

Estimators
----------
:func:`fit_kernel`
    Maximum likelihood for ``A(k) = k^alpha`` (the PAFit idea, Pham, Sheridan and
    Shimodaira, PLoS ONE 10, e0137796 (2015)): each event chooses node ``i`` among
    the nodes present with probability ``A(k_i) / sum_j A(k_j)``. This is a
    conditional logit in ``log k``; the log-likelihood is concave, maximised by
    Newton's method, with a profile-likelihood (default) or Wald interval. Nodes
    with value 0 get their own free weight ``A(0)`` (the power law is 0 there); if
    no event ever chose a value-0 node the MLE of ``A(0)`` is 0 and those nodes drop
    out. Several events of one group are treated as independent draws (with
    replacement), as in PAFit.
:func:`jnb_kernel`
    Jeong, Neda and Barabasi, Europhys. Lett. 61, 567 (2003): the attachment rate
    per node of degree k relative to the group mean, pooled over groups, and the
    *cumulative* kernel ``kappa(k) = sum_{k' < k} A(k') ~ k^(alpha + 1)``, whose
    log-log slope gives ``alpha``.
:func:`newman_kernel`
    Newman, Phys. Rev. E 64, 025102 (2001): the histogram of the values of chosen
    nodes, each event weighted by ``1 / p_g(k)`` (the share of degree-k nodes when
    it happened), averaged over the groups in which k occurs; ``alpha`` from a
    weighted log-log fit.

The last two are the classical nonparametric pictures; only :func:`fit_kernel`
gives a calibrated interval.

Modules: :mod:`~forcenet.network.attachment.events` (the events and their sufficient
statistics), :mod:`~forcenet.network.attachment.likelihood` (:func:`fit_kernel`),
:mod:`~forcenet.network.attachment.nonparametric` (:func:`jnb_kernel`,
:func:`newman_kernel`).
"""

from forcenet.network.attachment.events import (
    AttachmentData,
    AttachmentRecorder,
    attachment_data,
)
from forcenet.network.attachment.likelihood import KernelFit, fit_kernel
from forcenet.network.attachment.nonparametric import (
    KernelEstimate,
    jnb_kernel,
    newman_kernel,
)

__all__ = [
    "AttachmentData",
    "AttachmentRecorder",
    "attachment_data",
    "KernelFit",
    "KernelEstimate",
    "fit_kernel",
    "jnb_kernel",
    "newman_kernel",
]
