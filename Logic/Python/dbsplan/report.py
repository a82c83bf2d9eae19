"""report.md: what a run did, with which parameters, how long each stage took,
and links to every output (images shown inline)."""
import datetime
import math
import os
import platform
from pathlib import Path
from typing import List

import numpy as np
from vtkmodules.vtkCommonCore import vtkVersion

from . import __version__, catalogue
from .case import frame_to_mri
from .frame import lead_in_frame
from .field import ACCURACY_SCALES, MAX_RATE, RATIO, SAFETY
from .files import write_text
from .pipeline import RunSummary
from .tissuemap import medium_text
from .tissues import conductivities

IMAGE_SUFFIXES = (".png",)


def _table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _vector(values, digits=2) -> str:
    return "(" + ", ".join(f"{v:.{digits}f}" for v in values) + ")"


def _frame_section(case, mri_to_frame) -> list:
    """The leads in Leksell frame coordinates (Documentation/Registration.md)."""
    rows = []
    for lead in case.leads:
        f = lead_in_frame(lead.target, lead.entry, mri_to_frame)
        given = ", ".join(sorted(lead.frame_given)) or "world mm"
        rows.append([lead.name, _vector(f["target"]), _vector(f["entry"]), f"{f['ring_deg']:.1f}",
                     f"{f['arc_deg']:.1f}", given])
    return ["Stereotactic frame (Leksell: centre 100, 100, 100; X to the patient's left, Y anterior, "
            "Z inferior; ring and arc angles of the trajectory from the target towards the entry, "
            "90/90 = vertical), through `inputs.ct_to_frame`:", "",
            _table(["lead", "target X, Y, Z (mm)", "entry X, Y, Z (mm)", "ring (°)", "arc (°)",
                    "given in"], rows), ""]


def render_report(summary: RunSummary) -> str:
    case = summary.case
    out = [f"# DBSPlan report: {case.name}", ""]
    out.append(f"- Case file: `{case.path}`")
    out.append(f"- Run: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}, "
               f"DBSPlan {__version__}, VTK {vtkVersion.GetVTKVersion()}, "
               f"Python {platform.python_version()}")
    out.append(f"- Total time: {summary.seconds:.2f} s")
    out.append(f"- Run status: complete ({len(summary.stages)} stages); `dbsplan-run.json` "
               "lists every file this run wrote (a file it does not list is not from this run)")
    out.append("")

    out += ["## Inputs", ""]
    rows = []
    for key, info in summary.inputs.items():
        rows.append([key, f"`{info['file']}`", "x".join(str(d) for d in info["dimensions"]),
                     _vector(info["spacing"], 3), info["scalar type"], info["orientation"]])
    out += [_table(["input", "source", "voxels", "spacing (mm)", "type", "geometry from"], rows), ""]
    if case.phantom:
        p = case.phantom
        out += ["Phantom parameters: "
                f"dimensions {p.dimensions}, spacing {p.spacing} mm, MRI noise {p.noise} "
                f"(fraction of white matter), CT noise {p.ct_noise} HU, seed {p.seed}, "
                f"supersampling {p.supersampling}, frame {'on' if p.frame else 'off'}, "
                f"CT rotation {p.ct_rotation_deg} deg, CT translation {p.ct_translation_mm} mm.", ""]
    if summary.ct_to_mri is not None:
        out += ["CT→MRI matrix (CT world mm to MRI world mm):", "", "```"]
        out += ["  ".join(f"{v:10.5f}" for v in row) for row in np.asarray(summary.ct_to_mri)]
        out += ["```", ""]
    if summary.notes:
        out += ["Notes:", ""] + [f"- {n}" for n in summary.notes] + [""]

    out += ["## Preprocessing", ""]
    if summary.preprocessing:
        for image, lines in summary.preprocessing.items():
            out += [f"{image.upper()}:", ""] + [f"{i + 1}. `{line}`" for i, line in enumerate(lines)] + [""]
    else:
        out += ["None run.", ""]

    out += ["## Leads", ""]
    if case.leads:
        rows = []
        for lead in case.leads:
            model = catalogue.find_model(lead.model)
            active = ", ".join(f"{c.index}: {c.state} {c.amplitude:g} {c.unit}"
                               for c in lead.contacts if c.state != "off") or "none"
            length = float(np.linalg.norm(np.subtract(lead.entry, lead.target)))
            rows.append([lead.name, model.name, _vector(lead.target), _vector(lead.entry),
                         f"{length:.1f}", active])
        out += [_table(["lead", "model", "target (mm)", "entry (mm)", "trajectory (mm)",
                        "active contacts"], rows), ""]
        to_mri = frame_to_mri(case)
        if to_mri is not None:
            out += _frame_section(case, np.linalg.inv(to_mri))
    else:
        out += ["No leads in this case.", ""]

    if summary.fields:
        out += field_section(summary)

    out += ["## Stages", "", "Only the stages that the requested outputs need were run.", ""]
    out += [_table(["stage", "seconds"], [[s.title, f"{s.seconds:.2f}"] for s in summary.stages]), ""]

    for section in summary.sections:
        out += [section, ""]

    out += ["## Outputs", ""]
    for name, path in summary.outputs.items():
        rel = os.path.relpath(path, summary.outdir)
        out.append(f"- {name}: [{rel}]({rel})")
    out.append("")
    for name, path in summary.outputs.items():
        if Path(path).suffix in IMAGE_SUFFIXES:
            rel = os.path.relpath(path, summary.outdir)
            out += [f"### {name}", "", f"![{name}]({rel})", ""]
    return "\n".join(out)


def _plus_minus(value: float, error: float, digits: int) -> str:
    """`value ± error` (just the value when the error was not estimated)."""
    if math.isfinite(error):
        return f"{value:.{digits}f} ± {error:.{digits}f}"
    return f"{value:.{digits}f}"


def field_section(summary: RunSummary) -> List[str]:
    """The report's Field section: method, then per active contact its
    potential, current and impedance ± error, per lead the VTA ± error and
    the cost; the levels of the error estimate."""
    o = summary.case.field_settings()
    patient = o.ground == "brain_surface"  # one patient mesh (dbsplan.patientfield)
    table = conductivities(o.conductivity)
    scale = ACCURACY_SCALES.get(o.accuracy, 1.0)
    grading = (f"graded to the contact edges: {scale * o.edge_cell_size:g} mm at the edges, "
               f"growing by {scale * o.size_grading:g} mm per mm of distance, "
               if o.edge_cell_size > 0 else "")
    out = ["## Field", "",
           f"Finite-element solution of div(σ∇V) = 0 (vtkDBSFieldSolver, P{o.order}) on a "
           + ("single conforming CGAL mesh of the brain and every lead, shared with the mesh "
              "output, all leads solved together (vtkDBSTetraMesher, accuracy "
              if patient else "conforming CGAL mesh of each lead in a sphere of tissue "
              "(vtkDBSTetraMesher, accuracy ") +
           f"`{o.accuracy}`; cell sizes {grading}lead cells {scale * o.lead_cell_size:g} mm, "
           f"tissue cells up to {scale * o.brain_cell_size:g} mm): "
           f"{medium_text(o, table)}, insulation non-conducting, inactive contacts "
           f"{o.inactive}, "
           + ("the brain surface at 0 V" if patient else f"the sphere of radius "
              f"{o.ground_radius:g} mm around the active contacts at 0 V")
           + f". VTA: the volume where |E| ≥ {o.vta_threshold:g} V/mm (integrated "
           "inside the cells; one volume per lead: the field of all its active contacts "
           "together).", ""]
    if o.error_estimate:
        out += ["± : discretisation error estimate (Richardson extrapolation with the observed "
                f"rate (capped at {MAX_RATE:g}) over three meshes whose sizes differ by {RATIO:.3g}×, "
                f"Roache's safety factor {SAFETY:g}; the value shown is the finest mesh's). It covers the mesh, "
                "not the model (the tissue's conductivities, the electrode–tissue interface).", ""]
    rows = []
    for f in summary.fields:
        for c in f.contacts:
            rows.append([f.lead, str(c.index), c.state, f"{c.potential_v:.3f}",
                         f"{1e3 * c.current_a:.4f}",
                         _plus_minus(c.impedance_ohm, c.impedance_error_ohm, 1),
                         _plus_minus(f.vta_mm3, f.vta_error_mm3, 1), str(f.cells),
                         str(f.unknowns), str(f.iterations), f"{f.residual:.1e}",
                         f"{f.mesh_seconds:.1f} + {f.solve_seconds:.1f}"])
    out += [_table(["lead", "contact", "state", "potential (V)", "current (mA)",
                    "impedance (Ω)", "VTA of the lead (mm³)", "tetrahedra", "unknowns",
                    "CG iterations", "residual", "mesh + solve (s, all levels)"], rows), ""]
    levels = [(f, level) for f in summary.fields for level in f.levels if len(f.levels) > 1]
    if levels:
        rows = [[f.lead, f"{level['scale']:.3g}", str(level["cells"]), str(level["unknowns"]),
                 ", ".join(f"{z:.1f}" for _, z in sorted(level["impedance"].items())),
                 f"{level['vta_mm3']:.2f}",
                 f"{level['mesh_seconds']:.1f} + {level['solve_seconds']:.1f}"]
                for f, level in levels]
        out += ["Levels of the error estimate (coarse to fine):", "",
                _table(["lead", "size scale", "tetrahedra", "unknowns", "impedance (Ω)",
                        "VTA (mm³)", "mesh + solve (s)"], rows), ""]
    return out


def write_report(summary: RunSummary) -> Path:
    return write_text(render_report(summary), summary.outdir / "report.md")
