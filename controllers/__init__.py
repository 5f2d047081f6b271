"""Controllers: solvers of the per-step program behind one interface."""
