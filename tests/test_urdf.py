"""The committed URDFs are generated from the model files, load in pybullet, and look like a servo arm."""

import xml.etree.ElementTree as ET

import numpy as np
import pybullet
import pytest

from arpa.model import available_arms, load_arm
from arpa.urdf import MATERIALS, urdf_path, urdf_text


@pytest.mark.parametrize("name", available_arms())
def test_committed_urdf_is_up_to_date(name):
    path = urdf_path(name)
    assert path.exists(), f"{path} is missing: run `python -m arpa urdf`"
    assert path.read_text() == urdf_text(load_arm(name)), f"{path} is stale: run `python -m arpa urdf`"


@pytest.mark.parametrize("name", ["arpa2018", "report2018"])
def test_urdf_limits_masses_and_colours(name):
    arm = load_arm(name)
    root = ET.fromstring(urdf_path(name).read_text())
    joints = [j for j in root.iter("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in joints] == list(arm.joint_names)
    for j, (lo, hi) in zip(joints, arm.joint_limits):
        limit = j.find("limit")
        assert float(limit.get("lower")) == pytest.approx(lo) and float(limit.get("upper")) == pytest.approx(hi)
    masses = [float(m.get("value")) for m in root.iter("mass")]
    assert all(m < 0.4 for m in masses), "placeholder-like masses (2018 used 1 kg per link)"
    assert 0.3 < sum(masses) < 1.0
    for rgba in MATERIALS.values():
        r, g, b, _ = rgba
        assert not (r > 0.4 and r > 2 * max(g, b)), "arm colours must not look red to the camera"


def test_pybullet_loads_it_with_the_masses_we_wrote():
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(urdf_path("arpa2018")), useFixedBase=True, physicsClientId=client)
        assert pybullet.getNumJoints(body, physicsClientId=client) == 6
        masses = [pybullet.getDynamicsInfo(body, i, physicsClientId=client)[0] for i in range(6)]
        assert all(0 < m < 0.2 for m in masses)
        assert np.isclose(pybullet.getJointInfo(body, 1, physicsClientId=client)[9], np.pi / 4)
    finally:
        pybullet.disconnect(client)
