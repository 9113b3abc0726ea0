"""The one error type of the analysis (no heavy imports: the command line catches it)."""

__all__ = ["AnalysisError"]  # what `analysis` offers of this module


class AnalysisError(ValueError):
    """Bad input a user can fix; the message is one line naming the fix."""
