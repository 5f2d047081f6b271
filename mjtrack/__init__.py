"""mjtrack: adaptive and risk-aware target tracking with heterogeneous robot teams."""

from mjtrack import signals
from mjtrack.gl import choose_backend

__version__ = "0.1.0"

choose_backend()

# numpy's and scipy's BLAS libraries start their threads on import: started here, they never
# take Ctrl-C (mjtrack.signals)
with signals.held():
    import numpy  # noqa: F401, E402
    import scipy.linalg  # noqa: F401, E402
