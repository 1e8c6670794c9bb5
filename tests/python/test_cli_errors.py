"""Every command refuses bad input the same way: one line on stderr naming the file, field
or option and what was expected, exit status 2, no traceback, and nothing done or
created.  The `coman` cases run through cli.main in this process (an exception escaping it
fails the test, as a traceback would); the pipe and the daemon cases as processes."""
import subprocess
import sys

import pytest

from coman import cli
from coman.daemon_proc import daemon_binary

# Each case: argv (with {dir} a folder, {file} a regular file, {bin} a binary file, {tmp} the
# test's own folder) and what the one error line must name.
COMAN_CASES = {
    # a folder for a file, or the reverse
    "model --config DIR": (["model", "--config", "{dir}"], ["--config", "{dir}", "is a folder"]),
    "check --config DIR": (["check", "--config", "{dir}"], ["--config", "{dir}"]),
    "check --gains DIR": (["check", "--gains", "{dir}"], ["--gains", "{dir}"]),
    "bandwidth --gains DIR": (["bandwidth", "--gains", "{dir}"], ["--gains", "{dir}"]),
    "tune --weights DIR": (["tune", "--weights", "{dir}"], ["--weights", "{dir}"]),
    "tune --trajectory DIR": (["tune", "--trajectory", "{dir}"], ["--trajectory", "{dir}"]),
    "trajectory --config DIR": (["trajectory", "--config", "{dir}"], ["--config", "{dir}"]),
    "gains push DIR": (["gains", "push", "{dir}"], ["file", "{dir}"]),
    "monitor --config DIR": (["monitor", "--config", "{dir}"], ["--config", "{dir}"]),
    "analyze DIR": (["analyze", "{dir}"], ["logs", "{dir}"]),
    "report FILE": (["report", "{file}"], ["folder", "{file}", "expected a folder"]),
    "experiment step --out FILE": (["experiment", "step", "--out", "{file}"], ["--out", "{file}"]),
    # numbers and counts
    "model --km1 -5": (["model", "--km1", "-5"], ["--km1", "> 0"]),
    "model --km1 nan": (["model", "--km1", "nan"], ["--km1", "finite"]),
    "model --starts 0": (["model", "--starts", "0"], ["--starts"]),
    "experiment --trials -1": (["experiment", "walk", "--trials", "-1", "--out", "{tmp}/exp"],
                               ["--trials", ">= 1"]),
    "experiment --jobs 0": (["experiment", "step", "--jobs", "0", "--out", "{tmp}/exp"],
                            ["--jobs", ">= 1"]),
    "experiment --preset moon": (["experiment", "walk", "--preset", "moon", "--out", "{tmp}/exp"],
                                 ["--preset"]),
    "trajectory --step-length nan": (["trajectory", "--step-length", "nan"], ["--step-length"]),
    "trajectory --distance -1": (["trajectory", "--distance", "-1"], ["--distance"]),
    "gains push --timeout nan": (["gains", "push", "{gains}", "--timeout", "nan"], ["--timeout"]),
    # output into a folder that does not exist: an error, not a new folder
    "bandwidth --plot missing/": (["bandwidth", "--plot", "{tmp}/missing/bode.png"],
                                  ["--plot", "{tmp}/missing", "does not exist"]),
    "trajectory --output missing/": (["trajectory", "--preset", "short", "--output",
                                      "{tmp}/missing/t.csv"], ["--output", "{tmp}/missing"]),
    "tune --output missing/": (["tune", "--output", "{tmp}/missing/g.yaml"],
                               ["--output", "{tmp}/missing"]),
    # files with the wrong content: the message names the file
    "tune --weights binary": (["tune", "--weights", "{bin}"], ["{bin}", "weights"]),
    "tune --weights bad YAML": (["tune", "--weights", "{badyaml}"], ["{badyaml}", "malformed YAML"]),
    "monitor --config binary": (["monitor", "--config", "{bin}"], ["{bin}"]),
    "report garbage runs.json": (["report", "{garbage}"], ["{garbage}/runs.json", "JSON"]),
    "report runs.json not a list": (["report", "{notlist}"], ["{notlist}/runs.json", "list"]),
    "report run of no kind": (["report", "{nokind}"], ["{nokind}/runs.json", "run 0"]),
    # coman replay
    "replay DIR": (["replay", "{dir}", "--out", "{tmp}/a.gif"], ["{dir}", "is a folder"]),
    "replay not a log": (["replay", "{file}", "--out", "{tmp}/a.gif"], ["{file}"]),
    "replay --out .avi": (["replay", "{file}", "--out", "{tmp}/a.avi"], ["--out", ".gif or .mp4"]),
    "replay --out missing/": (["replay", "{file}", "--out", "{tmp}/missing/a.gif"], ["--out", "does not exist"]),
    "replay --size 10x10": (["replay", "{file}", "--out", "{tmp}/a.gif", "--size", "10x10"], ["--size", "16..1920"]),
    "replay --size big": (["replay", "{file}", "--out", "{tmp}/a.gif", "--size", "big"], ["--size", "WIDTHxHEIGHT"]),
    "replay --fps 0": (["replay", "{file}", "--out", "{tmp}/a.gif", "--fps", "0"], ["--fps", ">= 1"]),
    "replay --fps 500": (["replay", "{file}", "--out", "{tmp}/a.gif", "--fps", "500"], ["--fps", "1..60"]),
    "replay --start -1": (["replay", "{file}", "--out", "{tmp}/a.gif", "--start", "-1"], ["--start", ">= 0"]),
    "replay mp4 odd size": (["replay", "{file}", "--out", "{tmp}/a.mp4", "--size", "161x120"], ["--size 161x120", "even"]),
}


@pytest.fixture
def paths(tmp_path, repo):
    d = tmp_path / "a_folder"
    d.mkdir()
    f = tmp_path / "a_file.txt"
    f.write_text("x\n")
    b = tmp_path / "binary.yaml"
    b.write_bytes(bytes(range(256)) * 2)
    y = tmp_path / "bad.yaml"
    y.write_text("DS:\n  Q_q: [1,\n  R: 1\n")
    g = tmp_path / "garbage"
    g.mkdir()
    (g / "runs.json").write_text("{not json")
    n = tmp_path / "notlist"
    n.mkdir()
    (n / "runs.json").write_text('{"runs": 3}')
    k = tmp_path / "nokind"
    k.mkdir()
    (k / "runs.json").write_text('[{"experiment": ["walk"], "log": "x"}]')
    return {"dir": str(d), "file": str(f), "bin": str(b), "badyaml": str(y), "garbage": str(g),
            "notlist": str(n), "nokind": str(k), "tmp": str(tmp_path), "gains": str(repo / "config" / "gains.yaml")}


def run_main(argv, capsys):
    try:
        rc = cli.main(argv)
    except SystemExit as e:      # argparse
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("case", list(COMAN_CASES))
def test_coman_refuses_in_one_line(case, paths, capsys, tmp_path):
    argv, names = COMAN_CASES[case]
    argv = [a.format(**paths) for a in argv]
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    rc, out, err = run_main(argv, capsys)
    lines = err.strip().splitlines()
    assert rc == 2, (rc, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("coman "), lines[0]
    for n in names:
        assert n.format(**paths) in lines[0], (n, lines[0])
    # Refused before any work: nothing created (no output folder, no logs).
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


def test_a_process_sees_no_traceback(paths):
    r = subprocess.run([sys.executable, "-m", "coman.cli", "model", "--config", paths["dir"]],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr and paths["dir"] in r.stderr


def test_experiment_out_may_create_its_folder(capsys, tmp_path):
    # --out is the one option that makes its folder (and parents); a bad value of another
    # option is still found first, so no folder is made for a refused run.
    from coman import cli_types
    out = str(tmp_path / "new" / "exp")
    rc, _, err = run_main(["experiment", "walk", "--out", out, "--controllers", "A,X"], capsys)
    assert rc == 2 and "--controllers: unknown controller 'X'" in err
    assert not (tmp_path / "new").exists()
    assert cli_types.output_dir(out) == out     # accepted: the run makes it


def test_closed_stdout_ends_quietly():
    # `coman model --json | head -c 10` with the reader gone before the first write (the
    # 2 kB of JSON would otherwise fit in the pipe and never meet the closed end).
    p = subprocess.Popen([sys.executable, "-m", "coman.cli", "model", "--json", "--starts", "8"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    rc = p.wait(timeout=120)
    assert rc in (0, 141, -13), (rc, err)        # 141 = 128 + SIGPIPE, as a shell shows it
    assert err == "", err


# ------------------------------------------------------------------ coman_daemon

def daemon_config(tmp_path, repo, **edits):
    """config/daemon.yaml with absolute model paths and text replacements."""
    text = ((repo / "config" / "daemon.yaml").read_text()
            .replace("robot_config: coman.yaml", f"robot_config: {repo}/config/coman.yaml")
            .replace("gains: gains.yaml", f"gains: {repo}/config/gains.yaml"))
    for old, new in edits.items():
        assert old in text, old
        text = text.replace(old, new)
    p = tmp_path / "daemon.yaml"
    p.write_text(text)
    return str(p)


DAEMON_CASES = {
    "--setpoint nan": (["--mode", "balance", "--setpoint", "nan,0,0,0,0,0"],
                       ["--setpoint", "LA", "finite"]),
    "--setpoint inf": (["--mode", "balance", "--setpoint", "0,0,0,0,0,inf"],
                       ["--setpoint", "RA", "finite"]),
    "--setpoint beyond the knee limit": (["--mode", "balance", "--setpoint", "0,5,0,0,0,0"],
                                         ["--setpoint", "LK", "knee", "limits"]),
    "--setpoint beyond the ankle limit": (["--setpoint", "0,0,0,0,0,-3"],
                                          ["--setpoint", "RA", "ankle", "limits"]),
    "--config DIR": (["--config", "{dir}"], ["{dir}", "is a folder"]),
    "--config binary": (["--config", "{bin}"], ["{bin}"]),
    "--trajectory DIR": (["--mode", "walk", "--trajectory", "{dir}"], ["{dir}", "is a folder"]),
    "--push nan": (["--push", "nan,1,0.1"], ["--push", "finite"]),
}


@pytest.mark.parametrize("case", list(DAEMON_CASES))
def test_daemon_refuses_in_one_line(case, paths):
    args, names = DAEMON_CASES[case]
    args = [a.format(**paths) for a in args]
    r = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--duration", "0.05", *args],
                       capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and lines[0].startswith("coman_daemon: "), r.stderr
    for n in names:
        assert n.format(**paths) in lines[0], (n, lines[0])
    assert "basic_filebuf" not in lines[0]


@pytest.mark.parametrize("edit, names", [
    ({"walk: COMAN_WALK": "walk: COMAN_STATE"}, ["lcm.channels.state", "lcm.channels.walk",
                                                 "COMAN_STATE"]),
    ({"gains_ack: COMAN_GAINS_ACK": "gains_ack: COMAN_GAINS"}, ["lcm.channels.gains",
                                                                "lcm.channels.gains_ack"]),
    ({"robot_config: REPO/config/coman.yaml": "robot_config: {dir}"}, ["robot_config", "{dir}"]),
    ({"gains: REPO/config/gains.yaml": "gains: {dir}"}, ["gains", "{dir}", "is a folder"]),
], ids=["same channel twice", "gains_ack = gains", "robot_config DIR", "gains DIR"])
def test_daemon_configuration_refused_in_one_line(edit, names, paths, tmp_path, repo):
    edits = {k.replace("REPO", str(repo)): v.format(**paths) for k, v in edit.items()}
    cfg = daemon_config(tmp_path, repo, **edits)
    r = subprocess.run([str(daemon_binary()), "--config", cfg, "--lcm-url", "memq://",
                        "--duration", "0.05"], capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and cfg in lines[0], r.stderr
    for n in names:
        assert n.format(**paths) in lines[0], (n, lines[0])


def test_daemon_accepts_a_setpoint_within_the_limits(paths):
    # The refusals above are about the values, not the option: the paper's 0.3 rad step runs.
    r = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--duration", "0.05",
                        "--mode", "balance", "--setpoint", "-0.3,0.3,-0.3,-0.3,0.3,-0.3"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_daemon_refuses_a_trajectory_beyond_a_joint_limit(tmp_path):
    # A trajectory file is a stream of references: a row that puts a joint past its URDF
    # limit is refused at start (as a streamed joint_reference_t is), naming file, row and column.
    good = tmp_path / "short.csv"
    assert cli.main(["trajectory", "--preset", "short", "--output", str(good)]) == 0
    lines = good.read_text().splitlines()
    header_at = next(i for i, l in enumerate(lines) if l and not l.startswith("#"))
    cols = lines[header_at].split(",")
    row = header_at + 1 + 100
    f = lines[row].split(",")
    f[cols.index("q_RK")] = "2.5"   # the knee's upper limit is 1.92 rad
    lines[row] = ",".join(f)
    bad = tmp_path / "beyond.csv"
    bad.write_text("\n".join(lines) + "\n")
    r = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--duration", "0.05", "--mode", "walk",
                        "--trajectory", str(bad)], capture_output=True, text=True, timeout=60)
    out = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(out) == 1 and str(bad) in out[0] and f":{row + 1}:" in out[0] and "q_RK" in out[0] \
        and "limit" in out[0], r.stderr
