"""The centre of mass and its Jacobian of whole robots against Pinocchio's centerOfMass and
jacobianCenterOfMass (the same URDF, the links' <inertial> masses and origins), and against a finite
difference through integrate; a model without masses says so."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk

pin = pytest.importorskip("pinocchio")

import _pin_pairs as pairs  # noqa: E402
from _pin_pairs import to_pinocchio  # noqa: E402

TOL = 1e-10
ROBOTS = ("talos", "solo12", "baxter", "allegro", "tiago", "pr2")


@pytest.mark.parametrize("base", [None, "free"])
@pytest.mark.parametrize("name", ROBOTS)
def test_com_and_its_jacobian_equal_pinocchios(name, base):
    model, pm = pairs.both(pin, name, base, False)
    pd = pm.createData()
    assert model.mass == pytest.approx(pin.computeTotalMass(pm), rel=1e-14)
    worst = (0.0, 0.0)
    for q in model.random_configurations(max(CASES // 4, 5), SEED):
        qp = to_pinocchio(model, pm, q)
        c, jac = model.com(q), model.com_jacobian(q)
        assert c.shape == (3,) and jac.shape == (3, model.nv)
        both = model.com_jacobian(q, with_com=True)  # one pass gives the pair
        np.testing.assert_allclose(both[0], c, rtol=0, atol=1e-14)  # the same sum in another order
        np.testing.assert_array_equal(both[1], jac)
        want_j = pin.jacobianCenterOfMass(pm, pd, qp)
        want_c = pin.centerOfMass(pm, pd, qp)
        worst = (max(worst[0], np.abs(c - want_c).max()), max(worst[1], np.abs(jac - want_j).max()))
    assert worst[0] < TOL and worst[1] < TOL, worst


@pytest.mark.parametrize(("name", "base"), [("talos", "free"), ("tiago", None), ("romeo", "free")])
def test_com_jacobian_is_the_derivative_of_com(name, base):
    # Romeo with mimic joints: a mimic joint's mass moves with its master's column
    model = dk.Model.from_urdf(pairs.urdf(name), floating_base=base)
    h = 1e-6
    for q in model.random_configurations(5, SEED):
        jac = model.com_jacobian(q)
        fd = np.empty_like(jac)
        for k in range(model.nv):
            e = np.zeros(model.nv)
            e[k] = h
            fd[:, k] = (model.com(model.integrate(q, e)) - model.com(model.integrate(q, -e))) / (2 * h)
        np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-8)


def test_a_model_without_masses_says_so():
    model = dk.robots.planar3()
    assert model.mass == 0.0
    with pytest.raises(dk.InvalidParameterError, match="no link masses"):
        model.com(np.zeros(model.nq))
    with pytest.raises(dk.InvalidParameterError, match="inertial"):
        model.com_jacobian(np.zeros(model.nq))
