"""The repository stands alone and the package can move (issue 14):

- no tracked file points at reading material outside the repository (the parameter
  sources are in docs/parameters.md, in the project's own words);
- the installed package finds its config and models relative to itself (package data),
  names no source folder, and a copy of it elsewhere works: tools, daemon, and the
  exported CMake package (find_package(coman)) that a program outside builds against;
- the wheel's own build configuration needs neither GoogleTest nor Google Benchmark;
- scripts/setup does not rebuild a copied checkout (the build is keyed on content)."""
import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import coman

REPO = Path(__file__).resolve().parents[2]
PACKAGE = Path(coman.__file__).resolve().parent
OUTSIDE = ["../" + "shared", "shared" + "/architecture", "coman-" + "parameters.md"]


def test_no_tracked_file_points_outside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.split()
    assert len(files) > 100
    hits = []
    for f in files:
        p = REPO / f
        try:
            text = p.read_text(errors="ignore")
        except (IsADirectoryError, FileNotFoundError):
            continue
        hits += [f"{f}: {s}" for s in OUTSIDE if s in text]
    assert hits == []


def test_the_installed_package_names_no_source_folder():
    # The source checkout's folders (the virtual environment may live inside the checkout,
    # so the checkout's own path is not a needle; compiled bytecode names where it was
    # installed and is left out).
    needles = [str(REPO / d).encode() for d in ("config", "models", "msgs", "cpp", "python", "build")]
    hits = [f"{p.relative_to(PACKAGE)}: {n.decode()}" for p in PACKAGE.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts for n in needles if n in p.read_bytes()]
    assert hits == []
    assert not (PACKAGE / "_paths.py").exists() and not hasattr(coman, "repo_root")
    assert coman.data_path("config", "coman.yaml").is_file()
    assert coman.data_path().is_relative_to(PACKAGE)


@pytest.fixture(scope="module")
def moved(tmp_path_factory):
    """The installed package copied to another folder (as a relocated installation)."""
    site = tmp_path_factory.mktemp("elsewhere")
    shutil.copytree(PACKAGE, site / "coman", ignore=shutil.ignore_patterns("__pycache__"), symlinks=True)
    return site


def _in(site, code):
    """Runs Python code with the moved package first on the path, from an unrelated folder."""
    r = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(site)!r}); {code}"],
                       cwd=site, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_a_moved_package_finds_its_data_and_runs_the_daemon(moved):
    out = json.loads(_in(moved, "import json, coman; from coman.daemon_proc import daemon_binary; "
                                "print(json.dumps({'module': coman.__file__, "
                                "'config': str(coman.data_path('config', 'coman.yaml')), "
                                "'mass': coman.load_models().model('DS').total_mass, "
                                "'daemon': str(daemon_binary())}))"))
    for k in ("module", "config", "daemon"):
        assert Path(out[k]).is_relative_to(moved), (k, out[k])
    assert out["mass"] == pytest.approx(coman.load_models().model("DS").total_mass, rel=1e-15)
    # The daemon's default configuration is the one beside it (no --config).
    r = subprocess.run([out["daemon"], "--lcm-url", "memq://", "--mode", "hold", "--duration", "0.2"],
                       cwd=moved, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "stopped after" in r.stderr


def test_a_program_builds_against_the_exported_cmake_package(moved, tmp_path):
    """tests/cmake_consumer: find_package(coman) and coman::core from the moved package."""
    cmake_dir = moved / "coman" / coman.cmake_dir().relative_to(PACKAGE)
    assert (cmake_dir / "comanConfig.cmake").is_file()
    build = tmp_path / "build"
    for cmd in (["cmake", "-S", str(REPO / "tests" / "cmake_consumer"), "-B", str(build),
                 f"-Dcoman_DIR={cmake_dir}", "-DCMAKE_BUILD_TYPE=Release"],
                ["cmake", "--build", str(build), "-j2"]):
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    r = subprocess.run([str(build / "robot_mass"), str(moved / "coman" / "data" / "config" / "coman.yaml")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert float(r.stdout) == pytest.approx(coman.load_models().model("DS").total_mass, rel=1e-15)


def test_the_wheel_build_needs_neither_googletest_nor_benchmark(tmp_path):
    """The wheel's CMake definitions (python/pyproject.toml) configure with GoogleTest and
    Google Benchmark made unfindable."""
    defines = tomllib.loads((REPO / "python" / "pyproject.toml").read_text())["tool"]["scikit-build"]["cmake"]["define"]
    assert defines["COMAN_BUILD_TESTS"] == "OFF" and defines["COMAN_BUILD_BENCH"] == "OFF"
    r = subprocess.run(["cmake", "-S", str(REPO), "-B", str(tmp_path / "b"), f"-DPython_EXECUTABLE={sys.executable}",
                        "-DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON", "-DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON",
                        *[f"-D{k}={v}" for k, v in defines.items()]],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]


def test_setup_does_not_rebuild_a_copied_checkout(tmp_path):
    """The sources copied to another folder (with scripts/): `scripts/setup --check` against
    this virtual environment finds nothing to do there, as it does here."""
    env = dict(os.environ, COMAN_VENV=sys.prefix)
    env.pop("COMAN_BUILD_DIR", None)
    here = subprocess.run([str(REPO / "scripts" / "setup"), "--check"], capture_output=True, text=True, env=env)
    assert here.returncode == 0, ("this checkout is not set up as this environment builds it (run "
                                  "scripts/setup with the same CI setting): " + here.stderr)
    copy = tmp_path / "copied checkout"
    for p in ("CMakeLists.txt", "cmake", "cpp", "python", "bench", "tests/cpp", "msgs", "config", "models", "scripts"):
        src = REPO / p
        if src.is_dir():
            shutil.copytree(src, copy / p, ignore=shutil.ignore_patterns("__pycache__"))
        elif src.exists():
            (copy / p).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, copy / p)
    r = subprocess.run([str(copy / "scripts" / "setup"), "--check"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "up to date" in r.stderr, r.stderr
    assert not (copy / "build").exists()
