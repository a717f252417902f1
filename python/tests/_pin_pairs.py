"""One URDF loaded by diffik and by Pinocchio 4, and q carried from diffik's layout to Pinocchio's: the
helpers the whole-robot tests against Pinocchio share."""

from __future__ import annotations

import numpy as np
import pytest
from _robots import WHOLE, find_data_file

import diffik as dk


def urdf(name: str) -> str:
    path = find_data_file(*WHOLE[name])
    if path is None:
        pytest.skip(f"{'/'.join(WHOLE[name])} is not installed (pip install example-robot-data)")
    return str(path)


def both(pin, name: str, base: str | None, mimic: bool):
    """(diffik Model, Pinocchio Model) of WHOLE[name], fixed (base=None) or free-flying (base="free")."""
    path = urdf(name)
    try:
        pm = (
            pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer(), mimic=mimic)
            if base
            else pin.buildModelFromUrdf(path, mimic=mimic)
        )
    except (RuntimeError, ValueError) as e:
        pytest.skip(f"Pinocchio does not load {name} with mimic={mimic}: {e}")
    return dk.Model.from_urdf(path, floating_base=base, mimic=mimic), pm


def moving(pm) -> list[int]:
    """Pinocchio's joints that have values of their own (not the universe, not mimic joints)."""
    return [i for i in range(1, pm.njoints) if pm.joints[i].shortname() != "JointModelMimic"]


def to_pinocchio(model: dk.Model, pm, q: np.ndarray) -> np.ndarray:
    """diffik's q in Pinocchio's layout: each continuous angle as (cos, sin)."""
    out = []
    for i in moving(pm):
        j = pm.joints[i]
        a = model.idx_q(pm.names[i])
        if j.nq == 2 and j.nv == 1:
            out += [np.cos(q[a]), np.sin(q[a])]
        else:
            out += list(q[a : a + j.nq])
    return np.array(out)
