"""The report's walks as animations: one small GIF per walk run, rendered from the run's log
by `coman replay` (replay.py), in <folder>/animations/.  The runs render in parallel
processes (MuJoCo's offscreen context is per process)."""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
from pathlib import Path

# Small enough for a report of 60 walks (scripts/run --full): 240x180 px, 10 frames per
# second of walk, the camera fixed while the walk fits in the picture (the robot crosses it;
# a still background also makes the GIF about three times smaller than a following camera).
SIZE = (240, 180)
FPS = 10


def gif_name(log: str) -> str:
    name = Path(log).name
    for ext in (".gz", ".xz", ".lcmlog"):
        name = name[:-len(ext)] if name.endswith(ext) else name
    return name + ".gif"


def render_one(log: str, out: str) -> str:
    from . import logs, replay
    clip = replay.render_log(logs.read(log), size=SIZE, fps=FPS, follow=None)
    replay.write_gif(clip.frames, clip.fps, Path(out))
    return out


def section(folder: Path, walks: list, jobs: int | None = None) -> list:
    """The report's Markdown lines: a heading and one GIF per walk run (an image link, which
    report.html shows as the animation)."""
    if not walks:
        return []
    anim = Path(folder) / "animations"
    anim.mkdir(exist_ok=True)
    todo = [(r, anim / gif_name(r["log"])) for r in walks]
    render = {str(gif): str(r["log"]) for r, gif in todo}      # each log once
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(render)))
    # spawn: a fresh interpreter per worker, whatever OpenGL backend this process has
    with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as ex:
        list(ex.map(render_one, list(render.values()), list(render)))
    md = ["## The walks, animated", "",
          f"Each walk run rendered from its log by `coman replay` (MuJoCo, offscreen; {FPS} frames "
          "per second of walk; the camera stays put while the walk fits in the picture, else it "
          "follows the robot). The joint angles are the log's; "
          "the upper body's pose is reconstructed from them with the support foot flat on the "
          "ground (docs/sim.md, \"Watching a run\"), so a slipping or rolling foot is not shown "
          "and a fallen robot stays standing where its sensors stopped.", ""]
    for r, gif in sorted(todo, key=lambda x: (x[0]["plant"], x[0].get("feedforward", "exact"),
                                               x[0]["controller"], x[0].get("trial", 0))):
        fall = (r.get("metrics") or {}).get("fall")
        what = f"fell at {fall['time_s']:.2f} s" if fall else "walked to the end"
        title = (f"{r['plant']} plant, controller {r['controller']}, trial {r.get('trial', 0)}, "
                 f"feed-forward {r.get('feedforward', 'exact')}: {what}")
        md += [title + ":", "", f"![{title}](animations/{gif.name})", ""]
    return md
