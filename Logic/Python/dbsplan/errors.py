# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The package's errors: one base class, one subclass per kind of failure, and
the observer that turns a VTK object's ErrorEvents into one-line messages.

Every error the package raises on purpose is a :class:`DBSPlanError`, so a
caller (the command line, a script) catches them all with one ``except`` and
shows ``str(error)``: one line that says what failed. Each subclass keeps the
built-in base it had before (ValueError for bad input, RuntimeError for a
failed computation), so ``except ValueError`` still catches a bad case file.
"""
from pathlib import Path
from typing import Optional

from vtkmodules.vtkCommonCore import vtkCommand
from vtkmodules.util.misc import calldata_type
from vtkmodules.util.vtkConstants import VTK_STRING


class DBSPlanError(Exception):
    """Base of every error of the dbsplan package; its str() is one line."""


class CaseError(DBSPlanError, ValueError):
    """A case file problem: `key` is the path of the offending entry."""

    def __init__(self, key: str, message: str, path: Optional[Path] = None):
        self.key = key
        self.path = path
        super().__init__(message)

    def __str__(self) -> str:
        where = f"{self.path}: " if self.path else ""
        return f"{where}{self.key}: {self.args[0]}"


class CatalogueError(DBSPlanError, ValueError):
    """A catalogue file breaks the rules of Resources/Electrodes/README.md."""


class LeadError(DBSPlanError, ValueError):
    """A case lead that vtkDBSLead refuses (model, contact, trajectory)."""


class ImageIOError(DBSPlanError, RuntimeError):
    """An image (or mesh) file that cannot be read or written."""


class PreprocessingError(DBSPlanError, RuntimeError):
    """A preprocessing step that failed (the message names the step)."""


class SkullStripError(DBSPlanError, RuntimeError):
    """vtkDBSSkullStrip found no brain (the message names the step and thresholds)."""


class MeshingError(DBSPlanError, RuntimeError):
    """vtkDBSTetraMesher or a mesh writer failed."""


class FieldError(DBSPlanError, RuntimeError):
    """A conductivity table, field option or field solve that failed."""


class RenderError(DBSPlanError, RuntimeError):
    """A picture that could not be rendered or written."""


class ReconstructionError(DBSPlanError, RuntimeError):
    """A post-operative CT whose leads could not be reconstructed (wrong units, no lead)."""


class PipelineError(DBSPlanError, RuntimeError):
    """A plan stage that failed; the message names the stage and the cause."""


class ErrorCatcher:
    """Collects the ErrorEvent and WarningEvent messages of a VTK object
    instead of letting VTK print them."""

    def __init__(self, obj):
        self.messages = []
        self.warnings = []
        #: The executive's own report of a failed request (a multi-line dump of
        #: the pipeline information): kept apart, never shown; the algorithm's
        #: message says what went wrong.
        self.pipeline_messages = []
        obj.AddObserver(vtkCommand.ErrorEvent, self._error)
        obj.AddObserver(vtkCommand.WarningEvent, self._warning)
        if hasattr(obj, "GetExecutive"):
            obj.GetExecutive().AddObserver(vtkCommand.ErrorEvent, self._pipeline_error)

    @calldata_type(VTK_STRING)
    def _error(self, obj, event, message=None):
        self.messages.append(str(message))

    @calldata_type(VTK_STRING)
    def _warning(self, obj, event, message=None):
        self.warnings.append(str(message))

    @calldata_type(VTK_STRING)
    def _pipeline_error(self, obj, event, message=None):
        self.pipeline_messages.append(str(message))


def last_line(messages) -> str:
    """The sentence of the last VTK message that says what went wrong.

    VTK prefixes its messages with "ERROR: In file, line N\\nClass (0x..): ";
    only the text after that is kept."""
    text = messages[-1].strip().splitlines()[-1]
    return text.split("): ", 1)[-1]
