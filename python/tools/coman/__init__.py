"""COMAN compliant-humanoid control stack (Python side).

The formulas live in C++ (``coman._core``); this package loads models, orchestrates
tools and prints tables.  ``coman --help`` lists the command-line tools.
"""
from pathlib import Path

from ._core import ConfigError, ModelError, Models, load_config, load_urdf_summary  # noqa: F401

__all__ = ["ConfigError", "ModelError", "Models", "load_config", "load_urdf_summary",
           "default_config", "load_models", "DRIVES"]

# The six sagittal drives in drive order (left ankle, knee, hip, right hip, knee, ankle): the
# order of every per-drive array, LCM message and file column.
DRIVES = ("LA", "LK", "LH", "RH", "RK", "RA")


def repo_root() -> Path:
    """The source checkout this package was installed from (config/ and models/ live there)."""
    from ._paths import REPO_ROOT
    return Path(REPO_ROOT)


def data_path(*parts: str) -> Path:
    """A file of the robot's data (config/, models/, msgs/) that the tools read."""
    return repo_root().joinpath(*parts)


def default_config() -> Path:
    return repo_root() / "config" / "coman.yaml"


def load_models(config=None, damping_variant: str = "") -> Models:
    """The DS, LSS and RSS models from a config file (default: the repo's config/coman.yaml)."""
    return Models.load(str(config or default_config()), damping_variant)
