"""The exceptions indentdem raises. Every message names what is wrong, where, and what
is allowed.

- :class:`IndentdemError` — base class of all of them;
- :class:`ConfigError` — an invalid parameter or array (name, value, allowed range);
- :class:`OverlapError` — particles overlap each other or a wall when built (ids given);
- :class:`InstabilityError` — the run became unphysical (step, particle id, likely cause);
- :class:`CheckpointError` — a checkpoint cannot be written or read (corrupt, truncated,
  other format version);
- :class:`OutputError` — a results file cannot be written (earlier files are intact);
- :class:`StudyError` — a stage cannot reach its event (e.g. the bed does not come to
  rest in the allowed time), or a results folder does not match its configuration.
"""

from indentdem._core import (
    CheckpointError,
    ConfigError,
    IndentdemError,
    InstabilityError,
    OverlapError,
)



class OutputError(IndentdemError):
    """A results file could not be written; the files written before are intact."""


class StudyError(IndentdemError):
    """A protocol stage could not reach its event, or a results folder is inconsistent."""


__all__ = [
    "CheckpointError", "ConfigError", "IndentdemError", "InstabilityError", "OutputError", "OverlapError",
    "StudyError",
]
