"""The articulated MuJoCo hand (hand.xml): its poses, and offscreen renders with a mask.

`HandModel.render` poses the hand, points a camera at it from a given azimuth and elevation,
and returns the image, the hand's mask (palm, fingers, thumb), the arm's mask (forearm or
sleeve) and where some landmarks fall in the image. The renderer (`render.py`) renders each
(appearance, pose, view) once and does everything else in 2D.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

__all__ = ["POSES", "KEY_AXES", "HandModel", "HandView", "pose_angles", "blend_poses"]

_MODEL = Path(__file__).with_name("hand.xml")

_FINGERS = ("index", "middle", "ring", "little")


def _fingers(mcp, pip, dip, abd=(0, 0, 0, 0)):
    out = {}
    for name, m, p, d, a in zip(_FINGERS, mcp, pip, dip, abd):
        out[f"{name}_mcp"], out[f"{name}_pip"], out[f"{name}_dip"], out[f"{name}_abd"] = m, p, d, a
    return out


_FIST = _fingers((88, 90, 92, 94), (100, 102, 100, 98), (55, 55, 55, 55), (-2, 0, 2, 4))
_THUMB_TUCKED = {"thumb_cmc_abd": -5, "thumb_cmc_flex": 45, "thumb_mcp": 50, "thumb_ip": 35}
_THUMB_OUT = {"thumb_cmc_abd": 55, "thumb_cmc_flex": -25, "thumb_mcp": 0, "thumb_ip": -5}

POSES: dict[str, dict[str, float]] = {
    # index straight up, the other fingers curled, the thumb folded over them
    "positive": {**_FIST, **_fingers((2, 90, 92, 94), (4, 102, 100, 98), (3, 55, 55, 55),
                                     (0, 0, 2, 4)), **_THUMB_TUCKED, "wrist_flex": 5},
    # the same hand shape; the renderer turns it so the index points down
    "negative": {**_FIST, **_fingers((2, 90, 92, 94), (4, 102, 100, 98), (3, 55, 55, 55),
                                     (0, 0, 2, 4)), **_THUMB_TUCKED, "wrist_flex": 75},
    # a fist with the thumb stretched out along the knuckles' line
    "reward": {**_FIST, **_THUMB_OUT, "wrist_flex": 0},
    "punishment": {**_FIST, **_THUMB_OUT, "wrist_flex": 0},
    # open palm, fingers up and a little spread, thumb out to the side
    "neutral": {**_fingers((3, 2, 2, 4), (4, 4, 5, 6), (3, 3, 3, 4), (8, 1, -6, -14)),
                "thumb_cmc_abd": 30, "thumb_cmc_flex": -5, "thumb_mcp": 5, "thumb_ip": 5,
                "wrist_flex": -10},
    # between gestures: fingers half curled, no gesture meant
    "relaxed": {**_fingers((35, 40, 45, 50), (40, 45, 50, 50), (20, 25, 25, 25), (4, 0, -3, -8)),
                "thumb_cmc_abd": 15, "thumb_cmc_flex": 20, "thumb_mcp": 15, "thumb_ip": 10,
                "wrist_flex": 10},
}
"""Joint angles in degrees for each gesture and the in-between ``relaxed`` pose."""

KEY_AXES: dict[str, tuple[str, str, float]] = {
    # pose: (from landmark, to landmark, direction it should point in the image, degrees,
    # 90 = up), used to turn each view so the gesture reads the right way up
    "positive": ("index_base", "index_tip", 90.0),
    "negative": ("index_base", "index_tip", -90.0),
    "reward": ("thumb_base", "thumb_tip", 90.0),
    "punishment": ("thumb_base", "thumb_tip", -90.0),
    "neutral": ("palm_centre", "middle_tip", 90.0),
    "relaxed": ("palm_centre", "middle_tip", 90.0),
}


def pose_angles(name: str) -> dict[str, float]:
    """The joint angles (degrees) of a named pose."""
    if name not in POSES:
        raise ValueError(f"Unknown pose {name!r}; expected one of {', '.join(POSES)}.")
    return dict(POSES[name])


def blend_poses(a: dict[str, float], b: dict[str, float], w: float) -> dict[str, float]:
    """Joint-wise ``(1 - w) * a + w * b``."""
    keys = set(a) | set(b)
    return {k: (1 - w) * a.get(k, 0.0) + w * b.get(k, 0.0) for k in keys}


@dataclass
class HandView:
    """One offscreen render: RGB image, masks and landmark pixels.

    Attributes
    ----------
    rgb : (H, W, 3) uint8
    hand : (H, W) bool
        Palm, fingers and thumb.
    arm : (H, W) bool
        Forearm or sleeve.
    landmarks : dict name -> (x, y) float pixels
    """

    rgb: np.ndarray
    hand: np.ndarray
    arm: np.ndarray
    landmarks: dict[str, tuple[float, float]]


class HandModel:
    """The hand of hand.xml with an offscreen renderer.

    Parameters
    ----------
    size : int
        Width and height of the square render, pixels.
    distance : float
        Camera distance from the palm, metres.
    fovy : float
        Vertical field of view, degrees.
    """

    _LANDMARKS = {"index_base": ("body", "index1"), "index_tip": ("site", "index_tip"),
                  "thumb_base": ("body", "thumb2"), "thumb_tip": ("site", "thumb_tip"),
                  "palm_centre": ("site", "palm_centre"), "middle_tip": ("site", "middle_tip"),
                  "elbow": ("site", "elbow")}

    def __init__(self, size: int = 224, distance: float = 0.45, fovy: float = 32.0):
        import mujoco

        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(_MODEL))
        self.model.vis.global_.fovy = fovy
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, size)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, size)
        self.data = mujoco.MjData(self.model)
        self.size = size
        self.distance = distance
        self._renderer = mujoco.Renderer(self.model, size, size)
        m = self.model
        self._qadr = {m.joint(j).name: m.jnt_qposadr[j] for j in range(m.njnt)}
        groups = {"hand": [], "arm": [], "sleeve": [], "watch": [], "nail": [], "palmskin": [],
                  "skin": []}
        for g in range(m.ngeom):
            name = m.geom(g).name
            grp = int(m.geom_group[g])
            if grp == 3:
                groups["watch"].append(g)
            elif grp == 2:
                groups["sleeve"].append(g)
            elif grp == 1:
                groups["arm"].append(g)
            else:
                groups["hand"].append(g)
                if name.endswith("nail"):
                    groups["nail"].append(g)
                elif name in ("palm_pad", "thenar", "hypothenar"):
                    groups["palmskin"].append(g)
                else:
                    groups["skin"].append(g)
        self._groups = {k: np.array(v, int) for k, v in groups.items()}
        self._hand_ids = np.zeros(m.ngeom + 1, bool)
        self._hand_ids[self._groups["hand"]] = True
        self._sleeve = {n: m.geom(n).id for n in ("sleeve", "cuff")}
        self._sleeve_rest = {n: (m.geom_pos[i].copy(), m.geom_size[i].copy())
                             for n, i in self._sleeve.items()}
        self._rest_size = m.geom_size.copy()
        self._key_light = m.light("key").id
        self._fill_light = m.light("fill").id

    def close(self) -> None:
        self._renderer.close()

    def set_appearance(self, skin: tuple[float, float, float], palm: tuple[float, float, float],
                       nail: tuple[float, float, float], sleeve: tuple[float, float, float] | None,
                       sleeve_start: float = 0.08, thickness: float = 1.0,
                       watch: tuple[float, float, float] | None = None) -> None:
        """Colours (RGB in 0..1) of skin, palm, nails, sleeve (None: bare forearm) and watch
        (None: no watch), and how stout the fingers and palm are (radii times
        ``thickness``)."""
        self._show_watch = watch is not None
        if watch is not None:
            self.model.geom_rgba[self._groups["watch"], :3] = watch
        m = self.model
        hand = self._groups["hand"]
        m.geom_size[hand, 0] = self._rest_size[hand, 0] * thickness
        caps = hand[m.geom_type[hand] != self._mj.mjtGeom.mjGEOM_CAPSULE]
        m.geom_size[caps] = self._rest_size[caps] * thickness  # boxes and ellipsoids whole
        m.geom_rgba[self._groups["skin"], :3] = skin
        m.geom_rgba[self._groups["arm"], :3] = skin
        m.geom_rgba[self._groups["palmskin"], :3] = palm
        m.geom_rgba[self._groups["nail"], :3] = nail
        self._show_sleeve = sleeve is not None
        if sleeve is not None:
            m.geom_rgba[self._groups["sleeve"], :3] = sleeve
            # slide the sleeve's near end (and cuff) to sleeve_start metres from the wrist
            pos, size = self._sleeve_rest["sleeve"]
            far = pos[2] - size[1]
            half = (far + sleeve_start) / -2.0 if far < -sleeve_start else size[1]
            i = self._sleeve["sleeve"]
            m.geom_pos[i, 2] = -sleeve_start - half
            m.geom_size[i, 1] = half
            j = self._sleeve["cuff"]
            m.geom_pos[j, 2] = -sleeve_start - self._sleeve_rest["cuff"][1][1]

    def set_lights(self, key_dir_cam: np.ndarray, key: float, fill: float, ambient: float,
                   tint: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> None:
        """Lighting relative to the camera: key light direction (camera frame), strengths."""
        self._key_dir_cam = np.asarray(key_dir_cam, float)
        m = self.model
        m.light_diffuse[self._key_light] = np.asarray(tint) * key
        m.light_diffuse[self._fill_light] = np.asarray(tint) * fill
        m.vis.headlight.ambient[:] = ambient
        m.vis.headlight.diffuse[:] = 0.3

    def _setup(self, angles: dict[str, float], azimuth: float, elevation: float):
        mj = self._mj
        d, m = self.data, self.model
        d.qpos[:] = 0.0
        for name, deg in angles.items():
            d.qpos[self._qadr[name]] = np.deg2rad(deg)
        mj.mj_kinematics(m, d)
        cam = mj.MjvCamera()
        cam.type = mj.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = d.site("palm_centre").xpos + np.array([0.0, 0.0, 0.025])
        cam.distance = self.distance
        cam.azimuth = azimuth
        cam.elevation = elevation
        opt = mj.MjvOption()
        opt.geomgroup[:] = 0
        opt.geomgroup[0] = 1
        opt.geomgroup[1] = 1  # the bare forearm (between wrist and sleeve, if any)
        opt.geomgroup[2] = 1 if getattr(self, "_show_sleeve", False) else 0
        opt.geomgroup[3] = 1 if getattr(self, "_show_watch", False) else 0
        opt.sitegroup[:] = 0  # landmarks are for projection, not to be drawn
        self._renderer.update_scene(d, camera=cam, scene_option=opt)
        glcam = self._renderer.scene.camera[0]
        fwd = np.array(glcam.forward, float)
        up = np.array(glcam.up, float)
        return cam, opt, glcam, fwd, up, np.cross(fwd, up)

    def landmarks(self, angles: dict[str, float], azimuth: float,
                  elevation: float) -> dict[str, tuple[float, float]]:
        """Where the landmarks fall in the render (pixels), without rendering."""
        *_, glcam, fwd, up, right = self._setup(angles, azimuth, elevation)
        return self._project(glcam, fwd, up, right)

    def _project(self, glcam, fwd, up, right):
        d = self.data
        landmarks = {}
        pos = np.array(glcam.pos, float)
        near = glcam.frustum_near
        half = glcam.frustum_top  # square viewport; MuJoCo fills frustum_width only to draw
        for name, (kind, ref) in self._LANDMARKS.items():
            p = (d.site(ref).xpos if kind == "site" else d.body(ref).xpos) - pos
            xc, yc, zc = p @ right, p @ up, p @ fwd
            x_img = (near * xc / zc - glcam.frustum_center + half) / (2 * half) * self.size
            y_img = (half - near * yc / zc) / (2 * half) * self.size
            landmarks[name] = (float(x_img), float(y_img))
        return landmarks

    def render(self, angles: dict[str, float], azimuth: float, elevation: float) -> HandView:
        """Pose the hand (degrees), render it from (azimuth, elevation) degrees.

        Azimuth 90, elevation 0 looks at the palm from the front (fingers up); negative
        elevations look from above.
        """
        mj = self._mj
        d, m = self.data, self.model
        cam, opt, glcam, fwd, up, right = self._setup(angles, azimuth, elevation)
        key = getattr(self, "_key_dir_cam", np.array([0.3, -0.6, 0.75]))
        # camera frame (right, up, -forward) -> world, so the light turns with the camera
        m.light_dir[self._key_light] = -(key[0] * right + key[1] * up + key[2] * fwd)
        m.light_dir[self._fill_light] = fwd + 0.3 * right
        mj.mj_camlight(m, d)
        r = self._renderer
        r.update_scene(d, camera=cam, scene_option=opt)
        rgb = r.render().copy()
        r.enable_segmentation_rendering()
        seg = r.render()[:, :, 0].copy()
        r.disable_segmentation_rendering()
        ids = np.where(seg >= 0, seg, m.ngeom)
        hand = self._hand_ids[ids]
        arm = (seg >= 0) & ~hand
        return HandView(rgb, hand, arm, self._project(glcam, fwd, up, right))
