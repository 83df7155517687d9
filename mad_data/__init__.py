"""mad-data: turn a naturalistic driving study into demonstrations for LLM driver agents,
and score what those agents do on the study's own metrics."""

__version__ = "0.1.0"

from mad_data.errors import ConfigError, InputError  # noqa: E402
from mad_data.memory import load_demonstrations  # noqa: E402

__all__ = ["__version__", "InputError", "ConfigError", "load_demonstrations"]
