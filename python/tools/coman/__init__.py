"""COMAN compliant-humanoid control stack (Python side).

The formulas live in C++ (``coman._core``); this package loads models, orchestrates
tools and prints tables.  ``coman --help`` lists the command-line tools.
"""
from pathlib import Path

from ._core import ConfigError, ModelError, Models, load_config, load_urdf_summary  # noqa: F401

__all__ = ["ConfigError", "ModelError", "Models", "load_config", "load_urdf_summary",
           "data_path", "cmake_dir", "default_config", "load_models", "DRIVES"]

# The six sagittal drives in drive order (left ankle, knee, hip, right hip, knee, ankle): the
# order of every per-drive array, LCM message and file column.
DRIVES = ("LA", "LK", "LH", "RH", "RK", "RA")


PACKAGE_DIR = Path(__file__).resolve().parent


def data_path(*parts: str) -> Path:
    """A file of the robot's data installed with the package (config/, models/ under
    coman/data/; the LCM types' .lcm files are in coman/msgs/): found relative to the
    package, so an installed or copied package needs no source checkout."""
    return PACKAGE_DIR.joinpath("data", *parts)


def cmake_dir() -> Path:
    """The exported CMake package: `cmake -Dcoman_DIR=$(python -c 'import coman;
    print(coman.cmake_dir())')` and find_package(coman) give the target coman::core."""
    return PACKAGE_DIR / "lib" / "cmake" / "coman"


def default_config() -> Path:
    return data_path("config", "coman.yaml")


def load_models(config=None, damping_variant: str = "") -> Models:
    """The DS, LSS and RSS models from a config file (default: the installed config/coman.yaml)."""
    return Models.load(str(config or default_config()), damping_variant)
