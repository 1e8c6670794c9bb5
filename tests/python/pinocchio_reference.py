"""Independent reference: Pinocchio models built straight from the URDF text.

The URDF is read with xml.etree (not with our C++ loader) and re-rooted at the support foot
with Pinocchio's own joint and inertia types, so nothing of our planar code is shared.
Conventions: the Pinocchio joint variable is the robot's physical joint angle; a joint
traversed against its URDF parent->child order turns about -y.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin


def _vec(text, default="0 0 0"):
    return np.array([float(x) for x in (text or default).split()])


def parse_urdf(path):
    root = ET.parse(path).getroot()
    links = {}
    for l in root.findall("link"):
        inertial = l.find("inertial")
        if inertial is None:
            links[l.get("name")] = None
            continue
        m = float(inertial.find("mass").get("value"))
        com = _vec(inertial.find("origin").get("xyz"))
        i = inertial.find("inertia").attrib
        I = np.array([[float(i["ixx"]), float(i["ixy"]), float(i["ixz"])],
                      [float(i["ixy"]), float(i["iyy"]), float(i["iyz"])],
                      [float(i["ixz"]), float(i["iyz"]), float(i["izz"])]])
        links[l.get("name")] = (m, com, I)
    joints = []
    for j in root.findall("joint"):
        o = j.find("origin")
        joints.append({
            "name": j.get("name"), "type": j.get("type"),
            "parent": j.find("parent").get("link"), "child": j.find("child").get("link"),
            "xyz": _vec(o.get("xyz") if o is not None else None),
            "axis": _vec(j.find("axis").get("xyz")) if j.find("axis") is not None else None,
        })
    return links, joints


def build(path, root_link, anchor_frame, active_joints, mass_scale=None):
    """Pinocchio model rooted at `root_link` (fixed), the frame `anchor_frame` at the world
    origin, moving through `active_joints` in that order.  Returns (model, frames) where
    frames maps link name -> (joint id, position of the link frame in that joint frame)."""
    links, joints = parse_urdf(path)
    mass_scale = mass_scale or {}
    model = pin.Model()
    placed = {}  # link -> (joint id, offset of link frame in joint frame)

    def attach(link, jid, offset):
        placed[link] = (jid, offset)
        if links.get(link) is not None:
            m, com, I = links[link]
            k = mass_scale.get(link, 1.0)
            model.appendBodyToJoint(jid, pin.Inertia(k * m, offset + com, k * I), pin.SE3.Identity())
        # rigidly attached (fixed-joint) links
        for j in joints:
            if j["type"] != "fixed":
                continue
            if j["parent"] == link and j["child"] not in placed:
                attach(j["child"], jid, offset + j["xyz"])
            elif j["child"] == link and j["parent"] not in placed:
                attach(j["parent"], jid, offset - j["xyz"])

    # Base: find the anchor's offset from the root through fixed joints, then place the root
    # so the anchor is at the world origin.
    tmp = {}

    def offsets(link, off):
        tmp[link] = off
        for j in joints:
            if j["type"] != "fixed":
                continue
            if j["parent"] == link and j["child"] not in tmp:
                offsets(j["child"], off + j["xyz"])
            elif j["child"] == link and j["parent"] not in tmp:
                offsets(j["parent"], off - j["xyz"])
    offsets(root_link, np.zeros(3))
    attach(root_link, 0, -tmp[anchor_frame])

    by_name = {j["name"]: j for j in joints}
    for name in active_joints:
        j = by_name[name]
        if j["parent"] in placed and j["child"] not in placed:
            pj, t = placed[j["parent"]]
            jm = pin.JointModelRevoluteUnaligned(np.array([0.0, 1.0, 0.0]))
            jid = model.addJoint(pj, jm, pin.SE3(np.eye(3), t + j["xyz"]), name)
            attach(j["child"], jid, np.zeros(3))
        elif j["child"] in placed and j["parent"] not in placed:
            pj, t = placed[j["child"]]
            jm = pin.JointModelRevoluteUnaligned(np.array([0.0, -1.0, 0.0]))
            jid = model.addJoint(pj, jm, pin.SE3(np.eye(3), t), name)
            attach(j["parent"], jid, -j["xyz"])
        else:
            raise ValueError(f"joint {name} does not extend the tree")
    return model, placed


def phase_models(path):
    """The three phase models of the paper's Table 1, built independently."""
    left = ["l_ankle_pitch", "l_knee_pitch", "l_hip_pitch"]
    right = ["r_ankle_pitch", "r_knee_pitch", "r_hip_pitch"]
    lss = build(path, "l_foot", "l_sole", left + right[::-1])
    rss = build(path, "r_foot", "r_sole", right + left[::-1])
    ds = build(path, "l_foot", "l_sole", left,
               mass_scale={"l_foot": 2.0, "l_shank": 2.0, "l_thigh": 2.0})
    return {"DS": ds, "LSS": lss, "RSS": rss}


def point_world(model, data, placed, link, local=np.zeros(3)):
    jid, off = placed[link]
    return data.oMi[jid].act(off + local)
