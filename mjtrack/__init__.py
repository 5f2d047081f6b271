"""mjtrack: adaptive and risk-aware target tracking with heterogeneous robot teams."""

from mjtrack.gl import choose_backend

__version__ = "0.1.0"

choose_backend()
