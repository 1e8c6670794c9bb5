"""The reported killer messages (issue 10): an 80-byte operator_command_t with a trajectory
length of 0 or -1 and a joint_state_t with a zero-length joint_name, sent to a running
coman_daemon (robot HAL) inside a private network namespace (inbound_scenario.py).  The
daemon keeps running and answering the robot, and counts each one as bad_length."""
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def test_killer_messages_are_counted_and_the_daemon_keeps_running():
    p = subprocess.run(["unshare", "-n", sys.executable, str(HERE / "inbound_scenario.py")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["alive_after"], r["stderr"]
    assert r["rc"] == 0, r["stderr"]                 # --duration reached: ramped down, clean exit
    assert r["commands_after"] > 100                # still answering the stand-in's frames
    assert r["by_reason"].get("bad_length") == r["sent"] == 6, r["stderr"]
    assert r["rejected"] == r["sent"]               # controller_status_t.rejected_messages
    assert r["mode"] == 1 and r["faults"] & 2 == 0  # still holding, sensors not stale
