"""The initial configuration: no overlaps, clear of the walls, seeded."""

from __future__ import annotations

import numpy as np
import pytest

from vibroseg.errors import ConfigError
from vibroseg.scene.initial import make_initial_state
from vibroseg.scene.model import Scene


@pytest.mark.parametrize("k, side_walls", [(3.0, False), (8.0, False), (6.0, True)])
def test_no_overlap_and_clear_of_walls(k, side_walls):
    s = Scene().with_overrides({"particles.size_ratio": k, "geometry.side_walls": side_walls})
    st = make_initial_state(s)
    assert st.n == 301 and st.kind[0] == 0 and (st.kind[1:] == 1).all()
    r = st.diameter / 2
    dx = st.x[:, None] - st.x[None, :]
    if not side_walls:
        dx -= s.geometry.width * np.round(dx / s.geometry.width)
    dist = np.hypot(dx, st.y[:, None] - st.y[None, :])
    gap = dist - (r[:, None] + r[None, :])
    np.fill_diagonal(gap, np.inf)
    assert gap.min() > 0
    # at least one radius... plus a gap from the floor, the lid and any side walls
    assert (st.y - r > st.floor_y).all() and (st.y + r < s.geometry.height).all()
    if side_walls:
        assert (st.x - r > 0).all() and (st.x + r < s.geometry.width).all()
    # the intruder sits on the floor, below every small disc's centre
    assert st.y[0] - r[0] - st.floor_y < 0.2 * s.particles.d_small


def test_same_seed_same_state_other_seed_other_state():
    s = Scene.preset("tiny")
    a, b = make_initial_state(s), make_initial_state(s)
    c = make_initial_state(s.with_overrides({"numerics.seed": 2}))
    assert np.array_equal(a.x, b.x) and not np.array_equal(a.x, c.x)


def test_too_many_particles_is_refused():
    s = Scene.preset("tiny").with_overrides({"particles.n_small": 5000})
    with pytest.raises(ConfigError, match="particles.n_small = 5000 does not fit"):
        make_initial_state(s)
