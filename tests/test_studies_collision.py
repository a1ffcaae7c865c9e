"""Two-body collisions: the restitution of each pair type against the damping ratio."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibroseg.errors import ConfigError
from vibroseg.scene.initial import box_for
from vibroseg.scene.model import Scene
from vibroseg.studies.collision import PAIR_TYPES, collision, restitution

pytestmark = pytest.mark.engine


@pytest.mark.parametrize("pair", ["small-small", "small-large", "small-wall", "large-wall"])
def test_two_body_restitution_matches_damping_ratio(pair):
    base = Scene()
    scene = base.with_overrides({"numerics.timestep": base.contact_times()[pair] / 400})
    # 0.2 %: 400 steps per contact leave a discretisation error of order 1e-4
    assert restitution(scene, pair) == pytest.approx(scene.restitution, rel=2e-3)


def limited_restitution(zeta: float) -> float:
    """Restitution of a linear spring-dashpot whose contact ends when the force vanishes.

    Schwager & Poeschel (Granular Matter 2007, "Coefficient of restitution and linear
    dashpot model revisited"): with omega_0^2 = k / m_eff, beta = zeta omega_0 and
    omega = sqrt(omega_0^2 - beta^2), the overlap is xi = (v / omega) e^(-beta t) sin(omega t);
    the force m (omega_0^2 xi + 2 beta xi') vanishes first at omega t_e = pi - arctan(2 beta
    omega / (omega^2 - beta^2)) (zeta < 1/sqrt 2), where xi'(t_e) = -v e^(-beta t_e). So
    e = exp(-(beta / omega) (pi - arctan(2 beta omega / (omega^2 - beta^2)))), above the
    exp(-pi beta / omega) of a contact that lasts until the overlap vanishes."""
    b_over_w = zeta / math.sqrt(1 - zeta**2)
    return math.exp(-b_over_w * (math.pi - math.atan(2 * b_over_w / (1 - b_over_w**2))))


def test_limited_restitution_formula_against_the_equation_of_motion():
    # integrate xi'' = -omega0^2 xi - 2 zeta omega0 xi' (omega0 = 1, v = 1) until the
    # force changes sign; RK4 with 1e5 steps per unit time is exact to ~1e-12
    zeta = Scene().contact.damping_ratio
    y, h = np.array([0.0, 1.0]), 1e-5

    def rhs(s):
        return np.array([s[1], -s[0] - 2 * zeta * s[1]])

    while True:
        k1 = rhs(y)
        k2 = rhs(y + h / 2 * k1)
        k3 = rhs(y + h / 2 * k2)
        k4 = rhs(y + h * k3)
        nxt = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if nxt[0] + 2 * zeta * nxt[1] <= 0:  # repulsive force gone
            break
        y = nxt
    # one step of 1e-5 in the end time moves e by ~1e-5
    assert -y[1] == pytest.approx(limited_restitution(zeta), abs=3e-5)
    # the number Schwager & Poeschel tabulate for this damping ratio
    assert limited_restitution(zeta) == pytest.approx(0.6331, abs=5e-5)


def test_limit_damping_removes_the_attractive_end_of_contact():
    """With contact.limit_damping the damping can no longer pull the bodies together at
    the end of a contact, so e exceeds the coeff_restitution target (0.6010) and follows
    the force-ends-the-contact formula instead (docs/tradeoff.md)."""
    base = Scene().with_overrides({"contact.limit_damping": True})
    scene = base.with_overrides({"numerics.timestep": base.contact_time_min / 400})
    e = restitution(scene, "small-small")
    # 0.2 %: 400 steps per contact, the same discretisation bound as without the limit
    # (the contact's end is found to within one step of the force's zero)
    assert e == pytest.approx(limited_restitution(scene.contact.damping_ratio), rel=2e-3)
    assert e > scene.restitution + 0.02


@pytest.mark.parametrize("pair", PAIR_TYPES)
def test_collision_bodies_start_gap_apart(pair):
    scene = Scene.preset("tiny")
    c = collision(scene, pair, gap=1e-4)
    data = c.data_file(box_for(scene))
    assert data.n_types == 3 and data.n == (1 if c.wall else 2) and c.wall == pair.endswith("wall")
    r = data.diameter / 2
    if c.wall:
        assert data.y[0] - r[0] == pytest.approx(1e-4, rel=1e-9)
    else:
        assert data.x[1] - data.x[0] - r.sum() == pytest.approx(1e-4, rel=1e-6)


def test_unknown_pair_is_refused():
    with pytest.raises(ConfigError, match="pair must be one of"):
        collision(Scene.preset("tiny"), "large-large")
