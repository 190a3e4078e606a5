# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Errors raised by ride7dof_ros.

Every error the package raises on purpose derives from :class:`Ride7dofError`, so a caller
(the CLI, the node) can turn it into one clear line and an exit code.
"""


class Ride7dofError(Exception):
    """Base class of every error raised on purpose by ride7dof_ros."""


class ParameterError(Ride7dofError, ValueError):
    """A vehicle, sensor, simulation or node parameter has an invalid value."""


class ScenarioError(Ride7dofError, ValueError):
    """A scenario name, file or road description cannot be used."""


class RecordingError(Ride7dofError):
    """A recording cannot be read, written or is not of the expected layout."""


class DiagnosisError(Ride7dofError):
    """The gap diagnosis cannot run on the given inputs."""


class ModelFileError(Ride7dofError, ValueError):
    """A model file (``model.yaml``, INTERFACE.md "Model file") cannot be read, written or run."""


class ImportDataError(Ride7dofError, ValueError):
    """A measured file or an import map (``ride7dof import``) cannot be turned into a recording."""


class StudyError(Ride7dofError, ValueError):
    """A study (``ride7dof sweep``) or a fleet (``ride7dof fleet``) file cannot be run."""


class MissingExtraError(Ride7dofError, ImportError):
    """An optional dependency (a ``pip install ride7dof_ros[extra]`` extra) is not installed."""


def missing_extra(module: str, extra: str, purpose: str) -> MissingExtraError:
    """
    Return the one-line error for an optional dependency that is not installed.

    Parameters
    ----------
    module : str
        The module that failed to import, e.g. ``'mujoco'``.
    extra : str
        The ``extras_require`` key of setup.py that installs it (docs/packaging.md).
    purpose : str
        What needs it, e.g. ``'the mujoco engine'``.

    Returns
    -------
    MissingExtraError
        To be raised ``from`` the ``ModuleNotFoundError``.
    """
    return MissingExtraError(
        f'{purpose} needs {module!r}, which is not installed: pip install '
        f"'ride7dof_ros[{extra}]' (the {extra!r} extra, docs/packaging.md)")
