"""Error hierarchy of the TOP stack.

Every error names the thing, the bad value and, where there is a closed set, the valid
options, so that a user can fix the input without reading the source.
"""

from __future__ import annotations

from collections.abc import Iterable


class TopError(Exception):
    """Base class of all errors raised by the TOP stack."""


class ConfigError(TopError, ValueError):
    """A configuration value is unknown, missing, of the wrong type or out of range."""


class InvalidInputError(TopError, ValueError):
    """A message or array handed to a core function is malformed (NaN, length, names)."""


class ModelMetadataError(TopError):
    """An exported policy's metadata does not match the robot or the node using it."""


class ModelFileError(TopError):
    """A model file is missing, unreadable or not what its name says."""


class ModelIntegrityError(ModelFileError, ModelMetadataError):
    """A model file does not hash to its metadata, or a metadata file is not a JSON object: the
    file and its metadata no longer belong together (both a file and a metadata error)."""


class BagError(TopError):
    """A rosbag2 file is missing, truncated, corrupted or holds the wrong content."""


class UnknownNameError(TopError, KeyError):
    """A name (joint, body, site, option) does not exist. Lists the valid names."""

    def __init__(self, kind: str, name: object, valid: Iterable[str]):
        self.kind = kind
        self.name = name
        self.valid = list(valid)
        super().__init__(f"{kind} {name!r} does not exist. Available: {self.valid}")

    def __str__(self) -> str:  # KeyError would repr() the message
        return self.args[0]
