"""Progress display of long runs, for forcenet's commands and its engines.

:func:`progress_bar` gives a tqdm bar on a terminal and a few plain lines otherwise
(:class:`LineProgress`); ``FORCENET_PROGRESS=bar|lines|off`` overrides the choice. The
implementation is the private module ``forcenet._progress``.
"""

from forcenet._progress import LineProgress, progress_bar

__all__ = ["LineProgress", "progress_bar"]
