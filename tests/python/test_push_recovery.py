"""Issue 11's pushes on the contact plant, standing (balance mode, CoP feedback layer on):
shoves giving the CoM 0.2, 0.3 and 0.4 m/s at their end, with each controller; 0.5 and
0.6 m/s reported as they come out (docs/experiments.md, "Pushes").  And the sizing: a
shove's force is found on the plant it is for (coman.shove), since the same force gives the
free-footed robot's CoM about 20 % more speed than the bolted one's."""
import subprocess

import numpy as np
import pytest

from coman import analyze, logs, shove
from coman.daemon_proc import daemon_binary

SPEEDS = (0.2, 0.3, 0.4, 0.5, 0.6)
# (speed, controller) recovered, with the stock recovery step (0.3 and 0.4 m/s step); the
# rest are printed as they come out (0.5 and 0.6 m/s fall with each controller).
RECOVERED = {(v, c) for v in (0.2, 0.3, 0.4) for c in "ABC"}
# B stands after the shove but its CoP keeps swinging (about +-16 mm, a limit cycle of B's
# standing gains under the layer's ankle admittance, there before the hip strategy too): it
# never settles within 5 mm, so its recovery time is not asserted.
SETTLES = "AC"


def step_config(tmp_path, **keys):
    """A copy of the installed daemon configuration with cop_feedback keys set (paths absolute)."""
    import re
    from coman.lcm_io import default_daemon_config
    src = default_daemon_config()
    txt = src.read_text(encoding="utf-8")
    txt = re.sub(r"^robot_config: (\S+)", lambda m: f"robot_config: {src.parent / m.group(1)}", txt, flags=re.M)
    txt = re.sub(r"^gains: (\S+)", lambda m: f"gains: {src.parent / m.group(1)}", txt, flags=re.M)
    for k, v in keys.items():
        txt, n = re.subn(rf"^(  {k}:)\s*[^#\n]*", rf"\g<1> {v}  ", txt, flags=re.M)
        assert n == 1, k
    out = tmp_path / "daemon_step.yaml"
    out.write_text(txt, encoding="utf-8")
    return out


def shove_run(tmp_path, controller, force, *extra):
    log = tmp_path / f"shove_{controller}_{force:.1f}.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "contact", "--mode", "balance",
                    "--controller", controller, "--duration", "6", "--push", f"{force},1.0,{shove.DURATION}",
                    "--log", log, *map(str, extra)], check=True, capture_output=True, timeout=120)
    lg = logs.read(log)
    return lg, analyze.push_metrics(lg, 1.0, shove.DURATION)


def toe_pinned_ms(lg, toe=0.09, band=0.005):
    """The longest stretch (ms, 1 kHz ticks) after the shove's start with the measured CoP within
    `band` of the toe, standing in double support (docs/experiments.md, "The pinned-CoP trigger")."""
    t = lg.t - lg.t[0]
    at = (lg.cop_x - lg.support_sole_x > toe - band) & (t > 1.0) & lg.cop_valid & (np.asarray(lg.phase) == 0)
    best = cur = 0
    for a in at:
        cur = cur + 1 if a else 0
        best = max(best, cur)
    return best


@pytest.fixture(scope="module")
def forces():
    return {v: shove.shove_force("contact", v) for v in SPEEDS}


def test_a_shove_is_sized_on_its_own_plant(forces):
    """The force found gives the target speed on the plant (its truth, at the shove's end);
    on the contact plant that is the free-body impulse m v / dt within 15 %, on the bolted reduced
    plant more (its ankles take part of the impulse), so one force for both plants (as
    before) over-drives the contact robot."""
    from coman import load_models
    mass = load_models().model("DS").total_mass
    for v, (f, got) in forces.items():
        assert got == pytest.approx(v, rel=shove.TOLERANCE)
        assert shove.shove_speed("contact", f) == pytest.approx(got, rel=1e-9)   # deterministic
        assert f == pytest.approx(mass * v / shove.DURATION, rel=0.15)
    f_reduced, v_reduced = shove.shove_force("reduced", 0.3)
    assert v_reduced == pytest.approx(0.3, rel=shove.TOLERANCE)
    assert f_reduced > 1.1 * forces[0.3][0]
    print(f"0.3 m/s: {forces[0.3][0]:.1f} N on the contact plant, {f_reduced:.1f} N on the reduced; the "
          f"reduced plant's force gives the contact robot {shove.shove_speed('contact', f_reduced):.3f} m/s")
    assert shove.shove_speed("contact", f_reduced) > 0.33


@pytest.mark.parametrize("controller", "ABC")
def test_shoves_on_the_contact_plant(tmp_path, forces, controller):
    for v in SPEEDS:
        f, _ = forces[v]
        lg, pm = shove_run(tmp_path, controller, f)
        print(f"[{controller}] {v} m/s ({f:.1f} N, {shove.DURATION} s): "
              + ("fell" if pm["fell"] else f"recovered in {pm['recovery_s']:.2f} s")
              + (" after a step" if pm["stepped"] else " in place")
              + f"; CoP on the toe for up to {toe_pinned_ms(lg)} ms")
        assert np.abs(lg.volts).max() <= 24.0
        if (v, controller) in RECOVERED:
            assert not pm["fell"] and lg.mode[-1] == 2, f"{controller}, {v} m/s: fell"
            if pm["stepped"]:
                # The landed stance on the joint references: still (the CoP within 5 mm of
                # where it settles) well before the 6 s run ends; after 0.4 m/s the robot pivots
                # on the front toe for a while first (docs/experiments.md, "Session 22").
                assert pm["recovery_s"] < 4.5
            elif controller in SETTLES:
                assert pm["recovery_s"] < 3.0
            else:
                t = lg.t - lg.t[0]
                late = (t > 4.0) & lg.cop_valid
                swing = np.ptp(lg.cop_x[late])
                print(f"    CoP swing over the last 2 s: {1e3 * swing:.1f} mm")
                assert swing < 0.05     # standing, well inside the sole


def test_the_capture_point_of_the_0_4_shove_is_beyond_the_toe():
    """Why 0.4 m/s is not recovered in place (docs/experiments.md, "Pushes"): at the shove's
    end (the plant's truth, controller A's joint control as the sizing) the LIP capture point
    x + v / omega, omega = sqrt(g / z), is beyond the toe, so no CoP on the sole stops the CoM;
    and a body pivoting on the toe has more kinetic energy than it takes to rise over it."""
    from coman import gains_io, load_models, sim
    from coman._core import SOLE_TOE_X
    f, v0 = shove.shove_force("contact", 0.4)
    models = load_models()
    plant = sim.make_plant("contact")
    plant.reset()
    plant.add_push(f, [1.0, 0.0], shove.START, shove.DURATION)
    pol = sim.controller_policy(models.model("DS"), "A", gains_io.load()["DS"]["A"], np.zeros((1, 6)))
    log = plant.simulate(pol, shove.START + shove.DURATION + 0.01)
    k = int(np.searchsorted(np.asarray(log["t"]), shove.START + shove.DURATION - 1e-9))
    (x, z), (vx, vz) = np.asarray(log["com"])[k], np.asarray(log["com_vel"])[k]
    g, m = 9.81, models.model("DS").total_mass
    xi = x + vx / np.sqrt(g / z)
    r = np.hypot(SOLE_TOE_X - x, z)
    v_max = np.sqrt(2 * g * (r - z))            # point mass over the toe: 1/2 v^2 = g (r - z)
    print(f"0.4 m/s shove ({f:.1f} N): CoM {1e3 * x:.1f} mm ahead of the ankle at {vx:.3f} m/s, "
          f"height {z:.3f} m: capture point {1e3 * xi:.1f} mm, toe {1e3 * SOLE_TOE_X:.0f} mm; "
          f"pivoting on the toe it stops at most {v_max:.3f} m/s")
    assert xi > SOLE_TOE_X
    assert np.hypot(vx, vz) > v_max


def test_a_recovery_step_is_taken_and_its_outcome_reported(tmp_path, forces):
    """cop_feedback.recovery_step on, its stock keys (docs/daemon.md, "Recovery step"): the
    0.4 m/s shove makes A, B and C step (C through the pin's peak capture point: its flat-foot
    estimate falls back inside the sole once the foot rolls, and before it C did not step), and
    the swing, stretched to step_max_rate, keeps the drives off their 24 V for all but a few ms
    of a step (the quintic swing of before saturated them for 105-117 ms of every step,
    bench/push_sweep on main).  0.2 m/s makes no controller step (the trigger wants the CoP
    pinned on the toe for step_pin_time).  Whether the robot stands is printed here and
    asserted by test_shoves_on_the_contact_plant."""
    cfg = step_config(tmp_path, recovery_step="true")
    for controller in "ABC":
        for v in SPEEDS:
            lg, pm = shove_run(tmp_path, controller, forces[v][0], "--config", cfg)
            t = lg.t - lg.t[0]
            stepping = np.asarray(lg.phase) != 0
            ss = t[stepping]
            saturated = int((np.abs(lg.volts[stepping]) >= 24.0 - 1e-9).any(axis=1).sum())   # ms (1 kHz)
            assert np.abs(lg.volts).max() <= 24.0
            if v <= 0.4 and ss.size:
                assert saturated <= 20, f"{controller}, {v} m/s: the swing saturated for {saturated} ms"
            if v == 0.4:
                assert ss.size and ss[0] > 1.0, f"{controller}: no step"
            if v == 0.2:
                assert not ss.size, f"{controller}: stepped after the 0.2 m/s shove"
            step = (f"stepped at {ss[0]:.3f} s, {saturated} ms saturated" if ss.size else "no step")
            print(f"[{controller}] {v} m/s with the recovery step: {step}; "
                  + ("fell" if pm["fell"] else f"stands"))


def test_the_landed_stance_stands_on_the_joint_references(tmp_path):
    """The defect (docs/experiments.md, "Session 22"): with the CoP layer back on in the landed
    stance (cop_feedback.step_stance_layer: true, as before), the robot stood in the landed
    stance for a while after several recovery steps and then fell (bench/push_trace --key
    step_stance_layer=true --controller A --force 55 shows one): the layer's one lean for both
    legs cannot be made with the feet apart (docs/daemon.md, "Recovery step").  Over the
    shoves of bench/push_sweep's grid (50-70 N, 0.1 s, A B C, 6 s runs): with the stock landed
    stance (joint references alone) the robot stands after at least 22 of the 27, at least 8
    more than with the layer back."""
    layer_dir = tmp_path / "layer"
    layer_dir.mkdir()
    layer = step_config(layer_dir, step_stance_layer="true")
    grid = (50.0, 52.5, 55.0, 57.5, 60.0, 62.5, 65.0, 67.5, 70.0)
    stands = {"joint references": 0, "layer back": 0}
    for controller in "ABC":
        for f in grid:
            _, pm = shove_run(tmp_path, controller, f)
            stands["joint references"] += not pm["fell"]
            _, pm = shove_run(layer_dir, controller, f, "--config", layer)
            stands["layer back"] += not pm["fell"]
    print(f"stand after 50-70 N (27 shoves): {stands}")
    assert stands["joint references"] >= 22
    assert stands["joint references"] >= stands["layer back"] + 8



def test_the_knee_lift_swing_lands_sooner_and_stands_after_more_shoves(tmp_path, forces):
    """cop_feedback.step_knee_lift (stock 0.6 rad; docs/daemon.md, "Recovery step"): the swing
    foot's lift made by the swing knee instead of a lift in z from nearly straight legs, whose
    knee rate the step_max_rate stretch turned into a swing of about 1 s.  After the 0.4 m/s
    shove each controller's swing foot lands sooner after the trigger than with the lift in z
    (step_knee_lift 0), its drives off 24 V; and over shoves of 50-70 N (every other force of
    bench/push_sweep's grid, 6 s runs) the robot stands after more of them with it than with
    the lift in z (docs/experiments.md, "Pushes")."""
    cfg = step_config(tmp_path, recovery_step="true")
    z_lift = tmp_path / "z_lift"
    z_lift.mkdir()
    cfg_z = step_config(z_lift, recovery_step="true", step_knee_lift="0.0")

    def touchdown_s(lg, within_drives=False):
        ph = np.asarray(lg.phase)
        swing = np.flatnonzero(ph != 0)
        assert swing.size and swing[-1] + 1 < len(ph), "no step, or no touchdown"
        if within_drives:   # the lift in z touches 24 V for a few ms with B (bench/push_sweep)
            assert not (np.abs(lg.volts[swing]) >= 24.0 - 1e-9).any()
        return lg.t[swing[-1] + 1] - lg.t[swing[0]]

    for controller in "ABC":
        knee = touchdown_s(shove_run(tmp_path, controller, forces[0.4][0], "--config", cfg)[0], True)
        z = touchdown_s(shove_run(z_lift, controller, forces[0.4][0], "--config", cfg_z)[0])
        print(f"[{controller}] 0.4 m/s: touchdown {knee:.3f} s after the trigger (lift in z: {z:.3f} s)")
        assert knee < 0.8 * z
    stands = {}
    for name, c, d in (("knee lift", cfg, tmp_path), ("lift in z", cfg_z, z_lift)):
        stands[name] = sum(not shove_run(d, controller, f, "--config", c)[1]["fell"]
                           for controller in "ABC" for f in (50.0, 55.0, 60.0, 65.0, 70.0))
    print(f"stand after 50-70 N (15 shoves): {stands}")
    assert stands["knee lift"] > stands["lift in z"]


def test_push_trace_shows_the_stance_roll_the_step_cannot_see(tmp_path, forces):
    """bench/push_trace runs the daemon's loop (coman.loop) on the contact plant and prints the
    plant's truth.  After the 0.4 m/s shove with the stock recovery step, controller A: the
    trace steps when the daemon's own run does (same loop, same plant: to the tick) and stands
    as it does, and it shows what docs/experiments.md ("Session 22") reports and the robot cannot
    sense without an IMU: the stance foot has rolled onto its toe by more than 0.15 rad at
    touchdown, the swing foot, landed flat against the stance sole, meets the ground toe first
    (pitched more than 0.05 rad), and within 50 ms of touchdown the rear (stance) foot carries
    nothing."""
    import re
    import sys
    from pathlib import Path
    force = forces[0.4][0]
    bench = Path(__file__).resolve().parents[2] / "bench" / "push_trace"
    out = subprocess.run([sys.executable, str(bench), "--controller", "A", "--force", f"{force}",
                          "--until", "6", "--every", "1"],
                         check=True, capture_output=True, text=True, timeout=300).stdout
    num = r"([-+]?(?:\d+(?:\.\d+)?|nan))"
    pat = re.compile(rf"^{num} (\w+)\s+L\[x {num} p {num} fz\s+{num} cop {num}\] R\[x {num} p {num} fz\s+{num} cop {num}\]",
                     re.M)
    rows = [(float(m[0]), m[1], *map(float, m[2:])) for m in pat.findall(out)]
    assert rows, out[:500]
    t = np.array([r[0] for r in rows])
    phase = [r[1] for r in rows]
    left_pitch, left_fz = np.array([r[3] for r in rows]), np.array([r[4] for r in rows])
    right_pitch = np.array([r[7] for r in rows])
    swing = [i for i, p in enumerate(phase) if p == "LSS"]
    assert swing, "the trace did not step"
    td = swing[-1] + 1
    # The landed stance on the joint references stands (docs/daemon.md, "Recovery step").
    assert "not fallen by 6 s" in out, out[-300:]
    lg, pm = shove_run(tmp_path, "A", force)
    assert not pm["fell"] and pm["stepped"]
    ph = np.asarray(lg.phase)
    daemon_step = float(lg.t[np.flatnonzero(ph != 0)[0]] - lg.t[0])
    assert abs(t[swing[0]] - daemon_step) < 1.5e-3, (t[swing[0]], daemon_step)
    print(f"step at {t[swing[0]]:.3f} s (daemon {daemon_step:.3f} s), touchdown {t[td]:.3f} s: stance pitch "
          f"{left_pitch[td]:+.3f}, landed pitch {right_pitch[td]:+.3f} rad; rear fz 50 ms later "
          f"{left_fz[td + 50]:.0f} N")
    assert left_pitch[td] > 0.15
    assert right_pitch[td] > 0.05
    assert left_fz[td:td + 50].min() < 1.0
