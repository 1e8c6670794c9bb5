"""The CoP / ZMP feedback layer above the joint controllers (docs/daemon.md, "CoP feedback")
on the contact plant, through coman_daemon: the paper's walk reaches its end with controllers
A, B and C (and falls without the layer, as the paper's pure joint tracking does), double
support with the feet apart feeds each leg back through its own drives, the walk survives a
plant whose masses and CoMs are not the controller's, a 60 s walk reaches its end, and FT-
driven switching is the default where there are contacts to sense."""
import subprocess
import sys

import numpy as np
import pytest

from coman import analyze, logs
from coman.daemon_proc import daemon_binary

SAFE = 4


def make_trajectory(path, *args):
    r = subprocess.run([sys.executable, "-m", "coman.cli", "trajectory", *args, "--output", str(path)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return path


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    return make_trajectory(tmp_path_factory.mktemp("traj") / "paper.csv", "--preset", "paper")


def config(tmp_path, repo, **cop_feedback):
    """The stock daemon.yaml with some cop_feedback keys changed."""
    text = ((repo / "config" / "daemon.yaml").read_text()
            .replace("robot_config: coman.yaml", f"robot_config: {repo}/config/coman.yaml")
            .replace("gains: gains.yaml", f"gains: {repo}/config/gains.yaml"))
    for key, value in cop_feedback.items():
        lines = text.splitlines()
        i = next(k for k, l in enumerate(lines) if l.startswith(f"  {key}:"))
        lines[i] = f"  {key}: {value}"
        text = "\n".join(lines) + "\n"
    path = tmp_path / f"daemon_{len(list(tmp_path.glob('daemon_*.yaml')))}.yaml"
    path.write_text(text)
    return path


def walk(traj, log, controller, *extra):
    """Walks traj on the contact plant; returns the log and the time the robot fell (the
    plant stops at a fall, its frames go stale and the daemon goes safe), None if it did not."""
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "contact", "--mode", "walk",
                    "--trajectory", traj, "--controller", controller, "--log", log, *map(str, extra)],
                   check=True, capture_output=True, timeout=600)
    lg = logs.read(log)
    safe = np.nonzero(lg.mode == SAFE)[0]
    return lg, (float(lg.t[safe[0]] - lg.t[0]) if len(safe) else None)


def assert_walked_to_the_end(lg, fell, n_switches, what):
    m = analyze.metrics(lg)
    assert fell is None, f"{what}: fell at {fell:.3f} s"
    assert m["loop"]["fault_flags"] & (1 | 2 | 64) == 0, what      # no sensor or controller fault
    assert m["switches"]["count"] == n_switches, what
    assert lg.mode[-1] == 1, what                                   # the walk ended, holding
    return m


@pytest.mark.parametrize("controller", "ABC")
def test_paper_walk_reaches_its_end_on_the_contact_plant(tmp_path, paper, controller):
    lg, fell = walk(paper, tmp_path / "on.lcmlog", controller)
    m = assert_walked_to_the_end(lg, fell, 20, f"{controller}, CoP feedback on")
    print(f"[{controller}] layer on: walked {m['duration_s']:.2f} s, joint errors "
          f"{ {k: round(v, 4) for k, v in m['joint_error_rad'].items()} }")
    assert max(m["joint_error_rad"].values()) < 0.03
    # The paper's pure joint tracking on the same plant falls (issue 11: about 4 s).
    lg_off, fell_off = walk(paper, tmp_path / "off.lcmlog", controller, "--no-cop-feedback")
    print(f"[{controller}] layer off: fell at {fell_off} s")
    assert fell_off is not None and fell_off < 9.0


def test_layer_off_plays_the_trajectory_unchanged_and_on_modifies_it(tmp_path, paper, repo):
    """--no-cop-feedback: the references the controllers get are the file's (the paper's
    runs stay reproducible); with the layer they are modified online."""
    from coman.trajectory import read_csv
    cols, _, data = read_csv(paper)
    q_file = data[:, [cols.index(f"q_{d}") - 1 for d in ("LA", "LK", "LH", "RH", "RK", "RA")]]
    for flag, expect_equal in (("--no-cop-feedback", True), ("--cop-feedback=on", False)):
        args = [flag] if flag.startswith("--no") else ["--cop-feedback", "on"]
        lg, _ = walk(paper, tmp_path / f"{expect_equal}.lcmlog", "A", "--duration", "2", *args)
        sel = np.nonzero(lg.mode == 3)[0][:1500]
        k = np.round((lg.t[sel] - lg.t[sel[0]]) * 1000).astype(int)
        diff = np.abs(lg.q_d[sel] - q_file[k]).max()
        assert (diff < 1e-9) == expect_equal, f"{flag}: max |q_d - file| = {diff}"


def test_feet_apart_double_support_each_leg_through_its_own_drives(tmp_path, paper, repo):
    """Between steps the feet are apart; the lumped DS law (cop_feedback.ds_legs: false)
    drives each motor towards the mean of the legs and the robot falls in the third step;
    each leg through its own drives keeps the double-support joint errors small."""
    lg, fell = walk(paper, tmp_path / "lumped.lcmlog", "A", "--config", config(tmp_path, repo, ds_legs="false"))
    print(f"lumped DS law: fell at {fell}")
    assert fell is not None
    # The load split off: its leg-length offsets are references the closed chain does not
    # follow by design (they load one foot), so they are no tracking error of the per-leg law.
    lg, fell = walk(paper, tmp_path / "legs.lcmlog", "A", "--config", config(tmp_path, repo, load_split_gain=0.0))
    assert fell is None
    # Double support with the feet apart: the samples between steps.
    ds = (lg.phase == 0) & (lg.mode == 3)
    from coman.trajectory import read_csv
    cols, _, data = read_csv(paper)
    apart_file = np.abs(data[:, cols.index("left_sole_x") - 1] - data[:, cols.index("right_sole_x") - 1]) > 0.05
    t = np.round((lg.t - lg.t[np.nonzero(lg.mode == 3)[0][0]]) * 1000).astype(int)
    apart = ds & (t >= 0) & (t < len(apart_file)) & apart_file[np.clip(t, 0, len(apart_file) - 1)]
    assert apart.sum() > 1000          # nine double supports of 0.2 s with the feet apart
    err = np.abs(lg.q - lg.q_d)[apart]
    print(f"feet-apart DS: {apart.sum()} ticks, max |q - q_d| per drive {np.round(err.max(axis=0), 4)}")
    assert err.max() < 0.03
    # With the load split on (the default) the same samples carry its offsets: printed, and
    # bounded by what its 12 mm bound can ask of a bent leg (docs/daemon.md, "Load split").
    on, fell = walk(paper, tmp_path / "split.lcmlog", "A")
    assert fell is None
    t_on = np.round((on.t - on.t[np.nonzero(on.mode == 3)[0][0]]) * 1000).astype(int)
    apart_on = ((on.phase == 0) & (on.mode == 3) & (t_on >= 0) & (t_on < len(apart_file))
                & apart_file[np.clip(t_on, 0, len(apart_file) - 1)])
    err_on = np.abs(on.q - on.q_d)[apart_on]
    print(f"feet-apart DS, load split on: max |q - q_d| per drive {np.round(err_on.max(axis=0), 4)}")
    assert err.max() < err_on.max() < 0.2


# Masses x (1 + mass), CoMs moved com m along each link's x axis; the walks that fell with
# the stock gains (docs/experiments.md, "The walk with the plant's model off").
WRONG_MODELS = [(0.1, 0.01), (-0.1, 0.01), (0.1, -0.01), (-0.1, -0.01)]


@pytest.mark.parametrize("mass,com", WRONG_MODELS)
def test_paper_walk_with_the_plant_model_off(tmp_path, paper, repo, mass, com):
    """The plant's link masses 10 % off and CoMs 10 mm off from the controller's model: A, B
    and C all walk to the end."""
    for c in "ABC":
        lg, fell = walk(paper, tmp_path / f"{c}.lcmlog", c, "--plant-model-error", f"{mass},{com}")
        print(f"[{c}] masses x {1 + mass:g}, CoMs {com:+} m: "
              + (f"fell at {fell:.3f} s" if fell is not None else "walked to the end"))
        m = assert_walked_to_the_end(lg, fell, 20, f"{c}, masses x {1 + mass}, CoMs {com:+} m")
        print(f"    max joint error {max(m['joint_error_rad'].values()):.4f} rad")
    if (mass, com) == (0.1, 0.01):
        # What carries the CoMs ahead: the swing foot's pose kept on the plan (without it, and
        # without the load split, the support leg's sag pitches the swing toe onto the ground
        # early and A falls; with the load split on A walks without it too).
        cfg = config(tmp_path, repo, swing_foot_gain=0.0, load_split_gain=0.0)
        lg, fell = walk(paper, tmp_path / "no_swing_A.lcmlog", "A", "--plant-model-error", f"{mass},{com}",
                        "--config", cfg)
        print(f"[A] without the swing-foot pose and the load split: fell at {fell}")
        assert fell is not None
        _, fell_split = walk(paper, tmp_path / "no_swing_split_A.lcmlog", "A", "--plant-model-error",
                             f"{mass},{com}", "--config", config(tmp_path, repo, swing_foot_gain=0.0))
        print(f"[A] without the swing-foot pose, the load split on: fell at {fell_split}")


def switch_counts(tmp_path, paper, controller, *extra):
    """The daemon's closing line of the paper walk on the contact plant: eq. (27) violations,
    switches on the FT sensors and forced at the window's end, and the same for the lift-offs."""
    import re
    r = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "contact", "--mode", "walk",
                        "--trajectory", paper, "--controller", controller, *map(str, extra)],
                       capture_output=True, text=True, timeout=600, check=True)
    m = re.search(r"(\d+) switching-condition violations; (\d+) on the FT sensors, (\d+) forced at the "
                  r"window's end; lift-offs: (\d+) on the FT sensors, (\d+) forced", r.stderr)
    assert m, r.stderr
    assert "fell" not in r.stderr, r.stderr
    return dict(zip(("violations", "ft", "forced", "lift_ft", "lift_forced"), map(int, m.groups())))


def test_touchdowns_switch_on_the_ft_sensors(tmp_path, paper):
    """walk.switch_on forces: the touchdowns (SS -> DS) are the swing foot's contact seen by
    its FT sensor inside the window (at most the first is forced: the 70 mm half step lands
    with less than 8 N, under load_fraction's 10 N, through its window).  Before, with 0.2 /
    0.3 of the weight, 5 of 20 switches were FT events."""
    n = switch_counts(tmp_path, paper, "A")
    print(f"switches: {n['ft']} on the FT sensors, {n['forced']} forced at the window's end")
    assert n["ft"] + n["forced"] == 20
    assert n["ft"] - n["lift_ft"] >= 9        # nine of the ten touchdowns


@pytest.mark.parametrize("controller", "ABC")
def test_lift_offs_switch_on_the_ft_sensors(tmp_path, paper, repo, controller):
    """The load split in double support (cop_feedback.load_split_gain, the foot-force
    difference control): the foot that lifts is unloaded inside the switching window, so the
    lift-offs (DS -> SS) are FT events instead of forced at t_d + 51 ms, and the forced ones'
    eq. (27) violations go.  Without it (gain 0) every lift-off is forced: at the end of a
    double support the lifting foot still carries about half the weight (docs/daemon.md)."""
    off = switch_counts(tmp_path, paper, controller, "--config", config(tmp_path, repo, load_split_gain=0.0))
    on = switch_counts(tmp_path, paper, controller)
    paper_robot = switch_counts(tmp_path, paper, controller, "--bumpless", "off")   # coman experiment's setting
    # The bumpless offset's old 50 ms time constant held the DS law's output on the new support
    # leg long enough to delay the next touchdown; the lift-off after a late touchdown found its
    # foot still loaded at the window's end (walk.bumpless_time_constant, docs/daemon.md).
    slow = switch_counts(tmp_path, paper, controller, "--config", config(tmp_path, repo, bumpless_time_constant=0.05))
    print(f"[{controller}] lift-offs on the FT sensors of 10 / eq. (27) violations: without the load split "
          f"{off['lift_ft']} / {off['violations']}, with it {on['lift_ft']} / {on['violations']}, "
          f"with --bumpless off {paper_robot['lift_ft']} / {paper_robot['violations']}, "
          f"with a 50 ms bumpless offset {slow['lift_ft']} / {slow['violations']}")
    assert off["lift_ft"] == 0 and off["lift_forced"] == 10
    assert on["lift_ft"] == 10 and on["lift_forced"] == 0 and on["violations"] == 0
    assert on["ft"] - on["lift_ft"] == 10 and on["forced"] == 0        # the touchdowns too
    assert paper_robot["lift_ft"] == 10 and paper_robot["violations"] == 0
    assert slow["lift_ft"] < 10


def test_sixty_second_walk_reaches_its_end(tmp_path):
    traj = make_trajectory(tmp_path / "long60.csv", "--preset", "paper", "--steps", "73", "--distance", "0")
    lg, fell = walk(traj, tmp_path / "w.lcmlog", "A")
    m = assert_walked_to_the_end(lg, fell, 146, "60 s walk")
    assert m["duration_s"] > 60.4
    print(f"60 s walk: {m['duration_s']:.1f} s, max joint error {max(m['joint_error_rad'].values()):.4f} rad")


def test_force_switching_and_the_layer_are_the_defaults_with_free_feet(tmp_path):
    def effective(*args):
        r = subprocess.run([str(daemon_binary()), "--print-config", *args], capture_output=True,
                           text=True, timeout=30)
        assert r.returncode == 0, r.stderr
        line = lambda key: next(l for l in r.stdout.splitlines() if l.strip().startswith(key))
        return line("switch_on:").split("#")[1].strip(), line("enabled:").split("#")[1].strip()
    assert effective("--plant", "contact") == ("forces", "on")
    assert effective("--hal", "robot") == ("forces", "on")
    assert effective("--plant", "reduced") == ("schedule", "off")   # no contacts to sense
    assert effective("--plant", "contact", "--switch-on", "schedule", "--no-cop-feedback") == ("schedule", "off")
    r = subprocess.run([str(daemon_binary()), "--cop-feedback", "maybe"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "cop_feedback.enabled: expected one of auto, on, off, got 'maybe'" in r.stderr
