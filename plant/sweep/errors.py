"""The one error type of the sweep."""

from fuzzyrled.errors import FuzzyError

__all__ = ["SweepError"]


class SweepError(FuzzyError, ValueError):
    """A sweep that cannot run: a bad ``--vary``, an impossible range, a foreign output folder."""
