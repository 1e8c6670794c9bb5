"""A lockstep walk over real UDP multicast inside a private network namespace (set up as
daemon_scenarios.py does): `coman sim-robot --engine ENGINE` is the robot, `coman_daemon
--hal robot --lockstep` walks the trajectory against it and logs.  Prints one JSON line:
both exit statuses and stderr tails, and the daemon's log.

    unshare -n python sim_robot_scenario.py TRAJECTORY LOG ENGINE [daemon args...]
"""
import json
import subprocess
import sys

from daemon_scenarios import netns_setup, start_daemon, URL


def main(traj, log, engine, *extra):
    netns_setup()
    robot = subprocess.Popen([sys.executable, "-m", "coman.cli", "sim-robot", "--engine", engine,
                              "--trajectory", traj, "--lcm-url", URL + "&recv_buf_size=4194304",
                              "--exit-after", "1"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    d = start_daemon("--hal", "robot", "--lockstep", "--mode", "walk", "--trajectory", traj, "--log", log, *extra)
    out, err = d.communicate(timeout=600)
    rout, rerr = robot.communicate(timeout=60)
    return {"rc": d.returncode, "stderr": err[-1500:], "robot_rc": robot.returncode, "robot_stderr": rerr[-1500:]}


if __name__ == "__main__":
    print(json.dumps(main(*sys.argv[1:])))
