"""The exceptions indentdem raises. Every message names what is wrong, where, and what
is allowed.

- :class:`IndentdemError` — base class of all of them;
- :class:`ConfigError` — an invalid parameter or array (name, value, allowed range);
- :class:`OverlapError` — particles overlap each other or a wall when built (ids given);
- :class:`InstabilityError` — the run became unphysical (step, particle id, likely cause);
- :class:`CheckpointError` — a checkpoint cannot be written or read (corrupt, truncated,
  other format version).
"""

from indentdem._core import (
    CheckpointError,
    ConfigError,
    IndentdemError,
    InstabilityError,
    OverlapError,
)

__all__ = ["CheckpointError", "ConfigError", "IndentdemError", "InstabilityError", "OverlapError"]
