"""The exception hierarchy of fetch-tidy: one root, one subclass per kind of failure."""

from __future__ import annotations


class FetchTidyError(Exception):
    """Root of every error fetch-tidy raises on purpose."""


class ConfigError(FetchTidyError, ValueError):
    """A configuration value is outside what is allowed; the message says what is."""


class ObjectSetError(FetchTidyError):
    """An object set or YCB folder cannot be used (missing, malformed, unknown object)."""


class UnknownNameError(FetchTidyError, KeyError):
    """A name (object, camera, joint) is not one of the known ones."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable.
        return str(self.args[0]) if self.args else ""


class InvalidActionError(FetchTidyError, ValueError):
    """An action holds NaN or infinity, or has the wrong shape."""


class InvalidGoalError(FetchTidyError, ValueError):
    """A goal vector given to the reward holds NaN or infinity, is not numbers, or has the wrong shape."""


class SceneError(FetchTidyError):
    """A scene could not be built or sampled (e.g. objects do not fit on the table)."""


class DownloadError(FetchTidyError):
    """Downloading or unpacking YCB files failed."""


class WorkerDiedError(FetchTidyError):
    """A worker process ended without a result (killed, or crashed in native code); finished results are kept."""


class StateFileError(FetchTidyError):
    """A file a job wrote for later (manifest, settings, results, shard) is damaged; the message says what to do."""


class WeightsError(ConfigError):
    """A weights or checkpoint file cannot be used (damaged, not fetch-tidy's, unsafe, or holding NaN or inf)."""


class UnknownSettingError(ConfigError, TypeError):
    """A keyword is not a setting; a ``TypeError`` too, as Python raises for an unexpected keyword argument."""
