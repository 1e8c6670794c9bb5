"""What `coman replay` draws: the MuJoCo model dressed for the picture, and the robot's pose
at every tick of a daemon log.

The pose: the joint angles are the log's link positions.  The floating base (upper-body x,
z, pitch) is not in the daemon's log, so it is reconstructed from the joint angles with the
support foot flat on the ground (z = 0, sole level):

- the support foot is the left one in LSS, the right one in RSS, and in DS the one that
  carried the robot in the single support before (the left one before the first step:
  balance, hold and step runs stand on it throughout);
- the first support foot's sole is at x = 0, the log's world frame (walk_state_t: the start
  stance's left sole at 0); when the support changes to the other foot, that foot's sole
  stays where the joint angles put it at that tick, so the picture is continuous and the
  distance walked is the sum of the steps the joint angles made.

What this cannot show: a foot that slips, rolls onto its heel or toe, or lifts in DS (the
robot appears to pivot about a flat foot instead), and a fall (after a fall the simulated
robot's sensors stop, so the picture freezes standing)."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from . import data_path, mujoco_model

# Saturated colours for the robot, grey for the world: a picture's robot pixels are the
# coloured ones (tests/python/test_replay.py counts them).
TORSO_RGBA = "0.95 0.55 0.10 1"
LEFT_RGBA = "0.15 0.35 0.90 1"       # the far leg (the camera looks along +y at the robot's right)
RIGHT_RGBA = "0.10 0.70 0.25 1"
FOOT = {"x": (-0.05, 0.09), "half_y": 0.035, "half_z": 0.008}   # the contact plant's sole points
TORSO = {"half_x": 0.06, "half_y": 0.09, "top": 0.301}           # to the URDF's upper_body_top


def render_model(mujoco, size=(480, 360)):
    """models/coman_sagittal_mujoco.xml with a grey chequered floor and sky, a light, a
    torso box, sole boxes, the legs coloured left / right, and an offscreen buffer of
    `size` (width, height)."""
    root = ET.fromstring(data_path("models", "coman_sagittal_mujoco.xml").read_text())
    w, h = size
    vis = ET.SubElement(root, "visual")
    ET.SubElement(vis, "global", offwidth=str(w), offheight=str(h))
    ET.SubElement(vis, "quality", shadowsize="0")
    ET.SubElement(vis, "headlight", ambient="0.45 0.45 0.45", diffuse="0.5 0.5 0.5", specular="0 0 0")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", type="skybox", builtin="gradient", rgb1="0.93 0.93 0.93",
                  rgb2="0.78 0.78 0.78", width="64", height="64")
    ET.SubElement(asset, "texture", name="floor", type="2d", builtin="checker", rgb1="0.85 0.85 0.85",
                  rgb2="0.72 0.72 0.72", width="64", height="64")
    ET.SubElement(asset, "material", name="floor", texture="floor", texrepeat="20 20", specular="0",
                  emission="0.6")
    world = root.find("worldbody")
    ET.SubElement(world, "light", directional="true", pos="0 -2 3", dir="0.3 1 -1.5",
                  diffuse="0.5 0.5 0.5", specular="0 0 0", castshadow="false")
    floor = world.find("geom[@name='floor']")
    floor.set("material", "floor")
    floor.attrib.pop("rgba", None)
    bodies = {b.get("name"): b for b in world.iter("body")}
    # The links: a capsule from each body's origin to each child's (the generated model has
    # no link geoms, docs/sim.md "Step"), placed before the child as the generator once did.
    for b in bodies.values():
        for child in [c for c in b if c.tag == "body"]:
            b.insert(list(b).index(child),
                     ET.Element("geom", type="capsule", fromto=f"0 0 0 {child.get('pos')}", size="0.02"))
    ub = bodies["upper_body"]
    ET.SubElement(ub, "geom", type="box", rgba=TORSO_RGBA, pos=f"0 0 {TORSO['top'] / 2:g}",
                  size=f"{TORSO['half_x']:g} {TORSO['half_y']:g} {TORSO['top'] / 2:g}")
    for g in ub.findall("geom"):
        if g.get("type") == "capsule":
            g.set("rgba", TORSO_RGBA)
    for side, rgba in (("l", LEFT_RGBA), ("r", RIGHT_RGBA)):
        for part in ("thigh", "shank", "foot"):
            for g in bodies[f"{side}_{part}"].findall("geom"):
                g.set("rgba", rgba)
        foot = bodies[f"{side}_foot"]
        sole = foot.find(f"site[@name='{side}_sole']")
        sx, sy, sz = (float(v) for v in sole.get("pos").split())
        heel, toe = FOOT["x"]
        ET.SubElement(foot, "geom", type="box", rgba=rgba,
                      pos=f"{sx + (heel + toe) / 2:g} {sy:g} {sz + FOOT['half_z']:g}",
                      size=f"{(toe - heel) / 2:g} {FOOT['half_y']:g} {FOOT['half_z']:g}")
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))


class Poser:
    """Puts a log's pose into a MuJoCo model from render_model (or the plain generated one)."""

    LEGS = ((0, 1, 2), (3, 4, 5))           # drive indices of the left and right leg

    def __init__(self, mujoco, model):
        self.mujoco, self.model = mujoco, model
        self.joint_qpos = np.array(mujoco_model.joint_order_to_drive(model))
        self.sole = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{s}_sole") for s in "lr"]
        self._data = mujoco.MjData(model)

    def set(self, data, base, q) -> None:
        data.qpos[:3] = base
        data.qpos[self.joint_qpos] = q

    def soles(self, base, q) -> np.ndarray:
        """World (x, z) of the left and right sole frames for this pose."""
        d = self._data
        self.set(d, base, q)
        self.mujoco.mj_kinematics(self.model, d)
        return np.array([d.site_xpos[s][[0, 2]] for s in self.sole])

    def base(self, lg) -> tuple:
        """(N, 3) upper-body x, z, pitch at every tick of a RunLog, and a sentence on where
        it came from."""
        support = support_foot(lg.phase)
        out = np.empty((len(lg.t), 3))
        sole_x = 0.0
        for i in range(len(lg.t)):
            a = support[i]
            if i and a != support[i - 1]:
                # the new support foot's sole stays where the old support put it this tick
                before = self._flat(lg.q[i], support[i - 1], sole_x)
                sole_x = float(self.soles(before, lg.q[i])[a, 0])
            out[i] = self._flat(lg.q[i], a, sole_x)
        return out, "base reconstructed from the joint angles, support foot flat"

    def _flat(self, q, a, sole_x) -> np.ndarray:
        """The base that puts support foot a's sole flat on the ground at x = sole_x."""
        pitch = -float(sum(q[j] for j in self.LEGS[a]))
        s = self.soles((0.0, 0.0, pitch), q)[a]
        return np.array([sole_x - s[0], -s[1], pitch])


def support_foot(phase: np.ndarray) -> np.ndarray:
    """Per tick 0 (left) or 1 (right): LSS left, RSS right, DS the last single support's
    foot (left before the first)."""
    side = np.where(phase == 1, 0, np.where(phase == 2, 1, -1))
    seen = side >= 0
    last = np.maximum.accumulate(np.where(seen, np.arange(len(side)), -1))
    return np.where(last >= 0, side[np.maximum(last, 0)], 0).astype(np.int8)
