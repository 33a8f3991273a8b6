"""Read a planar 5-link point-foot biped from a URDF (via pinocchio) into ``model`` config values.

``model_from_urdf(path)`` returns ``{"g": 9.81, "torso": {...}, "thigh": {...}, "calf": {...}}``
(each link ``{"mass", "com", "inertia", "length"}``), ready for ``config_from_dict({"model": d})``.
It is the config layer's reader of the ``model: {urdf: FILE}`` form (``load_config`` calls it);
``deadbeat_cli.model.urdf.urdf_from_model`` writes the standard layout; any layout that obeys the
rules is read.

What is accepted (the rules):

* Joints: exactly 4 revolute or continuous joints, all about parallel axes (anti-parallel is fine):
  two *hips* whose parent body is the same one (the *torso*) and one *knee* below each hip (its parent
  body is that *thigh*; its child is the *calf*). Fixed joints are merged away (a fixed child link's
  mass joins its parent link). Above the torso there may be a root chain of non-revolute joints
  (``floating``, ``planar``, ``prismatic`` or fixed) from some base link; those joints and the bodies
  above the torso are ignored. Any other joint is refused.
* Everything is measured in the plane normal to the joint axis: offsets along the axis (such as the
  lateral hip offset of a real robot) and the joints' zero angles do not matter.
* Thigh length = distance hip -> knee. Calf length = distance knee -> foot, where the foot is the
  frame of a fixed child link of the calf (or a fixed joint) whose name contains ``foot``; without
  such a name, the calf's only fixed child (all of its fixed child frames must coincide). A calf with
  no fixed child is refused: a point foot must be marked.
* Torso length = distance hip -> a fixed frame on the torso whose name contains ``top`` (e.g.
  ``torso_top``). Without one the torso axis is taken through its COM and the length is set to
  2 x the COM distance (the torso length enters only the drawing, not the dynamics).
* COM (``com``) = distance from the proximal joint (hip for torso and thighs, knee for calves) along
  the link axis; the COM must lie on that axis within ``POS_TOL`` and within the link.
  ``inertia`` = the component about the joint axis of the rotational inertia at the COM.
* Both hips at one point; left and right legs equal (mass, com, inertia, length) within ``LEG_RTOL``
  relative. ``g`` is not part of a URDF: 9.81 is returned (override ``model.g`` if needed).

The standard layout written by ``deadbeat_cli.model.urdf.urdf_from_model`` is documented there.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import ConfigError

AXIS_TOL = 1e-6
#: positions (COM off the link axis, coincident hips/foot frames), in m
POS_TOL = 1e-6
#: left and right legs must agree to this relative tolerance
LEG_RTOL = 1e-6
#: gravity returned with every URDF (a URDF has none)
G_DEFAULT = 9.81

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
             "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
             "JointModelRevoluteUnboundedUnaligned"}
_ROOT_NAME = "__deadbeat_urdf_root__"
_LINK_KEYS = ("mass", "com", "inertia", "length")


def _fail(path: str | Path, what: str, allowed: str) -> ConfigError:
    text = f"model.urdf: {path}: {what}; {allowed}"
    return ConfigError(" ".join(text.split()))  # always one line


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[list[str]]:
    """Swallow what the C++ URDF parser prints on fd 2; the lines are handed back in the list."""
    lines: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # no usable fd 2: let the parser print
        yield lines
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        try:
            os.dup2(tmp.fileno(), 2)
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(tmp.read().decode("utf-8", "replace").splitlines())


def _parse(path: Path) -> Any:
    """The pinocchio model of ``path`` with a free-flyer root (so the root link's inertia is kept)."""
    if not path.exists():
        raise _fail(path, "file not found", "allowed: a path to a URDF file")
    if not path.is_file():
        raise _fail(path, "not a file", "allowed: a path to a URDF file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise _fail(path, f"not valid XML ({exc})",
                    "allowed: a URDF file (XML with a <robot> root)") from None
    except OSError as exc:
        raise _fail(path, f"cannot be read ({exc.strerror or exc})",
                    "allowed: a readable URDF file") from None
    if root.tag != "robot":
        raise _fail(path, f"the XML root element is <{root.tag}>, not <robot>", "allowed: a URDF file")
    try:
        import pinocchio as pin
    except ImportError:
        raise ConfigError("model.urdf: reading a URDF needs pinocchio; "
                          "install it with pip install -e '.[urdf]'") from None
    with _quiet_stderr() as msgs:
        try:
            return pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer(), _ROOT_NAME)
        except (ValueError, RuntimeError) as exc:
            err = exc
    detail = next((m.strip().removeprefix("Error:").strip() for m in msgs if m.strip()), str(err))
    raise _fail(path, f"not a valid URDF ({detail})", "allowed: a URDF that pinocchio can read") from None


def _norm(v: Any) -> float:
    return math.sqrt(float(v @ v))


def _planar(v: Any, axis: Any) -> Any:
    """``v`` projected on the plane normal to the unit ``axis``."""
    return v - (v @ axis) * axis


def _link_name(model: Any, joint: int, pin: Any) -> str:
    """The URDF link that moves with ``joint`` (its own body frame)."""
    for f in model.frames:
        if (f.parentJoint == joint and f.type == pin.FrameType.BODY
                and model.frames[f.parentFrame].type == pin.FrameType.JOINT):
            return f.name
    return model.names[joint]


def _attached_frames(model: Any, joint: int, pin: Any) -> list[tuple[str, Any]]:
    """Fixed frames on the body of ``joint`` other than the link's own frame: (name, position)."""
    out = []
    for f in model.frames:
        if f.parentJoint != joint or f.type not in (pin.FrameType.FIXED_JOINT, pin.FrameType.BODY):
            continue
        if f.type == pin.FrameType.BODY and model.frames[f.parentFrame].type == pin.FrameType.JOINT:
            continue  # the moving link's own frame, at the joint
        out.append((f.name, f.placement.translation.copy()))
    return out


def _one_point(path: Path, frames: list[tuple[str, Any]], axis: Any, what: str, allowed: str) -> Any:
    """The common in-plane position of ``frames``; refused if they do not coincide."""
    p0 = _planar(frames[0][1], axis)
    for name, p in frames[1:]:
        if _norm(_planar(p, axis) - p0) > POS_TOL:
            raise _fail(path, f"{what}: frames '{frames[0][0]}' and '{name}' are at different points",
                        allowed)
    return p0


def _segment(path: Path, link: str, start: Any, end: Any, lever: Any, axis: Any,
             joint_names: str) -> tuple[float, float]:
    """(length, com) of the link from ``start`` to ``end`` with COM ``lever`` (in-plane)."""
    d = end - start
    length = _norm(d)
    if length <= POS_TOL:
        raise _fail(path, f"the {link} has zero length ({joint_names} coincide in the plane)",
                    "allowed: a link of positive length")
    u = d / length
    c = lever - start
    com = float(c @ u)
    off = _norm(c - com * u)
    if off > POS_TOL + POS_TOL * length:
        raise _fail(path, f"the {link} COM is {off:.3g} m off the line {joint_names}",
                    f"allowed: the COM on the link axis (within {POS_TOL:g} m)")
    if -POS_TOL <= com < 0.0:
        com = 0.0
    if length < com <= length + POS_TOL:
        com = length
    if not 0.0 <= com <= length:
        raise _fail(path, f"the {link} COM lies {com:.6g} m along an axis of length {length:.6g} m",
                    "allowed: the COM within the link (0 <= com <= length)")
    return length, com


def _link(path: Path, link: str, mass: float, com: float, inertia: float, length: float) -> dict[str, float]:
    if not (math.isfinite(mass) and mass > 0):
        raise _fail(path, f"the {link} has mass {mass:g} kg", "allowed: a positive mass")
    if not (math.isfinite(inertia) and inertia > 0):
        raise _fail(path, f"the {link} has inertia {inertia:g} kg m^2 about the joint axis",
                    "allowed: a positive inertia")
    return {"mass": float(mass), "com": float(com), "inertia": float(inertia), "length": float(length)}


def _chains(model: Any, revolute: list[int], children: dict[int, list[int]], pin: Any) -> str:
    def walk(j: int) -> str:
        kids = children.get(j, [])
        name = model.names[j]
        if not kids:
            return name
        if len(kids) == 1:
            return f"{name} -> {walk(kids[0])}"
        return f"{name} -> ({', '.join(walk(k) for k in kids)})"

    rset = set(revolute)
    roots = [j for j in revolute if model.parents[j] not in rset]
    return "; ".join(f"{walk(r)} on '{_link_name(model, model.parents[r], pin)}'" for r in roots)


def model_from_urdf(path: str | Path) -> dict[str, Any]:
    """Masses, COM offsets, inertias and lengths of the biped in the URDF ``path`` (see the module doc).

    Raise a one-line :class:`ConfigError` ``model.urdf: <file>: <what is wrong>; <what is allowed>``
    for a file that is missing, not XML, not a URDF, or not a planar 5-link biped with equal legs.
    """
    import numpy as np

    p = Path(path)
    model = _parse(p)
    import pinocchio as pin

    names = model.names
    revolute = [j for j in range(1, model.njoints) if model.joints[j].shortname() in _REVOLUTE]
    if len(revolute) != 4:
        found = ", ".join(f"'{names[j]}'" for j in revolute) or "none"
        raise _fail(p, f"found {len(revolute)} revolute/continuous joints ({found})",
                    "allowed: exactly 4 (2 hips on the torso, 2 knees)")

    # joint axes: parallel in the neutral configuration, hence in every configuration
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    local_axis = {}
    for j in revolute:
        s = np.asarray(data.joints[j].S, dtype=float).reshape(-1)
        a = s[3:6] / _norm(s[3:6])
        local_axis[j] = a
    world = {j: data.oMi[j].rotation @ local_axis[j] for j in revolute}
    ref = revolute[0]
    for j in revolute[1:]:
        s = _norm(np.cross(world[ref], world[j]))
        if s > AXIS_TOL:
            ang = math.degrees(math.asin(min(1.0, s)))
            raise _fail(p, f"joint '{names[j]}' is not parallel to joint '{names[ref]}' "
                        f"({ang:.3g} deg apart)", "allowed: all 4 revolute joints about parallel axes "
                        "(a planar biped)")

    # structure: two hips on one torso body, one knee below each
    rset = set(revolute)
    children: dict[int, list[int]] = {}
    for j in revolute:
        if model.parents[j] in rset:
            children.setdefault(model.parents[j], []).append(j)
    hips = [j for j in revolute if model.parents[j] not in rset]
    legs_ok = (len(hips) == 2 and model.parents[hips[0]] == model.parents[hips[1]]
               and all(len(children.get(h, [])) == 1 for h in hips))
    if not legs_ok:
        raise _fail(p, f"the revolute joints are not two hip -> knee legs on one torso (found "
                    f"{_chains(model, revolute, children, pin)})",
                    "allowed: two hip joints on the torso body, each followed by one knee joint")
    knees = [children[h][0] for h in hips]
    torso = model.parents[hips[0]]
    above = set()
    j = torso
    while j > 0:
        above.add(j)
        j = model.parents[j]
    for j in range(1, model.njoints):
        if j not in rset and j not in above:
            raise _fail(p, f"joint '{names[j]}' ({model.joints[j].shortname().removeprefix('JointModel')}) "
                        f"hangs below the torso", "allowed: only fixed joints besides the 2 hips and "
                        "2 knees (and floating/planar/prismatic joints above the torso)")

    # torso: in the torso body frame, axis from the first hip's placement
    axis_t = model.jointPlacements[hips[0]].rotation @ local_axis[hips[0]]
    hip_pts = [_planar(model.jointPlacements[h].translation, axis_t) for h in hips]
    gap = _norm(hip_pts[0] - hip_pts[1])
    if gap > POS_TOL:
        raise _fail(p, f"the hip joints '{names[hips[0]]}' and '{names[hips[1]]}' are {gap:.3g} m apart "
                    "in the plane", "allowed: both hips at one point (offsets along the joint axis "
                    "are ignored)")
    hip = hip_pts[0]
    ti = model.inertias[torso]
    t_lever = _planar(ti.lever, axis_t)
    tops = [(n, x) for n, x in _attached_frames(model, torso, pin) if "top" in n.lower()]
    if tops:
        top = _one_point(p, tops, axis_t, "ambiguous torso top",
                         "allowed: one fixed frame named like 'torso_top' on the torso")
        t_len, t_com = _segment(p, "torso", hip, top, t_lever, axis_t, f"hip -> '{tops[0][0]}'")
    else:
        t_com = _norm(t_lever - hip)
        if t_com <= POS_TOL:
            raise _fail(p, "the torso COM is at the hip and there is no torso top frame",
                        "allowed: a fixed frame named like 'torso_top' on the torso, or a torso COM "
                        "away from the hip")
        t_len = 2.0 * t_com
    t_J = float(axis_t @ ti.inertia @ axis_t)
    torso_d = _link(p, "torso", ti.mass, t_com, t_J, t_len)

    legs = []
    for h, k in zip(hips, knees, strict=True):
        thigh_name, calf_name = _link_name(model, h, pin), _link_name(model, k, pin)
        hi = model.inertias[h]
        a_h = local_axis[h]
        knee_pt = _planar(model.jointPlacements[k].translation, a_h)
        what = f"thigh '{thigh_name}'"
        l1, c1 = _segment(p, what, np.zeros(3), knee_pt, _planar(hi.lever, a_h), a_h,
                          f"'{names[h]}' -> '{names[k]}'")
        thigh = _link(p, what, hi.mass, c1, float(a_h @ hi.inertia @ a_h), l1)

        ki = model.inertias[k]
        a_k = local_axis[k]
        attached = _attached_frames(model, k, pin)
        feet = [(n, x) for n, x in attached if "foot" in n.lower()] or attached
        if not feet:
            raise _fail(p, f"the calf '{calf_name}' has no foot frame",
                        "allowed: a fixed child link (e.g. 'left_foot') at the calf's far end")
        foot = _one_point(p, feet, a_k, f"ambiguous foot of the calf '{calf_name}'",
                          "allowed: one fixed child link named like 'foot' at the calf's far end")
        what = f"calf '{calf_name}'"
        l2, c2 = _segment(p, what, np.zeros(3), foot, _planar(ki.lever, a_k), a_k,
                          f"'{names[k]}' -> '{feet[0][0]}'")
        calf = _link(p, what, ki.mass, c2, float(a_k @ ki.inertia @ a_k), l2)
        legs.append((thigh, calf))

    (th_a, ca_a), (th_b, ca_b) = legs
    for part, a, b in (("thigh", th_a, th_b), ("calf", ca_a, ca_b)):
        for key in _LINK_KEYS:
            x, y = a[key], b[key]
            if abs(x - y) > LEG_RTOL * max(abs(x), abs(y)) + 1e-12:
                raise _fail(p, f"the legs differ: {part} {key} {x:.9g} (leg of '{names[hips[0]]}') vs "
                            f"{y:.9g} (leg of '{names[hips[1]]}')",
                            f"allowed: identical left and right legs (within {LEG_RTOL:g} relative)")
    mean = [{key: (a[key] + b[key]) / 2.0 for key in _LINK_KEYS} for a, b in ((th_a, th_b), (ca_a, ca_b))]
    return {"g": G_DEFAULT, "torso": torso_d, "thigh": mean[0], "calf": mean[1]}


