"""State estimation of the targets."""

from mjtrack.estimation.filter import TeamKalmanFilter

__all__ = ["TeamKalmanFilter"]
