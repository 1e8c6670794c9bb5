"""The raw controller jump at a phase switch (issue 13): its parts add up to the jump the
daemon records (cpp/daemon/switch_jump.hpp), and walk.switch_instant least_jump (the first
tick of the switching window whose raw jump is within 1.2 V, the incoming controller
evaluated without being applied) keeps the jumps within the paper's stiction band where
the window allows, with the switches it cannot bring there reported."""
import subprocess
import sys

import numpy as np
import pytest

from coman import switch_jumps


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    return switch_jumps.make_trajectory("short", tmp_path_factory.mktemp("traj"))


@pytest.mark.parametrize("plant_kind,controller", [("reduced", "A"), ("contact", "B")])
def test_the_parts_of_every_switch_jump_add_up_to_it(short, plant_kind, controller):
    res = switch_jumps.walk_switches(plant_kind, controller, short, duration=2.5)
    sw = res["switches"]
    assert len(sw) >= 3
    for s in sw:
        t = s["terms"]
        parts = sum(t[p] for p in switch_jumps.PARTS)
        np.testing.assert_allclose(parts, t["total"], atol=1e-9)
        assert np.abs(t["total"]).max() == pytest.approx(s["jump_V"], abs=1e-9)
    # the DS averaging: present with the legs apart under the paper's lumped DS law (reduced
    # plant, auto), none under the per-leg law (contact plant with the CoP layer, auto), whose
    # own term then carries what the lumped law's averaging would have been
    avg = max(np.abs(s["terms"]["ds_averaging"]).max() for s in sw)
    legs = max(np.abs(s["terms"]["ds_legs"]).max() for s in sw)
    if res["ds_law"] == "paper":
        assert avg > 0.1 and legs == 0.0
    else:
        assert avg < 1e-9 and legs > 0.1


def test_least_jump_switches_within_the_window_and_names_what_it_cannot_bring_into_the_band(short):
    """walk.switch_instant least_jump on the reduced plant (schedule switching: the window
    t_d - 50 ms .. t_d + 50 ms where eq. (27) holds): the walk reaches its end, every switch
    lies in its window, the rule held switches back; a switch whose raw jump stays above
    1.2 V is one the window cannot bring there: its DS-averaging part (the lumped DS law
    against each leg's own) or its feed-forward part (the DS model splits the weight equally
    between the legs, the SS model puts it on the support leg) alone exceeds the band, and
    the instant barely changes either (docs/controllers.md "Switching jumps")."""
    first = switch_jumps.walk_switches("reduced", "A", short)
    least = switch_jumps.walk_switches("reduced", "A", short, switch_instant="least_jump")
    assert not first["fell"] and not least["fell"]
    assert first["deferred_ticks"] == 0 and least["deferred_ticks"] > 0
    assert len(least["switches"]) == len(first["switches"])
    for a, b in zip(first["switches"], least["switches"]):
        assert (a["from"], a["to"]) == (b["from"], b["to"])
        # 'first' switches at t_d on the schedule: the window is t_d -50 ms .. +50 ms (+1 tick)
        assert -0.05 - 1e-9 <= b["time_s"] - a["time_s"] <= 0.051 + 1e-9
    above = [s for s in least["switches"] if s["jump_V"] > 1.2]
    for s in above:
        assert max(np.abs(s["terms"][p]).max() for p in ("ds_averaging", "feedforward")) > 1.2, s
    print(f"least_jump, reduced A, short walk: {len(least['switches']) - len(above)} of "
          f"{len(least['switches'])} switches within 1.2 V; raw jumps "
          + ", ".join(f"{s['jump_V']:.2f}" for s in least["switches"]))


def test_the_per_leg_ds_law_and_the_whole_body_feedforward_take_their_parts_out_of_the_jumps(short):
    """walk.ds_law per_leg and walk.ds_feedforward whole_body (issue 13) on the reduced plant,
    CoP layer off: selected, they change the DS parts of the jump (docs/controllers.md
    "Switching jumps"): the averaging of the legs is gone, the feed-forward part shrinks (what
    is left is the load share's miss where a switch comes before or after its schedule), the
    options' own terms are what the paper's law would have had, and the jumps are smaller."""
    paper = switch_jumps.walk_switches("reduced", "A", short, duration=2.5)
    ours = switch_jumps.walk_switches("reduced", "A", short, duration=2.5, ds_law="per_leg",
                                      ds_feedforward="whole_body")
    assert (paper["ds_law"], paper["ds_feedforward"]) == ("paper", "paper")
    assert (ours["ds_law"], ours["ds_feedforward"]) == ("per_leg", "whole_body")
    assert not paper["fell"] and not ours["fell"]
    assert len(ours["switches"]) == len(paper["switches"]) >= 3

    def med(res, part):
        return float(np.median([np.abs(s["terms"][part]).max() for s in res["switches"]]))

    for s in ours["switches"]:
        t = s["terms"]
        np.testing.assert_allclose(sum(t[p] for p in switch_jumps.PARTS), t["total"], atol=1e-9)
        assert np.abs(t["ds_averaging"]).max() < 1e-9
    assert med(paper, "ds_averaging") > 2.0
    assert max(np.abs(s["terms"]["ds_legs"]).max() for s in ours["switches"]) > 1.0
    assert max(np.abs(s["terms"]["ds_feedforward"]).max() for s in ours["switches"]) > 0.5
    assert med(ours, "feedforward") < 0.5 * med(paper, "feedforward")
    j_paper = np.median([s["jump_V"] for s in paper["switches"]])
    j_ours = np.median([s["jump_V"] for s in ours["switches"]])
    assert j_ours < 0.5 * j_paper
    print(f"reduced A, short walk 2.5 s: median raw jump {j_paper:.2f} V (paper law) -> {j_ours:.2f} V "
          f"(per_leg + whole_body); median feed-forward part {med(paper, 'feedforward'):.2f} -> "
          f"{med(ours, 'feedforward'):.2f} V, gains part {med(paper, 'gains'):.2f} -> {med(ours, 'gains'):.2f} V")


def test_the_ds_options_on_the_daemons_command_line_and_a_bad_one_names_its_key():
    from coman.daemon_proc import daemon_binary
    r = subprocess.run([str(daemon_binary()), "--ds-law", "per_leg", "--ds-feedforward", "whole_body", "--print-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert "ds_law: per_leg" in r.stdout and "ds_feedforward: whole_body" in r.stdout
    r = subprocess.run([str(daemon_binary()), "--ds-feedforward", "smooth", "--print-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert "walk.ds_feedforward (--ds-feedforward): expected one of paper, whole_body, got 'smooth'" in r.stderr


def test_the_gain_blend_takes_the_gains_part_out_of_every_switch(short):
    """walk.gain_blend (issue 13, cpp/daemon/gain_blend.hpp) with the two DS options on the
    reduced plant: the DS law's gains meet the single supports' at every switch, so the gains
    part of every jump is zero and with it the whole jump (the other parts are already zero
    there); the walk still reaches its end and tracks as well."""
    base = switch_jumps.walk_switches("reduced", "A", short, duration=2.5, ds_law="per_leg",
                                      ds_feedforward="whole_body")
    blend = switch_jumps.walk_switches("reduced", "A", short, duration=2.5, ds_law="per_leg",
                                       ds_feedforward="whole_body", gain_blend=0.05)
    assert not base["fell"] and not blend["fell"]
    assert len(blend["switches"]) == len(base["switches"]) >= 3
    gains_base = max(np.abs(s["terms"]["gains"]).max() for s in base["switches"])
    assert gains_base > 0.5
    for s in blend["switches"]:
        assert np.abs(s["terms"]["gains"]).max() < 1e-9, s
    j_base = max(s["jump_V"] for s in base["switches"])
    j_blend = max(s["jump_V"] for s in blend["switches"])
    assert j_blend < 0.5 * j_base
    print(f"reduced A, short walk 2.5 s, per_leg + whole_body: largest gains part {gains_base:.2f} V -> 0; "
          f"largest raw jump {j_base:.2f} -> {j_blend:.2f} V")


def test_the_gain_blend_on_the_daemons_command_line_and_a_bad_one_names_its_key():
    from coman.daemon_proc import daemon_binary
    r = subprocess.run([str(daemon_binary()), "--gain-blend", "0.05", "--print-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert "gain_blend: 0.05" in r.stdout
    r = subprocess.run([str(daemon_binary()), "--gain-blend", "-0.1", "--print-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert "walk.gain_blend (--gain-blend): expected a value in [0" in r.stderr


def test_the_ds_closed_loop_is_stable_along_every_gain_blend():
    """The set walk.gain_blend runs the DS law on (K_DS + s (K_SS - K_DS), s in [0, 1], towards
    LSS and RSS): the linearised DS closed loop is stable over the DS postures coman tune
    checks for A, B, C (python -m coman.gain_blend)."""
    from coman import gain_blend
    r = gain_blend.check(steps=6)
    assert set(r["controllers"]) == {"A", "B", "C"}
    for c, by in r["controllers"].items():
        for ss, e in by.items():
            assert e["worst_max_real_eig"] < 0.0, (c, ss, e)
    assert r["stable"]


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    return switch_jumps.make_trajectory("paper", tmp_path_factory.mktemp("traj_paper"))


def test_the_reduced_plants_ds_to_ss_errors_are_the_frozen_leg_difference(paper, repo, tmp_path):
    """docs/controllers.md "Switching jumps": the reduced plant keeps the legs' difference
    frozen over a DS while the paper walk's references change it (0.29 rad at the knees over
    each middle DS), so each knee ends that DS about half of it from its own reference, the two
    in opposite directions; on the contact plant (a closed chain through the ground) the same
    switches have errors of a few mrad (with the load split off: its leg-length offsets are
    references the chain does not follow by design, up to 0.066 rad at these switches)."""
    legs = switch_jumps.leg_difference_changes(paper)
    middle = [d for d in legs if abs(d["knee"]) > 0.2]
    assert len(middle) >= 6
    for d in middle:      # the knee's difference change against the ankle's and the hip's
        assert np.sign(d["ankle"]) == np.sign(d["hip"]) == -np.sign(d["knee"])
    reduced = switch_jumps.walk_switches("reduced", "A", paper)
    stock = (repo / "config" / "daemon.yaml").read_text()
    no_split = tmp_path / "daemon.yaml"
    no_split.write_text(stock.replace("robot_config: coman.yaml", f"robot_config: {repo}/config/coman.yaml")
                        .replace("gains: gains.yaml", f"gains: {repo}/config/gains.yaml")
                        .replace("  load_split_gain: ", "  load_split_gain: 0.0  # was "))
    contact = switch_jumps.walk_switches("contact", "A", paper, config=str(no_split))
    assert not reduced["fell"] and not contact["fell"]
    ds_ends = {round(d["t1"], 2): d for d in middle}
    checked = 0
    for s in reduced["switches"]:
        d = next((v for t, v in ds_ends.items() if s["from"] == "DS" and abs(s["time_s"] - t) < 0.01), None)
        if d is None:
            continue
        lk, rk = s["link_error"][1], s["link_error"][4]
        assert np.sign(lk) == -np.sign(rk), s
        for e in (lk, rk):
            assert 0.35 * abs(d["knee"]) < abs(e) < 0.65 * abs(d["knee"]), (s["time_s"], e, d)
        checked += 1
    assert checked == len(middle)
    for s in contact["switches"]:
        if s["from"] == "DS":
            assert np.abs(s["link_error"]).max() < 0.01, s
