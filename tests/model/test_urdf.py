"""URDF reader: round trips through our writer, a hand-written foreign layout, and the refusals."""

from __future__ import annotations

import dataclasses
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from deadbeat_cli.config import ModelConfig, config_from_dict
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.model.urdf import model_from_urdf, urdf_from_model

pytest.importorskip("pinocchio")

ROBOTS = Path(__file__).resolve().parents[2] / "configs" / "robots"

PAPER = {"g": 9.81,
         "torso": {"mass": 50.0, "com": 0.5, "inertia": 10.0, "length": 1.0},
         "thigh": {"mass": 7.0, "com": 0.25, "inertia": 5.0, "length": 0.5},
         "calf": {"mass": 5.0, "com": 0.25, "inertia": 2.0, "length": 0.5}}
RABBIT = {"g": 9.81,
          "torso": {"mass": 12.0, "com": 0.24, "inertia": 1.33, "length": 0.625},
          "thigh": {"mass": 6.8, "com": 0.11, "inertia": 0.47, "length": 0.4},
          "calf": {"mass": 3.2, "com": 0.24, "inertia": 0.20, "length": 0.4}}


def _close(got: dict, want: dict, tol: float) -> None:
    assert set(got) == {"g", "torso", "thigh", "calf"}
    assert got["g"] == pytest.approx(want["g"], abs=tol)
    for link in ("torso", "thigh", "calf"):
        assert set(got[link]) == {"mass", "com", "inertia", "length"}
        for key, value in want[link].items():
            assert got[link][key] == pytest.approx(value, rel=0, abs=tol), f"{link}.{key}"


def _write(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("params", [PAPER, RABBIT], ids=["paper", "rabbit"])
def test_round_trip(tmp_path: Path, params: dict) -> None:
    got = model_from_urdf(_write(tmp_path, urdf_from_model(params)))
    _close(got, params, 1e-12)
    cfg = config_from_dict({"model": got}).model
    assert cfg == config_from_dict({"model": params}).model


def test_writer_accepts_a_model_config(tmp_path: Path) -> None:
    text = urdf_from_model(ModelConfig())
    assert text == urdf_from_model(dataclasses.asdict(ModelConfig()))
    _close(model_from_urdf(_write(tmp_path, text)), PAPER, 1e-12)


def test_rabbit_file() -> None:
    _close(model_from_urdf(ROBOTS / "rabbit.urdf"), RABBIT, 1e-12)
    assert (ROBOTS / "rabbit.urdf").read_text() == urdf_from_model(RABBIT, name="rabbit")
    assert (ROBOTS / "rabbit.yaml").read_text().strip() == "model: {urdf: rabbit.urdf}"


# Written by hand (not by urdf_from_model): rooted at a massive "base" with a floating joint to the
# "pelvis" (the torso), axes along z (anti-parallel on leg b), rotated link frames, lateral hip offsets
# along the axis, COM offsets along the axis, a continuous knee, a massive fixed "battery" merged into
# the torso, a "head_top" marker, leg a's foot named "foot_a" next to a decoy fixed frame, leg b's foot
# only the calf's single fixed child "sole_b". It is RABBIT: pelvis 10 kg with COM 0.2 above the hip,
# battery 2 kg at 0.44 -> torso 12 kg, COM 0.24, J = 1.224 + 10 0.04^2 + 0.01 + 2 0.2^2 = 1.33.
HAND = """<?xml version="1.0"?>
<robot name="hand_written">
  <link name="base">
    <inertial><mass value="3"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <joint name="base_to_pelvis" type="floating">
    <parent link="base"/><child link="pelvis"/><origin xyz="1 2 3" rpy="0.3 0.2 0.1"/>
  </joint>
  <link name="pelvis">
    <inertial>
      <origin xyz="0 0.1 0.01" rpy="0 0 0.4"/>
      <mass value="10"/>
      <inertia ixx="1.0" ixy="0.1" ixz="0" iyy="0.5" iyz="0" izz="1.224"/>
    </inertial>
  </link>
  <joint name="battery_mount" type="fixed">
    <parent link="pelvis"/><child link="battery"/><origin xyz="0 0.34 0" rpy="0 0 0"/>
  </joint>
  <link name="battery">
    <inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="neck" type="fixed">
    <parent link="pelvis"/><child link="head_top"/><origin xyz="0 0.525 0.02"/>
  </joint>
  <link name="head_top"/>
  <joint name="imu_mount" type="fixed">
    <parent link="pelvis"/><child link="imu"/><origin xyz="0.05 0 0"/>
  </joint>
  <link name="imu"/>

  <joint name="hip_a" type="revolute">
    <parent link="pelvis"/><child link="femur_a"/>
    <origin xyz="0 -0.1 0.08" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="10"/>
  </joint>
  <link name="femur_a">
    <inertial>
      <origin xyz="-0.11 0 0.02" rpy="0 0 0.3"/><mass value="6.8"/>
      <inertia ixx="0.3" ixy="0.05" ixz="0" iyy="0.4" iyz="0" izz="0.47"/>
    </inertial>
  </link>
  <joint name="knee_a" type="continuous">
    <parent link="femur_a"/><child link="tibia_a"/><origin xyz="-0.4 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="tibia_a">
    <inertial>
      <origin xyz="-0.24 0 0" rpy="0 0 -0.7"/><mass value="3.2"/>
      <inertia ixx="0.15" ixy="-0.02" ixz="0" iyy="0.1" iyz="0" izz="0.2"/>
    </inertial>
  </link>
  <joint name="shin_guard_mount" type="fixed">
    <parent link="tibia_a"/><child link="shin_guard"/><origin xyz="-0.2 0.03 0"/>
  </joint>
  <link name="shin_guard"/>
  <joint name="ankle_a" type="fixed">
    <parent link="tibia_a"/><child link="foot_a"/><origin xyz="-0.4 0 0.01"/>
  </joint>
  <link name="foot_a"/>

  <joint name="hip_b" type="revolute">
    <parent link="pelvis"/><child link="femur_b"/>
    <origin xyz="0 -0.1 -0.08" rpy="3.141592653589793 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="10"/>
  </joint>
  <link name="femur_b">
    <inertial>
      <origin xyz="0 0.11 0"/><mass value="6.8"/>
      <inertia ixx="0.4" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.47"/>
    </inertial>
  </link>
  <joint name="knee_b" type="revolute">
    <parent link="femur_b"/><child link="tibia_b"/><origin xyz="0 0.4 0"/>
    <axis xyz="0 0 -1"/><limit lower="-2" upper="2" effort="50" velocity="10"/>
  </joint>
  <link name="tibia_b">
    <inertial>
      <origin xyz="0 0.24 0"/><mass value="3.2"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.15" iyz="0" izz="0.2"/>
    </inertial>
  </link>
  <joint name="ankle_b" type="fixed">
    <parent link="tibia_b"/><child link="sole_b"/><origin xyz="0 0.4 0" rpy="0 0 0.5"/>
  </joint>
  <link name="sole_b"/>
</robot>
"""


def test_hand_written_layout(tmp_path: Path) -> None:
    _close(model_from_urdf(_write(tmp_path, HAND)), RABBIT, 1e-9)


def test_torso_length_without_a_top_frame(tmp_path: Path) -> None:
    root = ET.fromstring(urdf_from_model(RABBIT))
    for tag, name in (("joint", "torso_top_joint"), ("link", "torso_top")):
        root.remove(root.find(f"{tag}[@name='{name}']"))
    got = model_from_urdf(_write(tmp_path, ET.tostring(root, encoding="unicode")))
    want = {**RABBIT, "torso": {**RABBIT["torso"], "length": 2 * 0.24}}
    _close(got, want, 1e-12)


# ----------------------------------------------------------------------------------------------
# refusals: one line, "model.urdf: <file>: <what>; <allowed>"

def _edited(edit) -> str:
    root = ET.fromstring(urdf_from_model(PAPER))
    edit(root)
    return ET.tostring(root, encoding="unicode")


def _joint(root: ET.Element, name: str) -> ET.Element:
    return root.find(f"joint[@name='{name}']")


def _three(root: ET.Element) -> None:
    _joint(root, "right_knee").set("type", "fixed")


def _five(root: ET.Element) -> None:  # an ankle: the foot joint becomes revolute
    j = _joint(root, "left_foot_joint")
    j.set("type", "revolute")
    ET.SubElement(j, "axis", xyz="0 1 0")
    ET.SubElement(j, "limit", lower="-1", upper="1", effort="1", velocity="1")


def _skew_knee(root: ET.Element) -> None:
    _joint(root, "left_knee").find("axis").set("xyz", "1 0 0")


def _heavy_calf(root: ET.Element) -> None:
    root.find("link[@name='right_calf']/inertial/mass").set("value", "5.5")


def _long_thigh(root: ET.Element) -> None:
    _joint(root, "left_knee").find("origin").set("xyz", "0 0 -0.51")


def _both_knees_on_one_thigh(root: ET.Element) -> None:
    _joint(root, "right_knee").find("parent").set("link", "left_thigh")


def _com_off_axis(root: ET.Element) -> None:
    root.find("link[@name='left_thigh']/inertial/origin").set("xyz", "0.05 0 -0.25")


def _no_foot(root: ET.Element) -> None:
    for tag, name in (("joint", "left_foot_joint"), ("link", "left_foot")):
        root.remove(root.find(f"{tag}[@name='{name}']"))


def _two_soles(root: ET.Element) -> None:  # no "foot" in the names, two fixed children apart
    j = _joint(root, "left_foot_joint")
    j.set("name", "left_sole_mount")
    j.find("child").set("link", "left_sole")
    root.find("link[@name='left_foot']").set("name", "left_sole")
    j = ET.SubElement(root, "joint", name="left_guard_mount", type="fixed")
    ET.SubElement(j, "parent", link="left_calf")
    ET.SubElement(j, "child", link="left_guard")
    ET.SubElement(j, "origin", xyz="0 0 -0.2")
    ET.SubElement(root, "link", name="left_guard")


def _com_beyond_knee(root: ET.Element) -> None:
    root.find("link[@name='left_thigh']/inertial/origin").set("xyz", "0 0 -0.6")


def _hips_apart(root: ET.Element) -> None:
    _joint(root, "right_hip").find("origin").set("xyz", "0.1 0 0")


def _slider_in_leg(root: ET.Element) -> None:
    j = _joint(root, "left_foot_joint")
    j.set("type", "prismatic")
    ET.SubElement(j, "axis", xyz="0 0 1")
    ET.SubElement(j, "limit", lower="-1", upper="1", effort="1", velocity="1")


REFUSALS = [
    (_three, "found 3 revolute"),
    (_five, "found 5 revolute"),
    (_skew_knee, "not parallel"),
    (_heavy_calf, "legs differ: calf mass"),
    (_long_thigh, "legs differ: thigh length"),
    (_both_knees_on_one_thigh, "not two hip -> knee legs"),
    (_com_off_axis, "COM is 0.05 m off"),
    (_no_foot, "no foot frame"),
    (_two_soles, "ambiguous foot"),
    (_com_beyond_knee, "COM lies 0.6 m along"),
    (_hips_apart, "hip joints"),
    (_slider_in_leg, "hangs below the torso"),
]


def _refused(path: Path, expect: str) -> str:
    with pytest.raises(ConfigError) as info:
        model_from_urdf(path)
    msg = str(info.value)
    assert msg.startswith(f"model.urdf: {path}: ") and "\n" not in msg, msg
    assert expect in msg, msg
    assert "; " in msg, msg
    return msg


@pytest.mark.parametrize(("edit", "expect"), REFUSALS, ids=[e.__name__.strip("_") for e, _ in REFUSALS])
def test_refused(tmp_path: Path, edit, expect: str) -> None:
    _refused(_write(tmp_path, _edited(edit)), expect)


def test_revolute_count_message(tmp_path: Path) -> None:
    msg = _refused(_write(tmp_path, _edited(_three)), "found 3")
    assert "exactly 4 (2 hips on the torso, 2 knees)" in msg


def test_missing_file(tmp_path: Path) -> None:
    _refused(tmp_path / "nope.urdf", "file not found")


@pytest.mark.parametrize("text", ["this is not XML {", "<robot><link name='a'>", ""],
                         ids=["text", "unclosed", "empty"])
def test_not_xml(tmp_path: Path, text: str) -> None:
    _refused(_write(tmp_path, text), "not valid XML")


def test_not_a_robot(tmp_path: Path) -> None:
    _refused(_write(tmp_path, "<foo/>"), "not <robot>")


def test_not_a_valid_urdf(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    bad = ('<robot name="x"><joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
           '</joint></robot>')
    _refused(_write(tmp_path, bad), "not a valid URDF")
    assert capfd.readouterr().err == ""  # the C++ parser's chatter is swallowed


def test_pinocchio_missing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _write(tmp_path, urdf_from_model(PAPER))
    monkeypatch.setitem(sys.modules, "pinocchio", None)
    with pytest.raises(ConfigError) as info:
        model_from_urdf(path)
    assert str(info.value) == ("model.urdf: reading a URDF needs pinocchio; "
                               "install it with pip install -e '.[urdf]'")
