import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def config_path():
    return REPO / "config" / "coman.yaml"


@pytest.fixture(scope="session")
def urdf_path():
    return REPO / "models" / "coman_sagittal.urdf"


@pytest.fixture(scope="session")
def models(config_path):
    import coman
    return coman.load_models(config_path)
