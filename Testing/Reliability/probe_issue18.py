# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Re-probe of the 17 numbered defects of issue 18, the way they were found:
each case in its own process, under a 4 GiB address-space limit
(``prlimit --as``, no core files) and a timeout, through the user's path
(``python -m dbsplan info/validate/run/solve/mesh/render/strip``, or a
few lines of Python for the C++ classes that have no command: the Medit
reader, the diffusion filter).

A case passes when the outcome is the one the issue asks for: a refusal is
exit code 2 with exactly one non-empty stderr line, no ``Traceback``, holding
the expected words (the file, key or value); a valid input gives exit 0
and the correct result. A crash (a signal, rc 134/139), a hang (the timeout)
or anything else fails. Prints, and writes with ``-o``, a Markdown table
(Documentation/Reliability.md holds the last one) and exits 1 if any case
failed.

Run (a long check, about 2-4 minutes on the shared 2-core machine; not
in ctest):  ./dbsplan python Testing/Reliability/probe_issue18.py [-o TABLE.md] [-k WORD]
"""
import argparse
import gzip
import hashlib
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, List, Optional, Sequence

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "Python"))

import numpy as np  # noqa: E402

# The input writers of the malformed-input tests (one place for each format),
# their Medit reading child and its address-space limit.
from test_malformed_inputs import (BASE, HEADER, IDENTITY_SFORM, LIMIT, MEDIT_SCRIPT,  # noqa: E402
                                   TETRA, nifti1, nifti2, nrrd)

TIMEOUT = 180          # seconds per process; every case here takes seconds
PYTHON = sys.executable


# Item 16: the diffusion filter's setters and its output after a failure.
DIFFUSION = r"""
import sys, numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk
from dbsplan.vtkDBSFilters import vtkDBSAnisotropicDiffusion
from dbsplan.errors import ErrorCatcher, last_line
from dbsplan import imageio
f = vtkDBSAnisotropicDiffusion()
catcher = ErrorCatcher(f)
what = sys.argv[1]
if what == "time_step":
    before = f.GetTimeStep(); f.SetTimeStep(1e9); after = f.GetTimeStep()
elif what == "conductance":
    before = f.GetConductance(); f.SetConductance(-5); after = f.GetConductance()
else:
    image = imageio.vtkImageData(); image.SetDimensions(8, 8, 8)
    values = np.ones(512, np.float32); values[100] = np.nan
    image.GetPointData().SetScalars(numpy_to_vtk(values, deep=True))
    f.SetInputData(image); f.Update()
    out = f.GetOutput()
    before, after = 512, out.GetNumberOfPoints() if out.GetPointData().GetScalars() else 0
if not catcher.messages:
    print(f"no error; value {before} -> {after}"); sys.exit(0)
print(f"error: {last_line(catcher.messages)} (value {before} -> {after})", file=sys.stderr)
sys.exit(2 if (what == "nan" and after == 0) or (what != "nan" and before == after) else 3)
"""


@dataclass
class Outcome:
    rc: Optional[int]          # None: killed by the timeout
    stdout: str
    stderr: str
    seconds: float

    @property
    def lines(self) -> List[str]:
        return [line for line in self.stderr.splitlines() if line.strip()]


@dataclass
class Case:
    item: int
    what: str
    run: Callable[[Path], "Verdict"]


@dataclass
class Verdict:
    ok: bool
    outcome: Outcome
    note: str = ""


def _limit():
    import resource
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def child(argv: Sequence[str], cwd: Path, limit: int = LIMIT, timeout: float = TIMEOUT,
          kill_after: Optional[float] = None) -> Outcome:
    """One process under `prlimit --as=LIMIT`; killed (SIGKILL) after
    `kill_after` seconds if given (item 11), else after the timeout."""
    command = ["prlimit", f"--as={limit}", "--core=0", "--", *map(str, argv)]
    start = time.monotonic()
    process = subprocess.Popen(command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, errors="replace", preexec_fn=_limit)
    try:
        out, err = process.communicate(timeout=kill_after if kill_after else timeout)
        rc = process.returncode
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGKILL)
        out, err = process.communicate()
        rc = None if kill_after is None else process.returncode
    return Outcome(rc, out, err, time.monotonic() - start)


def dbsplan(*args, cwd: Path, **kw) -> Outcome:
    return child([PYTHON, "-m", "dbsplan", *args], cwd, **kw)


def refused(outcome: Outcome, *words, note="") -> Verdict:
    """Exit 2, one stderr line, no traceback, holding every word."""
    lines = outcome.lines
    ok = (outcome.rc == 2 and len(lines) == 1 and "Traceback" not in outcome.stderr
          and all(str(w).lower() in lines[0].lower() for w in words))
    return Verdict(ok, outcome, note)


def succeeded(outcome: Outcome, *words, note="") -> Verdict:
    """Exit 0 with every word in the output; the note shows the lines holding them."""
    text = outcome.stdout + outcome.stderr
    ok = outcome.rc == 0 and all(str(w) in text for w in words)
    shown = [line.strip() for line in text.splitlines() if any(str(w) in line for w in words)]
    return Verdict(ok, outcome, note or "read: " + "; ".join(dict.fromkeys(shown)))


# -- inputs -------------------------------------------------------------------

def small_case(**changes) -> dict:
    """The phantom case of the tests (40^3 voxels of 5.5 mm)."""
    case = {"version": 1, "name": "probe",
            "inputs": {"phantom": {"dimensions": [40, 40, 40], "spacing": [5.5, 5.5, 5.5], "seed": 3}},
            "leads": [{"name": "right", "model": "Medtronic 3389", "target": [12, -3, -4],
                       "entry": [35, 25, 62],
                       "contacts": [{"index": 2, "state": "cathode", "amplitude": -3.0}]}],
            "outputs": ["mri", "labels"]}
    case.update(changes)
    return case


FAST_FIELD = {"ground_radius": 8.0, "brain_cell_size": 2.0, "error_estimate": False}


def write_json(folder: Path, name: str, data) -> Path:
    path = folder / name
    path.write_text(json.dumps(data))
    return path


def write_mri(path: Path, size=20, spacing=4.0, values=None, origin=None):
    """A float image (the phantom's MRI, or given values) as NIfTI."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from dbsplan import imageio
    from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource
    if values is None:
        source = vtkDBSHeadPhantomSource()
        source.SetDimensions(size, size, size)
        source.SetSpacing(spacing, spacing, spacing)
        source.Update()
        image = imageio.vtkImageData()
        image.DeepCopy(source.GetMRIOutput())
        if origin is not None:
            image.SetOrigin(*origin)
    else:
        image = imageio.vtkImageData()
        image.SetDimensions(size, size, size)
        image.SetSpacing(spacing, spacing, spacing)
        image.SetOrigin(*(origin or (0, 0, 0)))
        image.GetPointData().SetScalars(numpy_to_vtk(np.asarray(values, np.float32).ravel(), deep=True))
    imageio.write_image(image, path)
    return path


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# -- the cases, by item ---------------------------------------------------------
CASES: List[Case] = []


def case(item: int, what: str):
    def register(function):
        CASES.append(Case(item, what, function))
        return function
    return register


def info_refused(item, what, make, *words):
    case(item, what)(lambda d: refused(dbsplan("info", make(d), cwd=d), *words))


def medit_case(item, what, text, *words, reads=None):
    def run(d):
        path = d / "probe.mesh"
        path.write_bytes(text.encode())
        outcome = child([PYTHON, "-c", MEDIT_SCRIPT, path], d)
        if reads is not None:
            return Verdict(outcome.rc == 0 and outcome.stdout.split() == reads, outcome,
                           f"read: {outcome.stdout.strip()} (cells, points)")
        return refused(outcome, "probe.mesh", *words)
    case(item, what)(run)


# 1: unknown NIfTI datatype, through every command that reads it
for command in ("info", "strip", "validate", "run"):
    def _dt(d, command=command):
        image = nifti1(d / "dt.nii", datatype=9999)
        if command == "info":
            return refused(dbsplan("info", image, cwd=d), "dt.nii", "datatype", "9999")
        if command == "strip":
            return refused(dbsplan("strip", image, "-o", d / "mask.nii.gz", cwd=d), "dt.nii", "9999")
        c = write_json(d, "c.json", small_case(inputs={"mri": "dt.nii"}, outputs=["mri"]))
        args = ("validate", c) if command == "validate" else ("run", c, "-o", d / "out", "-q")
        return refused(dbsplan(*args, cwd=d), "inputs.mri", "9999")
    case(1, f"NIfTI datatype 9999: `{command}`")(_dt)

# 2: sizes beyond the file
info_refused(2, "NIfTI-1 4096³ in a 1 KB file",
             lambda d: nifti1(d / "big.nii", dim=(3, 4096, 4096, 4096, 1, 1, 1, 1), data=bytes(600)),
             "big.nii", "4096")
info_refused(2, "NIfTI-2 100000³",
             lambda d: nifti2(d / "big2.nii", (3, 100000, 100000, 100000, 1, 1, 1, 1), data=bytes(400)),
             "big2.nii", "100000")


def _big_vti(d):
    path = d / "big.vti"
    path.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian">\n'
        '<ImageData WholeExtent="0 99999 0 99999 0 99999" Origin="0 0 0" Spacing="1 1 1">\n'
        '<Piece Extent="0 99999 0 99999 0 99999"><PointData Scalars="s">\n'
        '<DataArray type="Float32" Name="s" format="ascii">0 1 2 3</DataArray>\n'
        '</PointData></Piece></ImageData></VTKFile>\n')
    return path


info_refused(2, "VTI WholeExtent 0..99999", _big_vti, "big.vti", "99999")

# 3: NRRD numbers
for key, value, words in (("spacings", "abc 1 1", ("spacings", "abc")),
                          ("spacings", "1e400 1 1", ("spacings", "1e400")),
                          ("sizes", "4096 4096 4096", ("4096",))):
    info_refused(3, f"NRRD `{key}: {value}`",
                 lambda d, key=key, value=value: nrrd(d / "h.nrrd", dict(BASE, **{key: value}), bytes(8)),
                 "h.nrrd", *words)
for sizes, word in (("-3 8 8 8", "-3"), ("2000000000 8 8 8", "2000000000")):
    info_refused(3, f"NRRD 4-D `sizes: {sizes}`",
                 lambda d, sizes=sizes: nrrd(d / "c.nrrd", dict(BASE, dimension=4, sizes=sizes), bytes(512)),
                 "c.nrrd", "sizes", word)

# 4: Medit tokens and counts
medit_case(4, "Medit: form feed and vertical tab as separators (valid file)",
           TETRA.replace("\n0 1 0", "\f0\v1 0") + "End\n", reads=["1", "4"])
medit_case(4, "Medit: form feed before a count", HEADER + "Vertices\n\f4\n", "line 3")
medit_case(4, "Medit: `Vertices 6148914691236517206` (3 × count overflows)",
           HEADER + "Vertices 6148914691236517206\n0 0 0 1\n", "6148914691236517206")
medit_case(4, "Medit: `Vertices 1000000000` in 60 bytes", HEADER + "Vertices 1000000000\n0 0 0 1\n", "1000000000")
medit_case(4, "Medit: `# label 1000000000000 x`", TETRA + "# label 1000000000000 x\nEnd\n",
           "label", "1000000000000")

# 5: mesh criteria that would not end
for key, value, text in (("facet_size", 1e-6, "below"), ("facet_distance", 1e-6, "below"),
                         ("cell_radius_edge_ratio", 0.5, "out of range"),
                         ("facet_angle", 90, "out of range")):
    def _mesh(d, key=key, value=value, text=text):
        c = write_json(d, "c.json", small_case(meshing={key: value}, outputs=["mesh"]))
        return refused(dbsplan("mesh", c, "-o", d / "out", "-q", cwd=d), f"meshing.{key}", text)
    case(5, f"`mesh` with {key} {value:g}")(_mesh)

# 6: diffusion sub-steps
def _diffusion(d):
    c = write_json(d, "c.json", small_case(preprocessing={"mri": [
        {"filter": "anisotropic_diffusion", "time_step": 1e6, "stability": "split"}]}))
    return refused(dbsplan("run", c, "-o", d / "out", "-q", cwd=d, timeout=60),
                   "preprocessing.mri[0].time_step", "more than")


case(6, "`run`: anisotropic_diffusion time_step 1e6, split")(_diffusion)

# 7: render --size
for size in (("20000", "20000"), ("0", "0")):
    def _render(d, size=size):
        c = write_json(d, "c.json", small_case())
        return refused(dbsplan("render", c, "-o", d / "out", "--size", *size, cwd=d), "out of range [64, 4096]")
    case(7, f"`render --size {' '.join(size)}`")(_render)

# 8: tracebacks
def _o_file(d, below=False):
    c = write_json(d, "c.json", small_case())
    taken = d / "taken"
    taken.write_text("x")
    v = refused(dbsplan("run", c, "-o", taken / "below" if below else taken, cwd=d), "taken", "is a file")
    v.ok = v.ok and taken.read_text() == "x"
    return v


case(8, "`run -o FILE`")(_o_file)
case(8, "`run -o FILE/below`")(lambda d: _o_file(d, True))


def _deep(d):
    (d / "deep.json").write_text("[" * 5000 + "]" * 5000)
    return refused(dbsplan("validate", d / "deep.json", cwd=d), "deep.json", "nested too deeply")


def _digits(d):
    (d / "digits.json").write_text('{"version": ' + "1" * 5000 + "}")
    return refused(dbsplan("validate", d / "digits.json", cwd=d), "digits.json", "5000 digits")


case(8, "JSON nested 5000 deep")(_deep)
case(8, "a 5000-digit number")(_digits)


def _dim_zero(d):
    write_mri(d / "mri.nii.gz")
    labels = write_mri(d / "labels.nii")
    data = bytearray(labels.read_bytes())
    data[42:44] = struct.pack("<h", 0)
    labels.write_bytes(bytes(data))
    c = write_json(d, "c.json", small_case(inputs={"mri": "mri.nii.gz", "reference_labels": "labels.nii"}))
    v = refused(dbsplan("run", c, "-o", d / "out", "-q", cwd=d), "inputs.reference_labels", "dim[1]")
    v.ok = v.ok and not (d / "out").exists()
    v.note = "nothing written" if not (d / "out").exists() else "out/ written"
    return v


case(8, "`run` with a label image of dim[1] = 0")(_dim_zero)

# 9: NRRD data file outside the header's folder
for target in ("../outside.raw", "/etc/passwd"):
    def _escape(d, target=target):
        (d / "outside.raw").write_bytes(bytes(8))
        (d / "case").mkdir()
        header = nrrd(d / "case" / "h.nhdr", dict(BASE, **{"data file": target}))
        return refused(dbsplan("info", header, cwd=d), "h.nhdr", "data file", target)
    case(9, f"NRRD `data file: {target}`")(_escape)


def _bare(d):
    (d / "d.raw").write_bytes(bytes(8))
    nrrd(d / "d.nhdr", dict(BASE, **{"data file": "d.raw"}))
    return succeeded(dbsplan("info", "d.nhdr", cwd=d), "2 x 2 x 2")


case(9, "detached NRRD opened by a bare name in its folder (valid)")(_bare)

# 10: outputs over inputs
def _over_input(d):
    mri = write_mri(d / "mri.nii.gz")
    before = digest(mri)
    c = write_json(d, "c.json", small_case(inputs={"mri": "mri.nii.gz"}, outputs=["mri"]))
    v = refused(dbsplan("run", c, "-o", ".", cwd=d), "is the input inputs.mri")
    v.ok = v.ok and digest(mri) == before
    return v


def _strip_over(d):
    t1 = write_mri(d / "t1.nii.gz")
    before = digest(t1)
    v = refused(dbsplan("strip", t1, "-o", t1, cwd=d), "is the input IN")
    v.ok = v.ok and digest(t1) == before
    return v


def _dotdot(d):
    c = write_json(d, "c.json", small_case(name=".."))
    return refused(dbsplan("run", c, "-q", cwd=d), "name", "not only dots")


case(10, "input mri.nii.gz, output `mri`, `-o .`")(_over_input)
case(10, "`strip t1.nii.gz -o t1.nii.gz`")(_strip_over)
case(10, '`"name": ".."`')(_dotdot)

# 11: a run killed half-way
def _killed(d):
    out = d / "out"
    slow = write_json(d, "slow.json", small_case(outputs=["field", "mesh"], field=FAST_FIELD))
    # killed once the manifest is down and work has started
    killed = dbsplan("run", slow, "-o", out, "-q", cwd=d, kill_after=6.0)
    manifest = json.loads((out / "dbsplan-run.json").read_text()) if (out / "dbsplan-run.json").exists() else {}
    fast = write_json(d, "fast.json", small_case(outputs=["mri"]))
    rerun = dbsplan("run", fast, "-o", out, "-q", cwd=d)
    report = (out / "report.md").read_text() if (out / "report.md").exists() else ""
    ok = (killed.rc == -signal.SIGKILL and manifest.get("complete") is False and rerun.rc == 0
          and "did not complete" in report)
    note = (f"killed run: manifest complete={manifest.get('complete')}; rerun rc {rerun.rc}, "
            f"report {'says' if 'did not complete' in report else 'does not say'} the previous run did not complete")
    return Verdict(ok, killed, note)


case(11, "`run` SIGKILLed after 6 s in a folder, then a rerun")(_killed)

# 12: NRRD sizes that wrap or are empty
info_refused(12, "NRRD `sizes: 1073741824 ×3` (uchar)",
             lambda d: nrrd(d / "h.nrrd", dict(BASE, sizes="1073741824 1073741824 1073741824"), bytes(8)),
             "h.nrrd", "sizes", "1073741824")
info_refused(12, "NRRD 4-D `sizes: 0 8 8 8`",
             lambda d: nrrd(d / "c.nrrd", dict(BASE, dimension=4, sizes="0 8 8 8"), bytes(512)),
             "c.nrrd", "sizes", "0")

# 13: field sanity
def _far_lead(d):
    c = write_json(d, "c.json", small_case(
        outputs=["field"], field=FAST_FIELD,
        leads=[{"name": "far", "model": "Medtronic 3389", "target": [900, 900, 900], "entry": [900, 900, 960],
                "contacts": [{"index": 2, "state": "cathode", "amplitude": -3.0}]}]))
    v = refused(dbsplan("run", c, "-o", d / "out", "-q", cwd=d), "leads[0].target", "outside")
    v.ok = v.ok and not (d / "out").exists()
    return v


def _no_voxel(d):
    # Target inside a 3^3 MRI of 100 mm voxels, so no voxel centre lies
    # within the 8 mm grounded sphere: the resampled field is 0 everywhere.
    write_mri(d / "coarse.nii.gz", size=3, spacing=100.0, values=np.linspace(1, 2, 27), origin=(-100, -100, -100))
    c = write_json(d, "c.json", small_case(
        inputs={"mri": "coarse.nii.gz"}, outputs=["field"], field=FAST_FIELD,
        leads=[{"name": "right", "model": "Medtronic 3389", "target": [50, 50, 50], "entry": [50, 50, 120],
                "contacts": [{"index": 2, "state": "cathode", "amplitude": -3.0}]}]))
    out = d / "out"
    v = refused(dbsplan("run", c, "-o", out, "-q", cwd=d), "reaches no voxel of the MRI")
    leftovers = sorted(p.name for p in out.iterdir()) if out.exists() else []
    v.ok = v.ok and leftovers == ["dbsplan-run.json"]
    v.note = f"left in out/: {', '.join(leftovers)}"
    return v


case(13, "lead far outside the image, output `field`")(_far_lead)
case(13, "field reaches no voxel of the MRI, output `field`")(_no_voxel)
for contacts, where, text, label in (
        ([{"index": 2, "state": "cathode", "amplitude": 0.0}], "contacts[0].amplitude", "negative", "cathode at 0 V"),
        ([{"index": 2, "state": "cathode", "amplitude": 2.0}], "contacts[0].amplitude", "negative", "cathode at +2 V"),
        ([{"index": 2, "state": "anode", "amplitude": -2.0}], "contacts[0].amplitude", "positive", "anode at −2 V"),
        ([{"index": 1, "state": "cathode", "amplitude": -2.0, "unit": "V"},
          {"index": 2, "state": "anode", "amplitude": 1.0, "unit": "mA"}], "contacts[1].unit", "mixed",
         "V and mA on one lead")):
    def _contacts(d, contacts=contacts, where=where, text=text):
        lead = dict(small_case()["leads"][0], contacts=contacts)
        c = write_json(d, "c.json", small_case(leads=[lead], outputs=["field"], field=FAST_FIELD))
        return refused(dbsplan("solve", c, "-o", d / "out", "-q", cwd=d), where, text)
    case(13, f"`solve`: {label}")(_contacts)
for brain, text in ((0, "not a conducting tissue"), (1e12, "[0.0001, 100] S/m")):
    def _sigma(d, brain=brain, text=text):
        (d / "sigma.json").write_text(json.dumps({"tissues": {"brain": brain, "insulation": 0}}))
        c = write_json(d, "c.json", small_case(outputs=["field"], field=dict(FAST_FIELD, conductivity="sigma.json")))
        return refused(dbsplan("solve", c, "-o", d / "out", "-q", cwd=d), "field.", text)
    case(13, f"`solve`: conductivity brain {brain:g} S/m")(_sigma)


def _no_return(d):
    # The contact sealed in a non-conducting encapsulation: no current path.
    table = json.loads((Path(os.environ.get("DBSPLAN_SOURCE_DIR", HERE.parents[1]))
                        / "Resources" / "Conductivity" / "default.json").read_text())
    table["tissues"]["encapsulation"] = 0.0
    (d / "sigma.json").write_text(json.dumps(table))
    c = write_json(d, "c.json", small_case(outputs=["field"], field=dict(
        FAST_FIELD, conductivity="sigma.json", encapsulation_thickness=0.5, inactive_contacts="insulating")))
    v = refused(dbsplan("solve", c, "-o", d / "out", "-q", cwd=d))
    line = v.outcome.lines[0] if v.outcome.lines else ""
    v.ok = v.ok and "no return path" in line
    return v


case(13, "`solve`: voltage contact with no return path (encapsulation 0 S/m)")(_no_return)

# 14: image geometry and values
info_refused(14, "NIfTI sform offset inf",
             lambda d: nifti1(d / "sf.nii", sform=(1, 0, 0, float("inf"), 0, 1, 0, 0, 0, 0, 1, 0)), "sf.nii", "srow_x")
for pixdim, word, label in (((1, 0, 1, 1, 0, 0, 0, 0), "pixdim[1]", "0"),
                            ((1, 1, -2, 1, 0, 0, 0, 0), "pixdim[2]", "−2"),
                            ((1, 1e-30, 1, 1, 0, 0, 0, 0), "pixdim[1]", "1e-30"),
                            ((1, 1, 1e30, 1, 0, 0, 0, 0), "pixdim[2]", "1e30")):
    info_refused(14, f"NIfTI pixdim {label}", lambda d, pixdim=pixdim: nifti1(d / "pd.nii", pixdim=pixdim),
                 "pd.nii", word)
case(14, "NIfTI scl_slope NaN (valid: no scaling)")(lambda d: succeeded(dbsplan("info", nifti1(
    d / "nan.nii", dim=(3, 3, 2, 1, 1, 1, 1, 1), datatype=4, bitpix=16, slope=float("nan"), inter=float("nan"),
    data=struct.pack("<6h", 1, 2, 3, 4, 5, 600)), cwd=d), "3 x 2 x 1", "1 .. 600"))
info_refused(14, "NIfTI scl_slope 1e38 on 1000s",
             lambda d: nifti1(d / "sl.nii", dim=(3, 2, 2, 2, 1, 1, 1, 1), datatype=4, bitpix=16, slope=1e38,
                              data=struct.pack("<8h", *([1000] * 8))), "sl.nii", "scl_slope")


def _all_nan(d):
    write_mri(d / "nan.nii.gz", size=8, spacing=4.0, values=np.full(512, np.nan))
    c = write_json(d, "c.json", small_case(inputs={"mri": "nan.nii.gz"}, outputs=["snapshot"], leads=[]))
    return refused(dbsplan("run", c, "-o", d / "out", "-q", cwd=d), "nan.nii.gz", "finite")


case(14, "`run` on an all-NaN MRI")(_all_nan)

# 15: Medit structure
medit_case(15, "Medit cut after its header", HEADER, "no tetrahedra")
medit_case(15, "Medit End before Tetrahedra",
           HEADER + "Vertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\nEnd\nTetrahedra\n1\n1 2 3 4 1\n", "after end")
medit_case(15, "Medit NaN coordinate", TETRA.replace("1 0 0 1\n0 1", "nan 0 0 1\n0 1"), "nan")
medit_case(15, "Medit degenerate tetrahedron", TETRA.replace("0 0 1 1\n", "1 1 0 1\n"), "degenerate")
medit_case(15, "Medit 0 tetrahedra", TETRA.replace("Tetrahedra\n1\n1 2 3 4 1\n", "Tetrahedra\n0\n"), "no tetrahedra")
medit_case(15, "Medit index 99999999999", TETRA.replace("1 2 3 4 1", "1 2 3 99999999999 1"), "99999999999")

# 16: the diffusion filter, duplicate keys, validate opening images
for what, words in (("time_step", ("TimeStep", "1e+09")), ("conductance", ("Conductance", "-5")),
                    ("nan", ("nan",))):
    case(16, f"vtkDBSAnisotropicDiffusion: {what.replace('_', ' ')} "
             f"{ {'time_step': '1e9', 'conductance': '−5', 'nan': 'voxel: no output'}[what]}")(
        lambda d, what=what, words=words: refused(child([PYTHON, "-c", DIFFUSION, what], d), *words))


def _duplicate(d):
    (d / "dup.json").write_text('{"name": "a", "name": "b", "inputs": {"phantom": {}}, "outputs": ["mri"]}')
    return refused(dbsplan("validate", d / "dup.json", cwd=d), "dup.json", "duplicate key 'name'")


def _validate_opens(d):
    write_mri(d / "mri.nii.gz")
    nifti1(d / "ct.nii", datatype=9999)
    c = write_json(d, "c.json", small_case(inputs={"mri": "mri.nii.gz", "ct": "ct.nii",
                                                   "ct_to_mri": np.eye(4).tolist()}, outputs=["mri"]))
    return refused(dbsplan("validate", c, cwd=d), "inputs.ct", "9999")


case(16, "duplicate JSON key")(_duplicate)
case(16, "`validate` opens the images (a broken CT)")(_validate_opens)

# 17: messages, FIFO, the mesher's memory limit
def _one_line(d):
    return refused(dbsplan("info", nifti1(d / "vo.nii", vox_offset=1e9), cwd=d), "vo.nii", "vox_offset")


def _dim_named(d):
    v = refused(dbsplan("info", nifti1(d / "d0.nii", dim=(3, 0, 4, 4, 1, 1, 1, 1), data=bytes(64)), cwd=d),
                "d0.nii", "dim[1]")
    v.ok = v.ok and "spacing" not in (v.outcome.lines or [""])[0]
    return v


def _fifo(d):
    os.mkfifo(d / "pipe.nii")
    return refused(dbsplan("info", d / "pipe.nii", cwd=d, timeout=60), "pipe.nii", "fifo")


def _mesher_limit(d):
    # cell_size 0.4 mm over the 40^3 phantom: tens of GiB estimated, refused
    # against this process's RLIMIT_AS (4 GiB), whatever the machine has free.
    c = write_json(d, "c.json", small_case(meshing={"cell_size": 0.4}, outputs=["mesh"]))
    return refused(dbsplan("mesh", c, "-o", d / "out", "-q", cwd=d), "MiB are available", "RLIMIT_AS")


case(17, "image read failure: one line, no pipeline dump")(_one_line)
case(17, "dim[1] = 0 named as dim, not spacing")(_dim_named)
case(17, "FIFO input")(_fifo)
case(17, "mesher's memory check against RLIMIT_AS (4 GiB)")(_mesher_limit)


# -- running ----------------------------------------------------------------------

def table(results) -> str:
    rows = ["| item | case | rc | s | result | stderr (first line) / note |", "|---|---|---|---|---|---|"]
    for c, v in results:
        o = v.outcome
        first = "" if o.rc == 0 else (o.lines[0] if o.lines else "")
        # the case's temporary folder and the launcher's prefix say nothing
        first = re.sub(re.escape(tempfile.gettempdir()) + r"/probe18-[^/]+/", "", first)
        first = first.replace("dbsplan: error: ", "").replace("|", "\\|")
        if len(first) > 200:
            first = first[:197] + "..."
        text = first + (f" — {v.note}" if first and v.note else v.note)
        rc = "timeout" if o.rc is None else str(o.rc)
        rows.append(f"| {c.item} | {c.what} | {rc} | {o.seconds:.1f} | {'pass' if v.ok else '**FAIL**'} | {text} |")
    return "\n".join(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--output", type=Path, help="write the Markdown table here too")
    parser.add_argument("-k", "--keyword", help="only the cases whose description holds this")
    parser.add_argument("--item", type=int, action="append", help="only these items")
    args = parser.parse_args(argv)
    if shutil.which("prlimit") is None:
        print("probe_issue18: prlimit (util-linux) is needed", file=sys.stderr)
        return 2
    selected = [c for c in CASES if (not args.keyword or args.keyword.lower() in c.what.lower())
                and (not args.item or c.item in args.item)]
    results = []
    start = time.monotonic()
    for c in selected:
        with tempfile.TemporaryDirectory(prefix=f"probe18-{c.item}-") as folder:
            try:
                verdict = c.run(Path(folder))
            except Exception as error:  # a probe's own failure is a failed case, not a crash here
                verdict = Verdict(False, Outcome(-1, "", f"probe error: {error!r}", 0.0))
        results.append((c, verdict))
        print(f"{'pass' if verdict.ok else 'FAIL'} {c.item:2d} {c.what} "
              f"(rc {verdict.outcome.rc}, {verdict.outcome.seconds:.1f} s)", flush=True)
    failed = sum(not v.ok for _, v in results)
    items = sorted({c.item for c, _ in results})
    text = table(results) + (f"\n\n{len(results)} cases over items {items[0]}-{items[-1]}: "
                             f"{len(results) - failed} pass, {failed} fail, "
                             f"{time.monotonic() - start:.0f} s\n" if results else "\n")
    print(text)
    if args.output:
        args.output.write_text(text)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
