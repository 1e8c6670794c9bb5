"""`coman replay`: a short walk's log rendered offscreen, the frames read back from the GIF
and the MP4 (a few low-resolution frames).  The robot is in the picture (enough robot
pixels, its bounding box inside the frame, its centre of mass where the camera puts the
log's CoM) and it moves (the frames differ where the robot is; with the camera fixed the
robot's pixel column follows the distance the log walked; with the camera following it
stays in the middle).  Robot pixels are the saturated ones: the floor and the sky are grey
(replay_pose.py)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from coman import logs
from coman.daemon_proc import daemon_binary

W, H, FPS = 160, 120, 2
WALK = 3            # operator_command_t.MODE_WALK


def cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=600, env=env)


@pytest.fixture(scope="module")
def walk_log(tmp_path_factory):
    """The short walk on the reduced plant under controller A (a few seconds)."""
    d = tmp_path_factory.mktemp("replay")
    traj = d / "short.csv"
    r = cli("trajectory", "--preset", "short", "--output", traj)
    assert r.returncode == 0, r.stderr
    log = d / "walk.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "reduced", "--mode", "walk",
                    "--trajectory", traj, "--controller", "A", "--log", log], check=True, capture_output=True)
    return log


def robot_mask(img: np.ndarray) -> np.ndarray:
    rgb = img.astype(float)
    mx, mn = rgb.max(axis=2), rgb.min(axis=2)
    return (mx > 40) & ((mx - mn) / np.maximum(mx, 1) > 0.35)


def gif_frames(path):
    with Image.open(path) as im:
        return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]


def mp4_frames(path):
    raw = subprocess.run(["ffmpeg", "-loglevel", "error", "-i", str(path), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    return list(np.frombuffer(raw, np.uint8).reshape(-1, H, W, 3))


def project(x, z, lookat_x, cam):
    """Pixel (column, row) of world point (x, 0, z) for the free camera of coman replay:
    looking along +y from `distance`, pitched down by -elevation, fovy 45 deg (MuJoCo's
    default)."""
    el = np.radians(cam["elevation"])
    fwd = np.array([0.0, np.cos(el), np.sin(el)])          # azimuth 90: along +y
    right = np.array([1.0, 0.0, 0.0])
    up = np.cross(right, fwd)
    target = np.array([lookat_x, 0.0, cam["lookat_z"]])
    eye = target - cam["distance"] * fwd
    p = np.array([x, 0.0, z]) - eye
    f = (H / 2) / np.tan(np.radians(45.0) / 2)
    depth = p @ fwd
    return W / 2 + f * (p @ right) / depth, H / 2 - f * (p @ up) / depth


def test_a_walk_is_in_the_picture_and_moves(walk_log, tmp_path):
    gif = tmp_path / "walk.gif"
    r = cli("replay", walk_log, "--out", gif, "--fps", FPS, "--size", f"{W}x{H}", "--no-follow")
    assert r.returncode == 0, r.stderr
    frames = gif_frames(gif)
    lg = logs.read(walk_log)
    duration = lg.t[-1] - lg.t[0]
    assert len(frames) == int(duration * FPS) + 1
    assert frames[0].shape == (H, W, 3)
    masks = [robot_mask(f) for f in frames]
    # The camera of --no-follow: fixed on the middle of the upper body's path over the clip
    # (replay_pose's reconstruction; no rendering in this process).
    import mujoco
    from coman import data_path, replay, replay_pose
    model = mujoco.MjModel.from_xml_path(str(data_path("models", "coman_sagittal_mujoco.xml")))
    base, _ = replay_pose.Poser(mujoco, model).base(lg)
    ticks = replay.frame_ticks(lg.t, FPS, 0.0, None)
    lookat = 0.5 * (base[ticks, 0].min() + base[ticks, 0].max())
    cam = replay.CAMERA
    cols = []
    for k, m in enumerate(masks):
        rows_c = np.nonzero(m.any(axis=1))[0]
        cols_c = np.nonzero(m.any(axis=0))[0]
        assert m.sum() > 0.02 * W * H, f"frame {k}: {m.sum()} robot pixels"
        assert rows_c[0] > 0 and rows_c[-1] < H - 1 and cols_c[0] > 0 and cols_c[-1] < W - 1, \
            f"frame {k}: robot touches the border"
        col = np.nonzero(m)[1].mean()
        cols.append(col)
        i = ticks[k]
        if lg.mode[i] != WALK:
            continue        # the log's world frame (com_x) is the walk's only in walk mode
        u, v = project(lg.com_x[i], lg.com_z[i], lookat, cam)
        row = np.nonzero(m)[0].mean()
        assert abs(col - u) < 0.06 * W and abs(row - v) < 0.12 * H, (k, col, u, row, v)
    # It moves: the robot's pixels change from frame to frame while it steps (between the
    # first and the last phase switch)...
    switches = np.nonzero(np.diff(lg.phase) != 0)[0] + 1
    stepping = [k for k in range(1, len(frames)) if switches[0] <= ticks[k - 1] and ticks[k] <= switches[-1]]
    changed = [int(np.logical_xor(masks[k], masks[k - 1]).sum()) for k in stepping]
    assert len(stepping) >= 4 and min(changed) > 50, changed
    walking = [k for k in range(len(frames)) if lg.mode[ticks[k]] == WALK]
    # ...and its column follows the CoM's walked distance (pixels per metre at the robot's depth).
    px_per_m = project(1.0, cam["lookat_z"], 0.0, cam)[0] - project(0.0, cam["lookat_z"], 0.0, cam)[0]
    a, b = walking[0], walking[-1]
    walked = lg.com_x[ticks[b]] - lg.com_x[ticks[a]]
    # The pose the picture shows walked this far (upper body, reconstructed with the support
    # foot flat; the log's CoM is in the plan's frame of support soles: 0.208 against 0.199 m
    # here), and the robot's pixel centroid moved with it (within 15 %: the centroid also
    # shifts with how far apart the legs are at the two frames, 0.233 m here).
    posed = base[ticks[b], 0] - base[ticks[a], 0]
    moved = (cols[b] - cols[a]) / px_per_m
    print(f"walked {walked:.3f} m (log CoM), {posed:.3f} m (pose shown), robot moved {moved:.3f} m in "
          f"the picture ({px_per_m:.1f} px/m)")
    assert walked > 0.15 and posed == pytest.approx(walked, rel=0.15)
    assert moved == pytest.approx(posed, rel=0.15)


def test_mp4_with_the_camera_following(walk_log, tmp_path):
    mp4 = tmp_path / "walk.mp4"
    r = cli("replay", walk_log, "--out", mp4, "--fps", FPS, "--size", f"{W}x{H}", "--start", "1", "--end", "4")
    assert r.returncode == 0, r.stderr
    frames = mp4_frames(mp4)
    assert len(frames) == 3 * FPS + 1
    for k, f in enumerate(frames):
        m = robot_mask(f)
        assert m.sum() > 0.02 * W * H, k
        assert abs(np.nonzero(m)[1].mean() - W / 2) < 0.1 * W, k    # followed: in the middle


def test_bad_time_range_and_missing_ffmpeg_are_refused(walk_log, tmp_path):
    r = cli("replay", walk_log, "--out", tmp_path / "a.gif", "--start", "99")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--start 99: the log lasts" in r.stderr
    r = cli("replay", walk_log, "--out", tmp_path / "a.gif", "--start", "2", "--end", "1")
    assert r.returncode == 2 and "--end 1: expected a time after --start 2" in r.stderr
    # No ffmpeg on PATH: an MP4 is refused before any rendering, a GIF still works.
    bare = tmp_path / "bin"
    bare.mkdir()
    env = dict(os.environ, PATH=str(bare))
    r = cli("replay", walk_log, "--out", tmp_path / "a.mp4", env=env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "ffmpeg" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "a.mp4").exists()
    assert shutil.which("ffmpeg") is not None      # scripts/setup installs it


def test_the_report_shows_each_walk_as_an_animation(walk_log, tmp_path):
    from coman import report, report_animations
    runs = [{"experiment": "walk", "log": str(walk_log), "plant": "reduced", "controller": c, "trial": 0,
             "metrics": {"fall": None}} for c in "AB"]
    md = report_animations.section(tmp_path, runs)
    gifs = sorted((tmp_path / "animations").glob("*.gif"))
    assert [g.name for g in gifs] == ["walk.gif"]       # one per log (both runs share this one)
    frames = gif_frames(gifs[0])
    assert len(frames) > 10 and frames[0].shape == (report_animations.SIZE[1], report_animations.SIZE[0], 3)
    assert all(robot_mask(f).sum() > 0.02 * f.shape[0] * f.shape[1] for f in frames)
    text = "\n".join(md)
    assert text.count("](animations/walk.gif)") == 2 and "controller B" in text
    assert "<img src='animations/walk.gif'" in report._html(text)
