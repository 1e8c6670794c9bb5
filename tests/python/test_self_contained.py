"""The repository stands alone: no tracked file points at reading material outside it (the
parameter sources are in docs/parameters.md, in the project's own words)."""
import subprocess

from coman import repo_root

OUTSIDE = ["../" + "shared", "shared" + "/architecture", "coman-" + "parameters.md"]


def test_no_tracked_file_points_outside_the_repository():
    root = repo_root()
    files = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True,
                           check=True).stdout.split()
    assert len(files) > 100
    hits = []
    for f in files:
        p = root / f
        try:
            text = p.read_text(errors="ignore")
        except (IsADirectoryError, FileNotFoundError):
            continue
        hits += [f"{f}: {s}" for s in OUTSIDE if s in text]
    assert hits == []
