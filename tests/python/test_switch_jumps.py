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
    # the DS averaging is zero leaving a DS with equal legs and present with the legs apart
    assert max(np.abs(s["terms"]["ds_averaging"]).max() for s in sw) > 0.1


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
