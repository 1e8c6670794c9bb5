"""Command-line options shared by the model-based tools."""
from .cli_types import existing_file


def add_model_arguments(p):
    """--config and --damping-variant: which robot configuration and motor damping."""
    p.add_argument("--config", type=existing_file,
                   help="robot configuration (default config/coman.yaml)")
    p.add_argument("--damping-variant", default="",
                   help="actuator damping variant (default: the config's damping_variant)")
