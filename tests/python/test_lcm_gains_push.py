"""`coman gains push` against a stand-in daemon on an in-process memq:// LCM: every update
acknowledged (exit 0), a rejection with its reason (exit 1), no daemon (exit 2)."""
import io
import time

import numpy as np
import pytest

from coman import _core, cli, gains_io, gains_push, lcm_io
from coman.msgs import controller_status_t, gains_ack_t, gains_update_t

CFG = lcm_io.load_config()
GAINS_CH, ACK_CH = CFG.channel("gains"), CFG.channel("gains_ack")


class StandInDaemon:
    """Answers each gains_update_t on the gains channel with a gains_ack_t; ``reject``
    maps (phase, controller) codes to a reason.  Also sends noise first: a malformed
    message and an acknowledgement of some other request."""

    def __init__(self, lc, reject=None, noise=True):
        self.lc, self.reject, self.noise = lc, reject or {}, noise
        self.updates = []
        lc.subscribe(GAINS_CH, self.on_update)

    def on_update(self, channel, data):
        d = lcm_io.safe_decode(gains_update_t, data)
        assert d.ok, d.error
        u = d.msg
        self.updates.append(u)
        if self.noise:
            self.lc.publish(ACK_CH, b"\x00garbage")
            other = gains_ack_t()
            other.request_seq, other.accepted, other.reason = u.seq - 1000, False, "not yours"
            self.lc.publish(ACK_CH, other.encode())
        ack = gains_ack_t()
        ack.utime = lcm_io.now_utime()
        ack.request_seq = u.seq
        reason = self.reject.get((u.phase, u.controller), "")
        ack.accepted = not reason
        ack.reason = reason
        self.lc.publish(ACK_CH, ack.encode())


@pytest.fixture
def lc():
    import lcm
    return lcm.LCM("memq://")


@pytest.fixture(scope="module")
def gains():
    return gains_io.load()


def test_all_accepted(lc, gains):
    daemon = StandInDaemon(lc)
    out = io.StringIO()
    rc = gains_push.push(lc, gains, channel=GAINS_CH, ack_channel=ACK_CH, timeout=1.0, out=out)
    text = out.getvalue()
    assert rc == 0, text
    assert "all 9 accepted" in text
    assert "malformed" in text                       # the noise was counted, not fatal
    assert len(daemon.updates) == 9
    seqs = [u.seq for u in daemon.updates]
    assert seqs == list(range(seqs[0], seqs[0] + 9))
    st = controller_status_t
    codes = {(u.phase, u.controller) for u in daemon.updates}
    assert codes == {(p, c) for p in (st.PHASE_DS, st.PHASE_LSS, st.PHASE_RSS)
                     for c in (st.CONTROLLER_A, st.CONTROLLER_B, st.CONTROLLER_C)}
    names = {st.PHASE_DS: "DS", st.PHASE_LSS: "LSS", st.PHASE_RSS: "RSS"}
    ctrls = {st.CONTROLLER_A: "A", st.CONTROLLER_B: "B", st.CONTROLLER_C: "C"}
    for u in daemon.updates:
        g = gains[names[u.phase]][ctrls[u.controller]]
        for k in ("K_m1", "K_m2", "K_j1", "K_j2"):
            np.testing.assert_array_equal(np.asarray(getattr(u, k)), g[k])
    # LSS is RSS mirrored (the loader expands "mirror").
    lss_b = next(u for u in daemon.updates if (u.phase, u.controller) == (st.PHASE_LSS, st.CONTROLLER_B))
    np.testing.assert_array_equal(lss_b.K_m1, np.asarray(gains["RSS"]["B"]["K_m1"])[::-1])


def test_rejection_with_reason(lc, gains):
    st = controller_status_t
    StandInDaemon(lc, reject={(st.PHASE_DS, st.CONTROLLER_B): "lambda_min(gamma_LQR) = -0.3 <= 0"})
    out = io.StringIO()
    rc = gains_push.push(lc, gains, channel=GAINS_CH, ack_channel=ACK_CH, timeout=1.0, out=out)
    lines = out.getvalue().splitlines()
    assert rc == 1
    assert "DS  B  rejected: lambda_min(gamma_LQR) = -0.3 <= 0" in lines
    assert "DS  A  accepted" in lines and "RSS C  accepted" in lines
    assert "8 of 9 accepted" in lines


def test_selected_phase_and_controller(lc, gains):
    daemon = StandInDaemon(lc, noise=False)
    out = io.StringIO()
    rc = gains_push.push(lc, gains, channel=GAINS_CH, ack_channel=ACK_CH, timeout=1.0,
                         phases=("RSS",), controllers=("A", "C"), seq0=77, out=out)
    assert rc == 0
    assert [(u.seq, u.phase, u.controller) for u in daemon.updates] == [(77, 2, 0), (78, 2, 2)]


def test_timeout_without_daemon(lc, gains):
    out = io.StringIO()
    t0 = time.monotonic()
    rc = gains_push.push(lc, gains, channel=GAINS_CH, ack_channel=ACK_CH, timeout=0.2, out=out)
    assert rc == 2
    assert time.monotonic() - t0 < 2.0
    assert "no acknowledgement" in out.getvalue()


def test_cli_exit_status(tmp_path, repo, capsys):
    # memq:// in a fresh LCM: no daemon's status to learn its run id from -> 2 ...
    rc = cli.main(["gains", "push", str(repo / "config" / "gains.yaml"), "--lcm-url", "memq://",
                   "--timeout", "0.1"])
    assert rc == 2
    assert "run id" in capsys.readouterr().err
    # ... and with the run id given, nobody answers -> 2.
    rc = cli.main(["gains", "push", str(repo / "config" / "gains.yaml"), "--lcm-url", "memq://",
                   "--timeout", "0.1", "--run-id", "7"])
    assert rc == 2
    assert "no acknowledgement" in capsys.readouterr().out
    # An invalid gains file is refused before anything is sent.
    bad = tmp_path / "bad.yaml"
    bad.write_text((repo / "config" / "gains.yaml").read_text().replace("K_m1: [", "K_m1: [-", 1))   # a negative position gain
    with pytest.raises(_core.ConfigError):
        _core.load_gains(str(bad))
    assert cli.main(["gains", "push", str(bad), "--lcm-url", "memq://"]) == 2
    assert "error" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["gains"])     # the action is required
