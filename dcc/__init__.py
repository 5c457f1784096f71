"""dcc: a standalone compiler for the Diderot language, emitting C."""

__version__ = "0.1.0"
