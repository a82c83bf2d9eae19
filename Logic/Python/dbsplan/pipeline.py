"""`dbsplan run`: the stages of a plan, built only as far as the outputs need.

Each stage names the stages it needs. :class:`Plan` starts from the outputs a
case asks for, collects what they need (transitively), and runs exactly those
stages in dependency order, timing each one. Image outputs are written
atomically (temporary file, then rename) by vtkDBSImageWriter; PNGs, meshes
and the report the same way (:mod:`dbsplan.files`). A stage that fails with
any :class:`~dbsplan.errors.DBSPlanError` stops the run with a
:class:`~dbsplan.errors.PipelineError` that names the stage.
"""
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
from vtkmodules.vtkCommonMath import vtkMatrix4x4
from vtkmodules.vtkCommonTransforms import vtkTransform
from vtkmodules.vtkImagingCore import vtkImageReslice

from . import field as fieldmodel
from . import dicom, imageio, leads, meshing, patientfield, runfolder, tissuemap
from .case import MESHING_KEYS, Case
from .errors import (CaseError, DBSPlanError, ErrorCatcher, FieldError, ImageIOError,
                     MeshingError, PipelineError, last_line)
from .files import write_text
from .meshfiles import write_medit, write_vtu
from .meshquality import quality, quality_markdown
from . import preprocessing
from .preprocessing import apply_steps
from .progress import Progress
from .skullstrip import strip
from .views import fusion, leadviews, registration, snapshot
from .views.meshpicture import picture
from .views.tissuepicture import tissue_picture
from .views.offscreen import capture, check_not_blank, write_png
from .vtkDBSFilters import vtkDBSHeadPhantomSource, vtkDBSLeadVoxelizer


@dataclass
class Stage:
    name: str
    title: str
    needs: List[str]
    run: Callable[[], object]


@dataclass
class StageRecord:
    name: str
    title: str
    seconds: float


@dataclass
class RunSummary:
    case: Case
    outdir: Path
    stages: List[StageRecord] = field(default_factory=list)
    outputs: Dict[str, Path] = field(default_factory=dict)
    inputs: Dict[str, dict] = field(default_factory=dict)
    notes: List[str] = field(default_factory=list)
    #: Extra markdown sections for report.md (e.g. the mesh quality report).
    sections: List[str] = field(default_factory=list)
    preprocessing: Dict[str, List[str]] = field(default_factory=dict)
    ct_to_mri: np.ndarray = None
    seconds: float = 0.0
    fields: List[object] = field(default_factory=list)  # dbsplan.field.LeadField per solved lead
    #: dbsplan-run.json of the output folder (dbsplan.runfolder.Manifest), once the run began.
    manifest: object = None


# Which stage produces each output a case can ask for.
OUTPUT_STAGES = {
    "mri": "write_mri",
    "ct": "write_ct",
    "ct_in_mri": "write_ct_in_mri",
    "labels": "write_labels",
    "brain_mask": "write_brain_mask",
    "brain": "write_brain",
    "snapshot": "snapshot",
    "registration_check": "registration_check",
    "quadview": "quadview",
    "lead_labels": "write_lead_labels",
    "field": "write_field",
    "fused": "fused",
    "mesh": "write_mesh",
    "tissues": "write_tissues",
}


def resample_onto(moving: vtkImageData, moving_to_fixed: np.ndarray, fixed: vtkImageData,
                  background: float, progress: Progress = None) -> vtkImageData:
    """Resamples `moving` onto the grid of `fixed` (trilinear), where
    `moving_to_fixed` maps moving world mm to fixed world mm.

    vtkImageReslice works in axis-aligned data coordinates, so both images'
    direction matrices are folded into the reslice transform:
    fixed data -> fixed world -> moving world -> moving data."""
    fixed_plain, _ = imageio.axis_aligned_copy(fixed)
    moving_plain, _ = imageio.axis_aligned_copy(moving)
    t = (np.linalg.inv(imageio.data_to_world(moving)) @ np.linalg.inv(moving_to_fixed)
         @ imageio.data_to_world(fixed))
    transform = vtkTransform()
    transform.SetMatrix(imageio.to_vtk_matrix(t))
    reslice = vtkImageReslice()
    reslice.SetInputData(moving_plain)
    reslice.SetInformationInput(fixed_plain)
    reslice.SetResliceTransform(transform)
    reslice.SetInterpolationModeToLinear()
    reslice.SetBackgroundLevel(background)
    if progress:
        progress.watch(reslice)
    catcher = ErrorCatcher(reslice)
    reslice.Update()
    if catcher.messages:
        raise PipelineError(f"resampling: {last_line(catcher.messages)}")
    out = vtkImageData()
    out.ShallowCopy(reslice.GetOutput())
    out.SetDirectionMatrix(fixed.GetDirectionMatrix())
    return out


#: Ohm: the impedance above which a contact is taken to have no return path
#: (a DBS contact in tissue is 0.5-2 kOhm, ~2 MOhm at the lowest conductivity
#: a table may hold, 1e-4 S/m; a contact with no conducting path to the
#: ground or another contact gave 2.6e11 Ohm).
MAXIMUM_IMPEDANCE_OHM = 1.0e8


def check_contacts(result) -> None:
    """Raises FieldError for an active contact whose solution is no
    stimulation: a non-finite impedance or current, no current, or an
    impedance above MAXIMUM_IMPEDANCE_OHM (no return path)."""
    for c in result.contacts:
        where = f"lead '{result.lead}', contact {c.index} ({c.state})"
        if c.current_a == 0:
            # A voltage contact sealed off (e.g. by non-conducting
            # encapsulation) carries no current: its impedance is V / 0.
            raise FieldError(f"{where}: no current flows (impedance {c.impedance_ohm:g} ohm): "
                             "the contact has no return path through conducting tissue")
        if not (np.isfinite(c.impedance_ohm) and np.isfinite(c.current_a)):
            raise FieldError(f"{where}: the solve gave impedance {c.impedance_ohm:g} ohm, "
                             f"current {c.current_a:g} A: no defined stimulation")
        if abs(c.impedance_ohm) > MAXIMUM_IMPEDANCE_OHM:
            raise FieldError(f"{where}: impedance {c.impedance_ohm:.3g} ohm (current "
                             f"{1e3 * c.current_a:.3g} mA): above {MAXIMUM_IMPEDANCE_OHM:g} ohm, "
                             "the contact has no return path through conducting tissue")


class Plan:
    def __init__(self, case: Case, outdir: Path, show_progress: bool = True):
        self.case = case
        self.outdir = Path(outdir)
        self.show_progress = show_progress
        self.values: Dict[str, object] = {}
        self.summary = RunSummary(case=case, outdir=self.outdir)
        self.progress = None
        self._brain = None  # the brain mask (see _brain_mask), once computed
        self._mesh_seconds = 0.0  # CGAL's time on the mesh stage
        self.phantom = self._make_phantom() if case.phantom else None
        self.stages = {s.name: s for s in self._stages()}

    # -- the stage table -----------------------------------------------------

    @property
    def _patient_mesh(self) -> bool:
        """One mesh of brain and leads for the field and mesh outputs (field.ground)."""
        return self.case.field_settings().ground == "brain_surface"

    def _stages(self) -> List[Stage]:
        c = self.case
        source = "phantom" if c.phantom else "read"
        # With preprocessing steps, everything downstream uses the result.
        mri = "preprocess_mri" if c.preprocessing.get("mri") else "mri"
        ct = "preprocess_ct" if c.preprocessing.get("ct") else "ct"
        self.image_stage = {"mri": mri, "ct": ct}
        stages = [
            Stage("mri", f"{source} MRI", [], self._mri),
            Stage("preprocess_mri", "preprocess MRI", ["mri"], lambda: self._preprocess("mri")),
            Stage("write_mri", "write MRI", [mri], lambda: self._write(mri, "mri")),
            Stage("snapshot", "render snapshot", [mri], self._snapshot),
            Stage("quadview", "render quad view",
                  [mri] + ([ct] if c.has_ct else []) + (["labels"] if c.has_labels else [])
                  + (["solve_field"] if "field" in c.outputs else []),
                  self._quadview),
            # Skull stripping estimates its thresholds from the raw MRI's histogram.
            Stage("skull_strip", "skull-strip the MRI", ["mri"], self._skull_strip),
            Stage("write_brain_mask", "write brain mask", ["skull_strip"],
                  lambda: self._write_strip("mask", "brain_mask")),
            Stage("write_brain", "write brain", ["skull_strip"],
                  lambda: self._write_strip("brain", "brain")),
            # The patient's tissue: classified from the skull-stripped MRI, or a given map.
            Stage("tissues", "classify CSF / grey / white matter",
                  [mri] + ([] if c.tissues else ["skull_strip"]), self._tissues),
            Stage("write_tissues", "write the tissue map and its picture", [mri, "tissues"],
                  self._write_tissues),
            Stage("solve_field", "solve the electric field",
                  (["tissues"] if c.field_settings().tissues == "patient" else [])
                  # ground on the brain surface: the field of the one patient mesh
                  + (["mesh"] if self._patient_mesh else []), self._solve_field),
            Stage("write_field", "write potential, |E| and VTA", [mri, "solve_field"],
                  self._write_field),
        ]
        if c.has_ct:
            stages += [
                Stage("ct", f"{source} CT", [], self._ct),
                Stage("preprocess_ct", "preprocess CT", ["ct"], lambda: self._preprocess("ct")),
                Stage("ct_in_mri", "resample CT onto the MRI", [mri, ct], self._ct_in_mri),
                Stage("write_ct", "write CT", [ct], lambda: self._write(ct, "ct")),
                Stage("write_ct_in_mri", "write CT in MRI space", ["ct_in_mri"],
                      lambda: self._write("ct_in_mri", "ct_in_mri")),
                Stage("registration_check", "render registration check", [mri, "ct_in_mri"],
                      self._registration_check),
            ]
        if c.has_labels:
            stages += [
                Stage("labels", f"{source} reference labels", [], self._labels),
                Stage("write_labels", "write labels", ["labels"],
                      lambda: self._write("labels", "labels")),
            ]
        # The brain that is meshed: the reference labels' (or the phantom's),
        # else the skull strip's mask of the MRI.
        stages += [
            Stage("lead_labels", "voxelize the leads",
                  ["labels"] if c.has_labels else ["skull_strip"], self._lead_labels),
            Stage("write_lead_labels", "write lead labels", ["lead_labels"],
                  lambda: self._write("lead_labels", "lead_labels")),
            Stage("mesh", "mesh brain and leads (CGAL)", ["lead_labels"], self._mesh),
            Stage("write_mesh", "write the mesh and its quality report", ["mesh"],
                  self._write_mesh),
        ]
        fused_needs = [mri] + ([ct] if c.has_ct else []) + (["labels"] if c.has_labels else [])
        if "field" in c.outputs:
            # The fused pictures show the solved field when the case asks for it.
            fused_needs.append("solve_field")
        stages.append(Stage("fused", "render fused MRI + CT + fields + leads", fused_needs,
                            self._fused))
        return stages

    def needed(self) -> List[str]:
        """The stages the requested outputs need, in an order that runs each
        stage after everything it needs."""
        order: List[str] = []

        def visit(name: str, chain=()):
            if name in chain:
                raise PipelineError(f"stage cycle: {' -> '.join(chain + (name,))}")
            if name in order:
                return
            for dependency in self.stages[name].needs:
                visit(dependency, chain + (name,))
            order.append(name)

        for output in self.case.outputs:
            visit(OUTPUT_STAGES[output])
        return order

    def check_leads_inside(self) -> None:
        """Every lead's target must lie inside the MRI (the world box of its
        voxels), read from the image header or the phantom's geometry alone:
        a target outside would be planned, meshed and solved where no image
        says what tissue is there. Raises CaseError naming the lead."""
        if not self.case.leads:
            return
        if self.phantom:
            self.phantom.UpdateInformation()
            bounds = imageio.world_bounds_of(self.phantom, vtkDBSHeadPhantomSource.MRIPort)
            image = "the phantom MRI"
        else:
            bounds = imageio.read_world_bounds(self.case.mri, self.case.series.get("mri"))
            image = f"the MRI {self.case.mri.name}"
        for i, lead in enumerate(self.case.leads):
            if not all(bounds[2 * a] <= lead.target[a] <= bounds[2 * a + 1] for a in range(3)):
                box = ", ".join(f"{bounds[2 * a]:.1f}..{bounds[2 * a + 1]:.1f}" for a in range(3))
                where = ", ".join(f"{v:g}" for v in lead.target)
                raise CaseError(f"leads[{i}].target",
                                f"lead '{lead.name}': ({where}) mm lies outside {image} "
                                f"(x, y, z within {box} mm)", self.case.path)

    def check(self) -> List[str]:
        """Everything that can be checked before any work, cheaply (headers,
        not voxels): the stages, every input image's header, the leads
        inside the MRI, the preprocessing and meshing work the case asks
        for. Returns the stages a run needs. Raises CaseError / ImageIOError."""
        names = self.needed()
        headers = self.check_inputs()
        self.check_leads_inside()
        self.check_work(names, headers)
        return names

    def check_inputs(self) -> Dict[str, dict]:
        """Opens the header of every input image (size, geometry; the readers
        check datatype, sizes against the file's length and the memory limit),
        so that a broken CT or label image fails before the MRI is written; a
        DICOM folder's series choice and geometry from its headers alone."""
        headers = {}
        for key, path in (("mri", self.case.mri), ("ct", self.case.ct),
                          ("reference_labels", self.case.reference_labels),
                          ("tissues", self.case.tissues)):
            if path is not None:
                try:
                    headers[key] = imageio.read_header(path, self.case.series.get(key))
                except ImageIOError as error:
                    raise CaseError(f"inputs.{key}", str(error), self.case.path) from None
        if self.phantom:
            self.phantom.UpdateInformation()
            extent = self.phantom.GetOutputInformation(vtkDBSHeadPhantomSource.MRIPort).Get(
                vtkStreamingDemandDrivenPipeline.WHOLE_EXTENT())
            grid = {"dimensions": tuple(extent[2 * a + 1] - extent[2 * a] + 1 for a in range(3)),
                    "spacing": tuple(self.case.phantom.spacing),
                    "bounds": imageio.world_bounds_of(self.phantom,
                                                      vtkDBSHeadPhantomSource.MRIPort)}
            headers["mri"] = headers["reference_labels"] = grid
        return headers

    def check_work(self, names: List[str], headers: Dict[str, dict]) -> None:
        """Refuses, before it starts, work that would not end in reasonable
        time: diffusion sub-steps above vtkDBSAnisotropicDiffusion's
        MaximumNumberOfSteps at the MRI's / CT's spacing, and mesh criteria
        whose surface facets alone would exceed meshing.MAXIMUM_FACETS."""
        for image, steps in self.case.preprocessing.items():
            if f"preprocess_{image}" not in names or image not in headers:
                continue
            for number, step in enumerate(steps):
                if step.filter == "anisotropic_diffusion":
                    count, limit = preprocessing.diffusion_steps(step, headers[image]["spacing"])
                    if count > limit:
                        raise CaseError(f"preprocessing.{image}[{number}].time_step",
                                        f"{step.parameters['time_step']:g} s needs {count:.3g} "
                                        f"explicit steps at the image's spacing "
                                        f"{headers[image]['spacing']} mm "
                                        f"({step.parameters['iterations']} iterations x "
                                        f"{count / max(1, step.parameters['iterations']):.3g} "
                                        f"stable sub-steps), more than {limit:g}: use a smaller "
                                        "time_step or \"scheme\": \"aos\"", self.case.path)
        meshed = "reference_labels" if "reference_labels" in headers else "mri"
        if "mesh" in names and meshed in headers:
            keys = {prop: key for key, (prop, *_rest) in MESHING_KEYS.items()}
            try:
                meshing.check_criteria(patientfield.criteria(self.case.field_settings(),
                                                             self.case.meshing)
                                       if self._patient_mesh else self.case.meshing,
                                       headers[meshed])
            except MeshingError as error:
                prop = getattr(error, "property", None)
                raise CaseError(f"meshing.{keys.get(prop, prop)}" if prop else "meshing",
                                str(error), self.case.path) from None

    def run(self) -> RunSummary:
        names = self.check()
        runfolder.check_output_folder(self.outdir)
        runfolder.check_inputs_kept(self.case, self.outdir)
        try:
            self.outdir.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise runfolder.OutputError(f"cannot create the output folder '{self.outdir}': "
                                        f"{error.strerror or error}") from None
        self.summary.manifest = runfolder.Manifest(self.case, self.outdir)
        self.summary.manifest.begin()
        if self.summary.manifest.previous_incomplete:
            self.summary.notes.append(f"output folder: {self.summary.manifest.previous_incomplete}")
        self.progress = Progress(len(names), enabled=self.show_progress)
        started = time.monotonic()
        for name in names:
            stage = self.stages[name]
            self.progress.start(stage.title)
            try:
                self.values[name] = stage.run()
            except DBSPlanError as error:
                raise PipelineError(f"stage '{stage.title}' failed: {error}") from None
            seconds = self.progress.finish()
            self.summary.stages.append(StageRecord(name, stage.title, seconds))
        self.summary.seconds = time.monotonic() - started
        self.summary.manifest.complete(self.summary.outputs)
        return self.summary

    # -- sources ---------------------------------------------------------------

    def _make_phantom(self) -> vtkDBSHeadPhantomSource:
        p = self.case.phantom
        source = vtkDBSHeadPhantomSource()
        source.SetDimensions(*p.dimensions)
        source.SetSpacing(*p.spacing)
        source.SetNoiseLevel(p.noise)
        source.SetCTNoise(p.ct_noise)
        source.SetSeed(p.seed)
        source.SetSuperSampling(p.supersampling)
        source.SetFrame(p.frame)
        source.SetCTRotation(*p.ct_rotation_deg)
        source.SetCTTranslation(*p.ct_translation_mm)
        return source

    def _phantom_output(self, port: int) -> vtkImageData:
        self.progress.watch(self.phantom)
        catcher = ErrorCatcher(self.phantom)
        self.phantom.Update(port)
        if catcher.messages:
            raise PipelineError(f"phantom: {last_line(catcher.messages)}")
        image = vtkImageData()
        image.ShallowCopy(self.phantom.GetOutput(port))
        return image

    def _read(self, key: str, path: Path) -> vtkImageData:
        info = {}
        series = self.case.series.get("reference_labels" if key == "labels" else key)
        image = imageio.read_image(path, info, series)
        source = str(path)
        if "dicom" in info:  # a DICOM folder: name the series read
            entry = info["dicom"]
            source += f" series {entry.number} '{entry.description}' ({entry.modality})"
        self.summary.inputs[key] = {"file": source, "orientation": info["orientation"],
                                    "dimensions": image.GetDimensions(),
                                    "spacing": image.GetSpacing(),
                                    "scalar type": image.GetScalarTypeAsString()}
        self.summary.notes += [f"{key}: {w}" for w in info["warnings"]]
        try:
            imageio.check_finite(image, path)
        except ImageIOError as error:
            raise ImageIOError(f"{key}: {error}") from None
        return image

    def _describe_phantom(self, key: str, image: vtkImageData) -> None:
        self.summary.inputs[key] = {"file": "synthetic head phantom",
                                    "orientation": "phantom grid (RAS, axis-aligned)",
                                    "dimensions": image.GetDimensions(),
                                    "spacing": image.GetSpacing(),
                                    "scalar type": image.GetScalarTypeAsString()}

    def _mri(self) -> vtkImageData:
        if self.phantom:
            image = self._phantom_output(vtkDBSHeadPhantomSource.MRIPort)
            self._describe_phantom("mri", image)
            return image
        return self._read("mri", self.case.mri)

    def _ct(self) -> vtkImageData:
        if self.phantom:
            matrix = vtkMatrix4x4()
            self.phantom.GetCTToMRIMatrix(matrix)
            self.summary.ct_to_mri = np.array([[matrix.GetElement(r, c) for c in range(4)]
                                               for r in range(4)])
            image = self._phantom_output(vtkDBSHeadPhantomSource.CTPort)
            self._describe_phantom("ct", image)
            return image
        self.summary.ct_to_mri = np.array(self.case.ct_to_mri, dtype=float)
        return self._read("ct", self.case.ct)

    def _labels(self) -> vtkImageData:
        if self.phantom:
            image = self._phantom_output(vtkDBSHeadPhantomSource.LabelPort)
            self._describe_phantom("labels", image)
            return image
        return self._read("labels", self.case.reference_labels)

    # -- processing --------------------------------------------------------------

    def _image(self, name: str) -> vtkImageData:
        """The MRI or CT as the downstream stages see it (preprocessed if asked)."""
        return self.values[self.image_stage[name]]

    def _preprocess(self, name: str) -> vtkImageData:
        image, lines = apply_steps(self.values[name], self.case.preprocessing[name], self.progress)
        self.summary.preprocessing[name] = lines
        return image

    def _ct_in_mri(self) -> vtkImageData:
        return resample_onto(self._image("ct"), self.summary.ct_to_mri, self._image("mri"),
                             background=-1000.0, progress=self.progress)

    def _lead_labels(self) -> vtkImageData:
        """vtkDBSLeadVoxelizer over the brain mask: the phantom's brain labels
        (grey and white matter, ventricles, STN), else every non-zero
        reference label, else (no labels) the skull strip's brain mask on
        the MRI's grid."""
        if "labels" in self.values:
            grid, brain = self.values["labels"], self._brain_mask()
        else:
            grid = self.values["skull_strip"].mask
            brain = imageio.scalars(grid) != 0
        mask = vtkImageData()
        mask.CopyStructure(grid)
        mask.SetDirectionMatrix(grid.GetDirectionMatrix())
        array = numpy_to_vtk(brain.astype(np.uint8).ravel(), deep=True)
        array.SetName("brain")
        mask.GetPointData().SetScalars(array)
        voxelizer = vtkDBSLeadVoxelizer()
        catcher = ErrorCatcher(voxelizer)
        voxelizer.SetInputData(mask)
        for lead in self.case.leads:
            voxelizer.AddLead(leads.vtk_lead(lead))
        self.progress.watch(voxelizer)
        voxelizer.Update()
        if catcher.messages:
            raise PipelineError(last_line(catcher.messages))
        self.summary.notes += [f"lead_labels: {last_line([w])}" for w in catcher.warnings]
        out = vtkImageData()
        out.ShallowCopy(voxelizer.GetLabelOutput())
        return out

    def _skull_strip(self):
        result = strip(self.values["mri"], progress=self.progress)
        self.summary.notes.append(
            f"skull strip: brain {result.volume_ml:.0f} ml, thresholds "
            f"[{result.low_threshold:.4g}, {result.high_threshold:.4g}] estimated from the histogram")
        return result

    def _solve_field(self):
        """vtkDBSFieldSolver per lead with an active contact (see dbsplan.field),
        or once on the patient mesh (dbsplan.patientfield)."""
        if self._patient_mesh:
            grid, _ = self.values["mesh"]
            results = patientfield.solve_with_estimate(
                [leads.vtk_lead(lead) for lead in self.case.leads], grid,
                self.values["lead_labels"], self.case.field_settings(), self.case.meshing,
                tissue=self.values.get("tissues"), progress=self.progress,
                mesh_seconds=self._mesh_seconds)
            for result in results:
                check_contacts(result)
            self.summary.fields = results
            return results
        results = []
        for lead in self.case.leads:
            if all(c.state == "off" for c in lead.contacts):
                continue
            results.append(fieldmodel.solve_lead(leads.vtk_lead(lead), self.case.field_settings(),
                                                 self.progress, tissue=self.values.get("tissues")))
        if not results:
            raise PipelineError("nothing to solve: every contact of every lead is off")
        for result in results:
            check_contacts(result)
        self.summary.fields = results
        return results

    def _tissues(self) -> "tissuemap.TissueMap":
        """vtkDBSTissueClassifier inside the skull strip's mask, or the case's
        tissue label map (Documentation/Tissues.md)."""
        mri = self._image("mri")
        if self.case.tissues:
            labels = self._read("tissues", self.case.tissues)
            if labels.GetDimensions() != mri.GetDimensions():
                raise PipelineError(f"inputs.tissues: grid {labels.GetDimensions()} differs from "
                                    f"the MRI's {mri.GetDimensions()}")
            result = tissuemap.from_label_map(labels, self.case.tissue_labels)
            self.summary.notes.append(f"tissues: label map {self.case.tissues.name} "
                                      f"({', '.join(result.tissues)})")
            return result
        result = tissuemap.classify(mri, self.values["skull_strip"].mask, progress=self.progress)
        st = result.statistics
        self.summary.notes.append(
            "tissues: 3-class mixture with a mean-field Potts prior, " + ", ".join(
                f"{n.replace('_', ' ')} {st[n + '_weight'] * 100:.0f} % (mean {st[n + '_mean']:.4g})"
                for n in tissuemap.CLASSES) + f", {result.iterations} iterations")
        return result

    def _write_tissues(self) -> List[Path]:
        t = self.values["tissues"]
        fmt = self.case.output_format
        paths = [self.outdir / f"tissues.{fmt}"]
        imageio.write_image(t.labels, paths[0])
        self.summary.outputs["tissues"] = paths[0]
        fractions = vtk_to_numpy(t.fractions.GetPointData().GetScalars())
        for k, name in enumerate(t.tissues):
            short = {"grey_matter": "grey", "white_matter": "white"}.get(name, name)
            image = vtkImageData()
            image.CopyStructure(t.fractions)
            image.GetPointData().SetScalars(numpy_to_vtk(np.ascontiguousarray(fractions[:, k]),
                                                         deep=True))
            path = self.outdir / f"tissue_{short}.{fmt}"
            imageio.write_image(image, path)
            self.summary.outputs[f"tissue_{short}"] = path
            paths.append(path)
        png = self.outdir / "tissues.png"
        tissue_picture(self._image("mri"), t, self._focus(), self.case.snapshot_size, png)
        self.summary.outputs["tissues_picture"] = png
        return paths + [png]

    def _write_field(self) -> List[Path]:
        images = fieldmodel.resample(self.values["solve_field"], self._image("mri"),
                                     self.case.field_settings().vta_threshold)
        paths = []
        if not np.any(imageio.scalars(images[1]) > 0):
            names = ", ".join(f.lead for f in self.values["solve_field"])
            raise FieldError(f"the field of lead(s) {names} reaches no voxel of the MRI "
                             "(|E| is 0 on its whole grid): the active contacts lie outside "
                             "the image")
        if not np.any(imageio.scalars(images[2]) > 0):
            # The VTA is measured on the field's mesh; it may be smaller than
            # the MRI's voxels, so that no voxel centre lies inside it.
            spacing = " x ".join(f"{s:g}" for s in images[2].GetSpacing())
            vta = ", ".join(f"{f.lead} {f.vta_mm3:.3g} mm³" for f in self.values["solve_field"])
            self.summary.notes.append(
                f"field: the VTA ({vta}, measured on the field mesh) contains no voxel centre of "
                f"the MRI grid ({spacing} mm): vta.{self.case.output_format} is all zero")
        for image, name in zip(images, ("field_potential", "field_magnitude", "vta")):
            path = self.outdir / f"{name}.{self.case.output_format}"
            imageio.write_image(image, path)
            self.summary.outputs[name] = path
            paths.append(path)
        return paths

    def _field_volume(self):
        """|E| of the solved leads on a fine grid around their active contacts
        (the fused pictures' field volume; the MRI's voxels are too coarse for
        a VTA of a few mm^3), or None when the field was not solved."""
        if "solve_field" not in self.values:
            return None
        if "field_volume" not in self.values:
            options = self.case.field_settings()
            grid = fieldmodel.local_grid(self.values["solve_field"], options.render_spacing)
            self.values["field_volume"] = fieldmodel.resample(
                self.values["solve_field"], grid, options.vta_threshold)[1]
        return self.values["field_volume"]

    def _mesh(self):
        """vtkDBSTetraMesher over the lead labels with the case's leads as
        exact geometry (default criteria unless the case sets them)."""
        vtk_leads = [leads.vtk_lead(lead) for lead in self.case.leads]
        criteria = (patientfield.criteria(self.case.field_settings(), self.case.meshing)
                    if self._patient_mesh else self.case.meshing)
        started = time.monotonic()
        m = meshing.mesher(self.values["lead_labels"], vtk_leads, criteria)
        result = meshing.run_mesher(m, self.progress)
        self._mesh_seconds = time.monotonic() - started
        return result

    def _write_mesh(self):
        """mesh.mesh, mesh.vtu, mesh_quality.md/.json and mesh.png (cut
        through the first lead's axis at the focus, if there is a lead)."""
        grid, boundary = self.values["mesh"]
        q = quality(grid, boundary, self.values["lead_labels"], self.case.leads)
        axis = None
        if self.case.leads:
            lead = self.case.leads[0]
            axis = np.asarray(lead.entry, float) - np.asarray(lead.target, float)
        paths = {"mesh": write_medit(grid, boundary, self.outdir / "mesh.mesh"),
                 "mesh_vtu": write_vtu(grid, self.outdir / "mesh.vtu"),
                 "mesh_quality": write_text(quality_markdown(q), self.outdir / "mesh_quality.md"),
                 "mesh_quality_json": write_text(json.dumps(q, indent=1),
                                                 self.outdir / "mesh_quality.json"),
                 "mesh_picture": picture(grid, self.outdir / "mesh.png", self._focus(), axis=axis)}
        self.summary.outputs.update(paths)
        self.summary.sections.append(quality_markdown(q, "Mesh quality (mesh_quality.md)"))
        return paths

    # -- outputs -----------------------------------------------------------------

    def _write_strip(self, which: str, output: str) -> Path:
        path = self.outdir / f"{output}.{self.case.output_format}"
        imageio.write_image(getattr(self.values["skull_strip"], which), path)
        self.summary.outputs[output] = path
        return path

    def _write(self, value: str, output: str) -> Path:
        path = self.outdir / f"{output}.{self.case.output_format}"
        imageio.write_image(self.values[value], path)
        self.summary.outputs[output] = path
        return path

    def _focus(self) -> np.ndarray:
        """The point the pictures centre on: the first lead's target, else the
        MRI's centre."""
        if self.case.leads:
            return np.array(self.case.leads[0].target)
        image = self._image("mri")
        dims = np.array(image.GetDimensions())
        return (imageio.voxel_to_world(image) @ np.append((dims - 1) / 2.0, 1.0))[:3]

    def _snapshot(self) -> Path:
        path = self.outdir / "snapshot.png"
        snapshot.snapshot(self._image("mri"), self.case.leads, self._focus(),
                        self.case.snapshot_size, path)
        self.summary.outputs["snapshot"] = path
        return path

    def _quadview(self) -> Path:
        path = self.outdir / "quadview.png"
        focus = self._focus()
        if self.case.leads:
            # 4 mm up the first lead from its tip: the slices cross its contacts.
            lead = self.case.leads[0]
            axis = np.subtract(lead.entry, lead.target)
            focus = focus + 4.0 * axis / np.linalg.norm(axis)
        view = leadviews.quad_view(self._image("mri"), self.case.leads, focus,
                                   self.case.snapshot_size, scene_volume=self._fused_volume())
        if not view.WritePNG(str(path)):
            raise PipelineError(f"cannot write '{path}'")
        self.summary.outputs["quadview"] = path
        return path

    def _brain_mask(self):
        """The brain as a boolean array on the labels' grid: the phantom's
        brain labels (grey and white matter, ventricles, STN), else the
        non-zero reference labels; None without labels. Computed once, for
        the lead voxelization and the fused pictures alike."""
        if "labels" not in self.values:
            return None
        if self._brain is None:
            values = imageio.scalars(self.values["labels"])
            if self.phantom:
                self._brain = (values >= vtkDBSHeadPhantomSource.GreyMatter) & \
                              (values <= vtkDBSHeadPhantomSource.RightSTN)
            else:
                self._brain = values != 0
        return self._brain

    def _fused_volume(self):
        """The fused volume (vtkDBSMultiVolumeMapper) of the case when it has
        a CT and labels (the brain mask), else None (the MRI alone)."""
        if "labels" not in self.values or not self.case.has_ct:
            return None
        ct_name = self.image_stage["ct"]
        if ct_name not in self.values:
            return None
        brain = self._brain_mask()
        mri = self._image("mri")
        return fusion.fused_volume(fusion.brain_masked(mri, brain), self.values[ct_name],
                                   self.summary.ct_to_mri, self.case.leads,
                                   field_image=self._field_volume(),
                                   field_threshold=self.case.field_settings().vta_threshold)

    def _fused(self) -> Path:
        path = self.outdir / "fused.png"
        mri = self._image("mri")
        brain = self._brain_mask()
        if brain is None:
            self.summary.notes.append("fused: no reference labels, so no brain mask; the whole "
                                      "MRI above 0 counts as brain and hides the CT")
            brain = imageio.scalars(mri) > 0
        if brain.size != mri.GetNumberOfPoints():
            raise PipelineError("fused: the reference labels are not on the MRI grid "
                                f"({brain.size} voxels, the MRI {mri.GetNumberOfPoints()})")
        ct = self._image("ct") if self.case.has_ct else None
        window = fusion.fused_scene(fusion.brain_masked(mri, brain), ct, self.summary.ct_to_mri,
                                    self.case.leads, self._focus(), self.case.snapshot_size,
                                    field_image=self._field_volume(),
                                    field_threshold=self.case.field_settings().vta_threshold)
        image = capture(window)
        mapper = window.GetRenderers().GetFirstRenderer().GetVolumes().GetLastProp().GetMapper()
        if not mapper.GetLastRenderSucceeded():
            raise PipelineError("fused: vtkDBSMultiVolumeMapper could not render (see the error "
                                "above)")
        check_not_blank(image, "fused")
        window.Finalize()
        write_png(image, path)
        self.summary.outputs["fused"] = path
        return path

    def _registration_check(self) -> Path:
        path = self.outdir / "registration_check.png"
        registration.bone_overlay(self._image("mri"), self.values["ct_in_mri"], self._focus(), path)
        self.summary.outputs["registration_check"] = path
        return path
