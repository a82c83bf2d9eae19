# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The output folder of a run: checked before any work, marked while it is written.

Before a run writes anything:

- :func:`check_output_folder`: the folder (and every folder above it) is a
  folder, not a file (``-o report.md`` or ``-o report.md/sub`` used to end in
  a traceback);
- :func:`check_inputs_kept`: no file the run will write is one of its inputs
  (the case file, the MRI, CT, reference labels, the conductivity table):
  ``inputs.mri`` ``mri.nii.gz`` with output ``mri`` and ``-o .`` used to
  replace its own input.

While it writes, :class:`Manifest` keeps ``dbsplan-run.json`` in the folder:
written first (atomically) with ``"complete": false``, the case, the
DBSPlan version and the files it will write; rewritten at the end with
``"complete": true`` and every file written (size in bytes). A run killed or
failed half-way leaves ``"complete": false``; the next run in that folder
says so (a note in its report). A file in the folder that the manifest does
not list is not from the run it describes.
"""
import datetime
import json
import os
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Tuple

from . import __version__
from .case import Case
from .errors import DBSPlanError
from .files import write_text

#: The manifest's file name in the output folder.
MANIFEST = "dbsplan-run.json"
MANIFEST_FORMAT = "dbsplan-run"
MANIFEST_VERSION = 1

#: The files each output of a case writes (``{fmt}`` is its output_format).
OUTPUT_FILES = {
    "mri": ["mri.{fmt}"],
    "ct": ["ct.{fmt}"],
    "ct_in_mri": ["ct_in_mri.{fmt}"],
    "labels": ["labels.{fmt}"],
    "brain_mask": ["brain_mask.{fmt}"],
    "brain": ["brain.{fmt}"],
    "snapshot": ["snapshot.png"],
    "registration_check": ["registration_check.png"],
    "quadview": ["quadview.png"],
    "lead_labels": ["lead_labels.{fmt}"],
    "field": ["field_potential.{fmt}", "field_magnitude.{fmt}", "vta.{fmt}"],
    "fused": ["fused.png"],
    "mesh": ["mesh.mesh", "mesh.vtu", "mesh_quality.md", "mesh_quality.json", "mesh.png"],
}
#: Written by `dbsplan run` / `solve` besides the outputs.
REPORT = "report.md"


class OutputError(DBSPlanError, ValueError):
    """An output path that cannot or must not be written (a file where a
    folder is needed, an input that would be overwritten)."""


def planned_files(case: Case, outdir: Path) -> List[Path]:
    """Every file a run of `case` into `outdir` may write (report and manifest included)."""
    outdir = Path(outdir)
    names = [name.format(fmt=case.output_format)
             for output in case.outputs for name in OUTPUT_FILES.get(output, [])]
    return [outdir / name for name in names + [REPORT, MANIFEST]]


def check_output_folder(outdir) -> None:
    """Raises OutputError when `outdir` or a folder above it exists and is not
    a folder (then nothing could be written there)."""
    outdir = Path(outdir)
    for path in [outdir, *outdir.parents]:
        if path.exists() and not path.is_dir():
            if path == outdir:
                raise OutputError(f"output folder '{outdir}' is a file, not a folder")
            raise OutputError(f"output folder '{outdir}': '{path}' is a file, not a folder")
        if path.is_dir():
            return


def _same_file(a: Path, b: Path) -> bool:
    """True when `a` and `b` name the same file (links and hard links too)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def case_inputs(case: Case) -> List[Tuple[str, Path]]:
    """(key, path) of every file a case reads."""
    inputs = [("case file", case.path)]
    for key, path in (("inputs.mri", case.mri), ("inputs.ct", case.ct),
                      ("inputs.reference_labels", case.reference_labels),
                      ("field.conductivity", case.field_options.get("conductivity"))):
        if path is not None:
            inputs.append((key, Path(path)))
    return inputs


def check_not_inputs(outputs: Iterable[Path], inputs: Iterable[Tuple[str, Path]]) -> None:
    """Raises OutputError when an output path is one of the inputs."""
    inputs = list(inputs)
    for output in outputs:
        for key, path in inputs:
            if _same_file(Path(output), Path(path)):
                raise OutputError(f"output '{output}' is the input {key} '{path}': "
                                  "an input is never overwritten (choose another output "
                                  "folder or name)")


def check_inputs_kept(case: Case, outdir) -> None:
    """Raises OutputError when a run of `case` into `outdir` would write over one of its inputs."""
    check_not_inputs(planned_files(case, outdir), case_inputs(case))


def _now() -> str:
    return datetime.datetime.now().astimezone().isoformat(timespec="seconds")


def read_manifest(outdir) -> Optional[dict]:
    """The manifest of a folder, or None (no manifest, or one that is not ours)."""
    path = Path(outdir) / MANIFEST
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    return data if isinstance(data, dict) and data.get("format") == MANIFEST_FORMAT else None


class Manifest:
    """dbsplan-run.json of one run (see the module's doc)."""

    def __init__(self, case: Case, outdir, command: str = "run"):
        self.case = case
        self.outdir = Path(outdir)
        self.command = command
        self.path = self.outdir / MANIFEST
        self.data: Dict[str, object] = {}
        #: What the folder's previous manifest said, when that run did not complete.
        self.previous_incomplete: Optional[str] = None

    def begin(self) -> None:
        """Reads the folder's previous manifest, then writes this run's as incomplete."""
        previous = read_manifest(self.outdir)
        if previous is not None and previous.get("complete") is not True:
            self.previous_incomplete = (
                f"the previous run in this folder (case '{previous.get('case_name', '?')}', "
                f"started {previous.get('started', '?')}) did not complete: files this run "
                f"does not write may be left from it (only those listed in {MANIFEST} are "
                "from this run)")
        self.data = {
            "format": MANIFEST_FORMAT, "format_version": MANIFEST_VERSION,
            "complete": False, "command": self.command,
            "case": str(self.case.path), "case_name": self.case.name,
            "dbsplan_version": __version__, "pid": os.getpid(),
            "started": _now(), "finished": None,
            "outputs": list(self.case.outputs),
            "planned": [p.name for p in planned_files(self.case, self.outdir)],
            "written": {},
            "previous_run_incomplete": self.previous_incomplete is not None,
        }
        self._write()

    def complete(self, written: Dict[str, Path]) -> None:
        """Marks the run complete, listing every file written (name -> path)."""
        self.add(written, complete=True)

    def add(self, written: Dict[str, Path], complete: Optional[bool] = None) -> None:
        files = self.data.setdefault("written", {})
        for name, path in written.items():
            path = Path(path)
            try:
                size = path.stat().st_size
            except OSError:
                size = None
            files[name] = {"file": os.path.relpath(path, self.outdir), "bytes": size}
        if complete is not None:
            self.data["complete"] = complete
            self.data["finished"] = _now()
        self._write()

    def _write(self) -> None:
        try:
            write_text(json.dumps(self.data, indent=1) + "\n", self.path)
        except OSError as error:
            raise OutputError(f"cannot write '{self.path}': {error.strerror or error}") from None
