"""The free body integrated on SO(3): unit quaternion, conserved energy and world angular
momentum, and the intermediate-axis (Dzhanibekov) flip for I = diag(0.1, 0.2, 0.3)."""

from __future__ import annotations

import numpy as np
import pytest

import lagrangelab as ll
from lagrangelab.numeric.simulate import simulate

I_B = np.diag([0.1, 0.2, 0.3])


@pytest.fixture(scope="module")
def model():
    return ll.compile(ll.derive(ll.load_system("free_body")))


def rotation(quat):
    w, x, y, z = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def spin(model, axis: int, duration=20.0):
    w0 = np.full(3, 0.01)
    w0[axis] = 5.0
    q0 = [0, 0, 0, 1, 0, 0, 0]
    return simulate(model, q0, [0.3, 0.0, -0.1, *w0], duration=duration, dt=1e-3, max_samples=2001)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_quaternion_unit_energy_and_world_angular_momentum_conserved(model, axis):
    tr = spin(model, axis, duration=10.0)
    assert tr.warning is None
    assert np.allclose(np.linalg.norm(tr.q[:, 3:7], axis=1), 1.0, atol=1e-12)
    E = tr.energy
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-8
    L_world = np.array(
        [rotation(qq[3:7]) @ I_B @ w for qq, w in zip(tr.q, tr.qd[:, 3:], strict=True)]
    )
    assert np.max(np.abs(L_world - L_world[0])) < 1e-6 * np.linalg.norm(L_world[0])
    # linear momentum: the COM moves on a straight line at constant world velocity
    v_world = np.array([rotation(qq[3:7]) @ v for qq, v in zip(tr.q, tr.qd[:, :3], strict=True)])
    assert np.allclose(v_world, v_world[0], atol=1e-8)


@pytest.mark.slow
def test_dzhanibekov_intermediate_axis_flips_the_others_do_not(model):
    flips = {}
    for axis in range(3):
        tr = spin(model, axis)
        w = tr.qd[:, 3 + axis]
        flips[axis] = bool(np.any(np.sign(w) != np.sign(w[0])))
    assert flips == {0: False, 1: True, 2: False}
