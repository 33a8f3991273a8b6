"""Write a planar 5-link point-foot biped as a URDF (the standard layout below).

``urdf_from_model(cfg.model)`` writes it; the reader, ``model_from_urdf`` (re-exported here), lives in
``deadbeat_cli.config.urdf`` because the config loader expands ``model: {urdf: FILE}`` with it.

The standard layout: joint axes along ``y`` (sagittal x-z plane, z up);
base link ``torso`` (origin at the hip; COM at ``z = com``), a fixed, massless ``torso_top`` at
``z = length``; revolute ``left_hip``/``right_hip`` at the torso origin to ``left_thigh``/``right_thigh``
(COM at ``z = -com``); revolute ``left_knee``/``right_knee`` at ``z = -length`` to ``left_calf``/
``right_calf``; fixed, massless ``left_foot``/``right_foot`` at the calf ends. The off-plane inertia
components are written equal to the in-plane one (placeholders; they do not enter planar motion).
"""

from __future__ import annotations

import math
from typing import Any

from ..config import ModelConfig, config_from_dict
from ..config.urdf import model_from_urdf

__all__ = ["model_from_urdf", "urdf_from_model"]


def _num(x: float) -> str:
    return repr(float(x))


def _inertial(mass: float, z: float, J: float) -> str:
    j = _num(J)
    return (f'    <inertial>\n      <origin xyz="0 0 {_num(z)}" rpy="0 0 0"/>\n'
            f'      <mass value="{_num(mass)}"/>\n'
            f'      <inertia ixx="{j}" ixy="0" ixz="0" iyy="{j}" iyz="0" izz="{j}"/>\n    </inertial>\n')


def _joint(name: str, kind: str, parent: str, child: str, z: float) -> str:
    text = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="0 0 {_num(z)}" rpy="0 0 0"/>\n')
    if kind == "revolute":
        text += ('    <axis xyz="0 1 0"/>\n'
                 f'    <limit lower="{_num(-math.pi)}" upper="{_num(math.pi)}" effort="1000" '
                 'velocity="100"/>\n')
    return text + "  </joint>\n"


def urdf_from_model(cfg_model: dict[str, Any] | ModelConfig, *, name: str = "biped") -> str:
    """URDF text of the standard layout (module doc) for a ``model`` config or mapping.

    A mapping is completed and validated like the ``model`` section of a config file.
    """
    m = cfg_model if isinstance(cfg_model, ModelConfig) else config_from_dict({"model": cfg_model}).model
    t, h, c = m.torso, m.thigh, m.calf
    out = ['<?xml version="1.0"?>\n',
           "<!-- A planar 5-link point-foot biped, written by deadbeat_cli.model.urdf.urdf_from_model.\n"
           "     Joint axes along y (sagittal x-z plane, z up); every link origin is at its proximal joint.\n"
           "     Inertias are about the COM; only iyy enters planar motion (ixx, izz are placeholders).\n"
           f"     Gravity is not part of a URDF: this model was written for g = {_num(m.g)} m/s^2. -->\n",
           f'<robot name="{name}">\n',
           f'  <link name="torso">\n{_inertial(t.mass, t.com, t.inertia)}  </link>\n',
           '  <link name="torso_top"/>\n',
           _joint("torso_top_joint", "fixed", "torso", "torso_top", t.length)]
    for side in ("left", "right"):
        out += [f'  <link name="{side}_thigh">\n{_inertial(h.mass, -h.com, h.inertia)}  </link>\n',
                _joint(f"{side}_hip", "revolute", "torso", f"{side}_thigh", 0.0),
                f'  <link name="{side}_calf">\n{_inertial(c.mass, -c.com, c.inertia)}  </link>\n',
                _joint(f"{side}_knee", "revolute", f"{side}_thigh", f"{side}_calf", -h.length),
                f'  <link name="{side}_foot"/>\n',
                _joint(f"{side}_foot_joint", "fixed", f"{side}_calf", f"{side}_foot", -c.length)]
    out.append("</robot>\n")
    return "".join(out)
