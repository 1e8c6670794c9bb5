"""Routh-Hurwitz tuning of controllers A and C (coman tune --controller A|C, issue 13)."""
import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.signal as ss

from coman import _core, routh_tuning as rt


def coman_cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "coman.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_routh_meets_its_bandwidth_target_on_a_joint_with_a_closed_form():
    """A joint whose spring is stiff (P -> infinity) and whose gravity is zero is the second-order
    loop (M + J) s^2 + (N + D + K K_m2) s + K K_m1 with a constant numerator: its -3 dB
    frequency is f_n sqrt(1 - 2 zeta^2 + sqrt(4 zeta^4 - 4 zeta^2 + 2)), so the gains that give
    a bandwidth f and damping ratio zeta are known in closed form.  The Routh tuning (controller
    C, PD) must find them, and its design must have the -3 dB point at f (checked with scipy's
    frequency response, not the tuner's own bandwidth routine)."""
    jp = rt.JointPlant(M=0.5, N=0.5, G=0.0, P=1e8, J=0.1387, D=0.1387, K=6.175)
    for f, zeta in ((2.0, 0.7), (3.4, 0.5)):
        d = rt.design_joint(jp, f, zeta, km1_min=0.0, use_kj2=False)
        k = np.sqrt(1 - 2 * zeta ** 2 + np.sqrt(4 * zeta ** 4 - 4 * zeta ** 2 + 2))
        wn = 2 * np.pi * f / k
        mt = jp.M + jp.J
        assert d.km1 == pytest.approx(mt * wn ** 2 / jp.K, rel=1e-4)
        assert d.km2 == pytest.approx((2 * zeta * wn * mt - jp.N - jp.D) / jp.K, rel=1e-4)
        den = jp.poly(d.km1, d.km2)
        _, h = ss.freqresp(ss.lti([den[-1]], den), [2 * np.pi * f])
        assert 20 * np.log10(abs(h[0])) == pytest.approx(-10 * np.log10(2), abs=1e-3)
        assert rt.hurwitz(den)


def test_routh_array_agrees_with_the_roots():
    rng = np.random.default_rng(3)
    for _ in range(200):
        p = np.concatenate([[1.0], rng.uniform(-1, 5, 4)])
        assert rt.hurwitz(p) == bool(np.all(np.roots(p).real < 0))


def test_pdd_design_uses_link_velocity_within_the_dissipation_bound(models):
    """Controller A on the model's joints (single support): each joint meets its Table 6
    target alone, with K_j2 inside Theorem 1's bound and a Hurwitz quartic."""
    from coman import paper
    m = models.model("RSS")
    target = [paper.TABLE6_PDD["RSS"][int(np.argmax(m.S[:, j]))] for j in range(m.dof)]
    for jp, f in zip(rt.joint_plants(m), target):
        d = rt.design_joint(jp, f, 0.7, km1_min=50.0, use_kj2=True)
        assert d.bandwidth_hz == pytest.approx(f, rel=1e-6)
        assert abs(d.kj2) < jp.kj2_bound(d.km2) and d.km1 >= 50.0 and d.km2 > 0
        assert rt.hurwitz(jp.poly(d.km1, d.km2, d.kj2))


@pytest.mark.parametrize("ctrl", ["C"])    # A: the same command, four times slower
def test_tune_routh_writes_a_set_check_accepts_or_names_the_voltage_limit(tmp_path, ctrl):
    """The whole command: every joint within 15 % of its target unless the voltage limit caps
    it (then the joint and the voltage are named), Theorems 1/2 verified, the written file
    accepted by `coman check`; with --no-cap a capped target is an exit 1 naming the joint and
    the voltage, nothing written."""
    out = tmp_path / "gains.yaml"
    r = coman_cli("tune", "--controller", ctrl, "--output", str(out), "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["verified"]
    capped_any = False
    for phase in ("DS", "RSS"):
        p = rep["phases"][phase]
        capped = {c["joint"] for c in p["capped"]}
        capped_any |= bool(capped)
        for j in p["joints"]:
            assert all(x > 0 for x in j["routh_first_column"])
            if j["joint"] not in capped:
                assert j["bandwidth_hz"] == pytest.approx(j["target_hz"], rel=0.15), (phase, j)
        for c in p["capped"]:
            assert c["volts_at_target"] > p["voltage_limit"]
    for phase in ("DS", "RSS", "LSS"):
        t = rep["phases"][phase]["theorem"]
        assert t["holds"] and rep["phases"][phase]["verified_step_peak_voltage"] <= 24.0
    c = coman_cli("check", "--gains", str(out))
    assert c.returncode == 0, c.stdout + c.stderr
    g = _core.load_gains(str(out))
    assert g["lss_mirrored"][ctrl]
    assert f"controller {ctrl}: `coman tune --controller {ctrl}`" in out.read_text()
    if capped_any:
        out2 = tmp_path / "nocap.yaml"
        r = coman_cli("tune", "--controller", ctrl, "--no-cap", "--output", str(out2))
        assert r.returncode == 1 and not out2.exists()
        assert "V on the 0.3 rad verification step" in r.stderr and "Hz target" in r.stderr
