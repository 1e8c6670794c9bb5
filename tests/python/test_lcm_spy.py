"""coman_msgs.jar and lcm-spy: `coman spy --check` (headless) finds every type in lcm-spy's
type database and decodes Python-encoded messages in Java to the same values; Debian's
lcm-spy starts with the environment `coman spy` gives it."""
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from coman import cli, lcm_io, spy

pytestmark = pytest.mark.skipif(shutil.which("java") is None, reason="no Java")


def test_jars_are_installed_in_the_package():
    jar = spy.msgs_jar()
    assert jar.parent == Path(spy.__file__).resolve().parent / "share"
    names = set(zipfile.ZipFile(jar).namelist())
    for t in lcm_io.message_types():
        assert f"coman/{t}.class" in names
    assert "coman/tools/LcmSpyCheck.class" in zipfile.ZipFile(spy.check_jar()).namelist()


def test_spy_check_passes(capsys):
    assert cli.main(["spy", "--check"]) == 0
    out = capsys.readouterr().out
    types = sorted(lcm_io.message_types())
    assert len(types) >= 8 and f"all {len(types)} types" in out
    for t in types:
        line = next(ln for ln in out.splitlines() if ln.strip().startswith(t))
        assert "same values" in line and " yes " in line


def test_spy_check_fails_without_our_classes(tmp_path, monkeypatch, capsys):
    empty = tmp_path / "empty.jar"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("META-INF/MANIFEST.MF", "Manifest-Version: 1.0\n")
    monkeypatch.setenv("COMAN_MSGS_JAR", str(empty))
    assert spy.check() == 1
    out = capsys.readouterr().out
    assert "not found by lcm-spy's type database" in out


def test_spy_check_without_jar(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COMAN_MSGS_JAR", str(tmp_path / "missing.jar"))
    assert spy.check() == 2


def test_spy_environment_and_command(capsys):
    assert cli.main(["spy", "--print-env"]) == 0
    out = capsys.readouterr().out
    cp = next(ln for ln in out.splitlines() if ln.startswith("CLASSPATH=")).split("=", 1)[1].split(":")
    assert cp[0] == "/usr/share/java/lcm.jar" and cp[1] == str(spy.msgs_jar())
    assert "--lcm-url=udpm://239.255.76.67:7667?ttl=0" in out      # config/daemon.yaml
    assert cli.main(["spy", "--print-env", "--lcm-url", "memq://"]) == 0
    assert "/usr/bin/lcm-spy --lcm-url=memq://" in capsys.readouterr().out


@pytest.mark.skipif(not Path(spy.DEBIAN_LCM_SPY).is_file(), reason="no Debian lcm-spy")
def test_debian_lcm_spy_starts_with_our_environment():
    # Debian 12's wrapper passes -Xincgc, which Java 17 refuses; spy_env() works round it.
    # --help makes Spy print its usage and exit before opening a window.
    cmd = spy.spy_command("memq://", ["--help"])
    env = spy.spy_env()
    env.pop("DISPLAY", None)
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)
    assert "Unrecognized option" not in r.stderr
    assert "usage: lcm-spy" in r.stdout + r.stderr, r.stderr


def test_scripts_lcm_spy_print_env(repo):
    env = dict(os.environ, COMAN_VENV=str(Path(sys.executable).parent.parent), COMAN_SKIP_SETUP="1")
    r = subprocess.run([str(repo / "scripts" / "lcm-spy"), "--print-env"], env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "coman_msgs.jar" in r.stdout and "--lcm-url=udpm://239.255.76.67:7667?ttl=0" in r.stdout
