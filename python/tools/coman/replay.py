"""Renders a coman_daemon log as an animation (GIF or MP4), offscreen with MuJoCo.

Any log, whatever plant (or robot) produced it: the joint angles of every frame come from
the log's link positions (COMAN_STATE).  The floating base (upper-body x, z, pitch) is the
plant's truth where the log carries it; the daemon's log does not today, so it is
reconstructed from the joint angles with the support foot flat on the ground
(replay_pose.py; docs/sim.md, "Watching a run").  Rendering is MuJoCo's, on the model
generated from the URDF (models/coman_sagittal_mujoco.xml) with visual geometry added,
through OSMesa (software OpenGL: no GPU, no display); GIF through Pillow, MP4 through
ffmpeg.

    coman replay out/run-X/logs/walk_A_contact_00.lcmlog --out walk.gif
    coman replay LOG --out walk.mp4 --fps 30 --size 640x480 --start 1 --end 6 --no-follow
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import logs, replay_pose
from .cli_types import existing_file, nonnegative_float, output_file, positive_int
from .errors import InputError

HELP = "render a daemon log as an animation (GIF or MP4), offscreen with MuJoCo"
FORMATS = (".gif", ".mp4")
MAX_FPS = 60
MAX_SIDE = 1920                  # px: MuJoCo's offscreen buffer is allocated at this size or less
# OSMesa: a software renderer, the same pixels on any machine with or without a GPU or a
# display (EGL would pick a GPU where there is one); docs/sim.md says why.
GL_BACKEND = "osmesa"


# ------------------------------------------------------------------ command line

def out_file(s: str) -> str:
    """--out: a .gif or .mp4 file in a folder that exists."""
    output_file(s)
    if Path(s).suffix.lower() not in FORMATS:
        raise argparse.ArgumentTypeError(f"{s}: expected a file name ending in .gif or .mp4")
    return s


def frame_size(s: str) -> tuple:
    """--size WxH in pixels, each side 16 to MAX_SIDE."""
    try:
        w, h = (int(v) for v in s.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels (e.g. 480x360), got {s!r}") from None
    if not (16 <= w <= MAX_SIDE and 16 <= h <= MAX_SIDE):
        raise argparse.ArgumentTypeError(f"expected each side within 16..{MAX_SIDE} px, got {s!r}")
    return w, h


def fps_value(s: str) -> int:
    n = positive_int(s)
    if n > MAX_FPS:
        raise argparse.ArgumentTypeError(f"expected frames per second within 1..{MAX_FPS}, got {s!r}")
    return n


def add_arguments(p):
    p.add_argument("log", type=existing_file, help="a coman_daemon LCM log (.lcmlog, .gz or .xz)")
    p.add_argument("--out", type=out_file, required=True,
                   help="the animation to write: NAME.gif (Pillow) or NAME.mp4 (ffmpeg, H.264)")
    p.add_argument("--fps", type=fps_value, default=25, help="frames per second of log time (default 25)")
    p.add_argument("--size", type=frame_size, default=(480, 360), metavar="WxH",
                   help="frame size in pixels (default 480x360)")
    p.add_argument("--start", type=nonnegative_float, default=0.0,
                   help="first frame, s after the log's first tick (default 0)")
    p.add_argument("--end", type=nonnegative_float, default=None,
                   help="last frame, s after the log's first tick (default: the log's end)")
    p.add_argument("--follow", action=argparse.BooleanOptionalAction, default=True,
                   help="the camera follows the robot along x (default); --no-follow keeps it "
                        "fixed on the middle of the clip")


def run(args) -> int:
    out = Path(args.out)
    if out.suffix.lower() == ".mp4":
        need_ffmpeg()
    w, h = args.size
    if out.suffix.lower() == ".mp4" and (w % 2 or h % 2):
        raise InputError(f"--size {w}x{h}: MP4 (H.264, yuv420p) needs an even width and height")
    lg = logs.read(args.log)
    clip = render_log(lg, size=args.size, fps=args.fps, start=args.start, end=args.end,
                      follow=args.follow)
    write(clip, out)
    print(f"replay: {out}: {len(clip.frames)} frames {w}x{h} at {args.fps} fps, "
          f"{clip.t[0]:.2f}-{clip.t[-1]:.2f} s of {args.log} ({clip.base_source})")
    return 0


def need_ffmpeg() -> str:
    exe = shutil.which("ffmpeg")
    if exe is None:
        raise InputError("--out *.mp4: MP4 needs ffmpeg, which is not on PATH (scripts/setup "
                         "installs Debian's ffmpeg); write a .gif instead")
    return exe


# ------------------------------------------------------------------ rendering

@dataclass
class Clip:
    frames: list            # (H, W, 3) uint8 images
    t: np.ndarray           # s after the log's first tick, per frame
    tick: np.ndarray        # index into the log per frame
    base: np.ndarray        # (n, 3) upper-body x, z, pitch per frame
    lookat_x: np.ndarray    # camera target x per frame, m
    camera: dict            # the camera's fixed parameters (distance, azimuth, elevation, lookat z)
    fps: int
    base_source: str


CAMERA = {"distance": 1.5, "azimuth": 90.0, "elevation": -10.0, "lookat_z": 0.4}
FOVY = 45.0                  # deg, MuJoCo's default free-camera field of view (vertical)
FIXED_CAMERA_SPAN = 0.6      # follow=None: a fixed camera while the path spans less of the view


def visible_width(w: int, h: int) -> float:
    """Metres of the robot's plane (y = 0) across the picture at the camera's distance."""
    return 2 * CAMERA["distance"] * np.tan(np.radians(FOVY) / 2) * w / h


def mujoco_offscreen():
    """The mujoco module with the OSMesa context, whoever imported it first.  MuJoCo picks its
    OpenGL backend when it is imported (MUJOCO_GL) and PyOpenGL its platform
    (PYOPENGL_PLATFORM), so both are set before the import."""
    if "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = GL_BACKEND
        os.environ["PYOPENGL_PLATFORM"] = GL_BACKEND
    import mujoco
    from mujoco.rendering.classic import gl_context
    ctx = getattr(gl_context, "GLContext", None)
    if ctx is None or ctx.__module__ != f"mujoco.{GL_BACKEND}":
        raise RuntimeError(f"mujoco was imported with MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r} "
                           f"before coman.replay; offscreen rendering needs MUJOCO_GL={GL_BACKEND} "
                           "set before the first import of mujoco")
    return mujoco


def frame_ticks(t: np.ndarray, fps: int, start: float, end: float | None) -> np.ndarray:
    """The log tick shown in each frame: frames every 1/fps s of log time from start to end
    (s after the first tick), each showing the last tick at or before its time."""
    rel = t - t[0]
    dur = float(rel[-1])
    end = dur if end is None else end
    if start > dur:
        raise InputError(f"--start {start:g}: the log lasts {dur:.3f} s")
    if end <= start:
        raise InputError(f"--end {end:g}: expected a time after --start {start:g}")
    end = min(end, dur)
    times = start + np.arange(int(np.floor((end - start) * fps + 1e-9)) + 1) / fps
    return np.clip(np.searchsorted(rel, times + 1e-9, side="right") - 1, 0, len(rel) - 1)


def follow_x(x: np.ndarray, t: np.ndarray, window: float = 0.6) -> np.ndarray:
    """The camera's x: the upper body's x averaged over a window (s), so that the picture
    does not rock with the upper body from step to step."""
    if len(x) < 2:
        return x.copy()
    out = np.empty_like(x)
    for i in range(len(x)):
        sel = np.abs(t - t[i]) <= window / 2
        out[i] = x[sel].mean()
    return out


def render_log(lg: logs.RunLog, size=(480, 360), fps: int = 25, start: float = 0.0,
               end: float | None = None, follow: bool = True) -> Clip:
    """The frames of a log (see the module's docstring); nothing written.  follow: True, False
    or None (follow only when the robot's path would not fit in a fixed picture)."""
    mujoco = mujoco_offscreen()
    ticks = frame_ticks(lg.t, fps, start, end)
    model = replay_pose.render_model(mujoco, size)
    pose = replay_pose.Poser(mujoco, model)
    base_all, source = pose.base(lg)
    base = base_all[ticks]
    t_rel = lg.t[ticks] - lg.t[0]
    frame_t = start + np.arange(len(ticks)) / fps
    w, h = size
    span = float(base[:, 0].max() - base[:, 0].min())
    if follow is None:      # auto: a fixed camera while the whole path fits in the picture
        follow = span > FIXED_CAMERA_SPAN * visible_width(w, h)
    lookat = follow_x(base[:, 0], frame_t) if follow else \
        np.full(len(ticks), 0.5 * (base[:, 0].min() + base[:, 0].max()))
    data = mujoco.MjData(model)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = CAMERA["distance"], CAMERA["azimuth"], CAMERA["elevation"]
    opt = mujoco.MjvOption()
    opt.sitegroup[:] = 0                      # the sole and FT frames are not part of the picture
    frames = []
    renderer = mujoco.Renderer(model, h, w)
    try:
        scn = renderer.scene
        for k, i in enumerate(ticks):
            pose.set(data, base[k], lg.q[i])
            mujoco.mj_kinematics(model, data)
            cam.lookat[:] = (lookat[k], 0.0, CAMERA["lookat_z"])
            renderer.update_scene(data, camera=cam, scene_option=opt)
            scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            frames.append(caption(renderer.render(), lg, i, t_rel[k]))
    finally:
        renderer.close()
    return Clip(frames=frames, t=t_rel, tick=ticks, base=base, lookat_x=lookat, camera=dict(CAMERA),
                fps=fps, base_source=source)


PHASES = {0: "DS", 1: "LSS", 2: "RSS"}
MODES = {0: "idle", 1: "hold", 2: "balance", 3: "walk", 4: "safe", 5: "estop", 6: "damp"}


def caption(img: np.ndarray, lg: logs.RunLog, i: int, t: float) -> np.ndarray:
    """Time, mode and phase written in the top-left corner (dark grey: not robot colours)."""
    from PIL import Image, ImageDraw
    im = Image.fromarray(img)
    ImageDraw.Draw(im).text((6, 4), f"t {t:5.2f} s  {MODES.get(int(lg.mode[i]), '?')}  "
                            f"{PHASES.get(int(lg.phase[i]), '?')}", fill=(40, 40, 40))
    return np.asarray(im)


# ------------------------------------------------------------------ writing

def write(clip: Clip, out: Path) -> None:
    out = Path(out)
    if out.suffix.lower() == ".gif":
        write_gif(clip.frames, clip.fps, out)
    else:
        write_mp4(clip.frames, clip.fps, out)


def write_gif(frames: list, fps: int, out: Path) -> None:
    from PIL import Image
    ims = [Image.fromarray(f).quantize(colors=64, method=Image.Quantize.MEDIANCUT) for f in frames]
    ims[0].save(out, save_all=True, append_images=ims[1:], duration=max(20, round(1000 / fps)),
                loop=0, disposal=1)


def write_mp4(frames: list, fps: int, out: Path) -> None:
    h, w = frames[0].shape[:2]
    cmd = [need_ffmpeg(), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{w}x{h}", "-r", str(fps), "-i", "-", "-an", "-c:v", "libx264",
           "-pix_fmt", "yuv420p", "-movflags", "+faststart", str(out)]
    p = subprocess.run(cmd, input=b"".join(np.ascontiguousarray(f).tobytes() for f in frames),
                       capture_output=True)
    if p.returncode != 0:
        raise RuntimeError(f"ffmpeg failed writing {out}: {p.stderr.decode(errors='replace').strip()}")
