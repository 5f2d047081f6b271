"""Δ, φ and π against independent computation."""

import numpy as np
import pytest
from scipy import integrate

from mjtrack.model.gramian import transition_powers
from mjtrack.model.margin import effective_margin, sensing_margin
from mjtrack.model.risk import immunity, immunity_gradient, risk_field, risk_peak
from mjtrack.model.sensors import SensorCatalogue

OUTER = SensorCatalogue(h=np.array([[1.0, 0], [0, 1.0], [1.0, 1.0]]), w=np.ones(3),
                        lam=np.ones(3)).outer
POWERS = transition_powers(np.tile(np.eye(2), (2, 1, 1)), 1)


def margin(gamma, deploy=None):
    gamma = np.array(gamma, dtype=np.int8)
    deploy = gamma if deploy is None else np.array(deploy, dtype=np.int8)
    return sensing_margin(gamma, deploy, OUTER, POWERS)


def test_paper_margins(exp1):
    assert margin(np.ones((2, 3))) == pytest.approx(np.sqrt(6) - np.sqrt(2), abs=1e-12)
    exp2 = [[1, 1, 1], [1, 1, 1], [0, 0, 1], [1, 1, 0]]
    assert margin(exp2) == pytest.approx(3 - np.sqrt(2), abs=1e-12)


def test_unobservable_team_has_non_positive_margin():
    deploy = np.ones((3, 3))
    assert margin([[1, 0, 0], [1, 0, 0], [0, 0, 0]], deploy) == pytest.approx(
        min(0.0, np.sqrt(2) - np.sqrt(2)))
    assert margin([[1, 0, 0], [0, 0, 0], [0, 0, 0]], deploy) == pytest.approx(1 - np.sqrt(2))
    assert margin([[0, 0, 0]] * 3, deploy) == pytest.approx(-np.sqrt(2))


def test_three_duplicated_types_cannot_fake_a_margin():
    # three working h3 sensors: sqrt(3) - sqrt(2) > 0 without the min; the team is unobservable
    delta = margin([[0, 0, 1], [0, 0, 1], [0, 0, 1]], np.ones((3, 3)))
    assert delta == 0.0


def test_transition_can_make_a_single_type_observable():
    rotation = np.array([[0.0, -1.0], [1.0, 0.0]])
    powers = transition_powers(np.array([rotation]), 2)
    gamma = np.array([[1, 0, 0], [1, 0, 0]], dtype=np.int8)
    assert sensing_margin(gamma, gamma, OUTER, powers) == pytest.approx(np.sqrt(2) - 1)


def test_effective_margin_floors():
    assert effective_margin(-0.3, 0.01) == 0.01 and effective_margin(0.5, 0.01) == 0.5


def test_risk_field_integrates_to_c():
    c = np.array([3.0])
    sigma = np.array([[[2.0, 0.4], [0.4, 1.5]]])
    centre = np.array([[1.0, -2.0]])

    def density(y, x):
        return risk_field(np.array([[x, y]]), centre, c, sigma)[0, 0]

    total, _ = integrate.dblquad(density, -19, 21, -22, 18, epsabs=1e-10)
    assert total == pytest.approx(3.0, rel=1e-7)


def test_immunity_is_minus_log_of_the_field_and_its_gradient(rng):
    c = np.array([3.0, 1.0])
    sigma = np.array([[[2.0, 0.3], [0.3, 1.0]], [[4.0, 0.0], [0.0, 4.0]]])
    centres = rng.normal(size=(2, 2))
    points = rng.normal(scale=3, size=(5, 2))
    assert np.allclose(immunity(points, centres, c, sigma),
                       -np.log(risk_field(points, centres, c, sigma)), atol=1e-12)
    assert np.all(immunity(points, centres, c, sigma) >= 0)
    step = 1e-6
    for a in range(2):
        shift = np.zeros(2)
        shift[a] = step
        numeric = (immunity(points + shift, centres, c, sigma)
                   - immunity(points - shift, centres, c, sigma)) / (2 * step)
        assert np.allclose(immunity_gradient(points, centres, sigma)[..., a], numeric,
                           atol=1e-7)


def test_peak_formula():
    assert risk_peak(np.array([3.0]), np.array([2 * np.eye(2)]))[0] == pytest.approx(
        3 / (2 * np.pi * 2))
