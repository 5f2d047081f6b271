"""mjtrack: adaptive and risk-aware target tracking with heterogeneous robot teams."""

__version__ = "0.1.0"
