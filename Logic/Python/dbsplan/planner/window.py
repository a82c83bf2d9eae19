# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The planner's Qt main window: the quad view and the selected lead's
trajectory views in one VTK render window (QVTKRenderWindowInteractor), a
side panel like a 3D Slicer module panel, undo/redo, save and run.

Leads move by their handles (vtkDBSLeadWidget in every slice view and the
3D scene; in slice views the drag moves parallel to the slice plane,
vtkDBSLeadRepresentation's MoveParallel mode) or by the panel's numbers.
The VTA follows live (dbsplan.livefield): a contact change recombines the
unit fields, a move changes the field's placement. The field label always
says which field is on screen: live (exact in homogeneous tissue), live but
approximate, the exact solve that replaced it after a pause, or the unit
fields still being computed.
"""
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PyQt5 import QtCore, QtWidgets
from vtkmodules.qt.QVTKRenderWindowInteractor import QVTKRenderWindowInteractor
from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera

from .. import catalogue, imageio, livefield
from ..errors import DBSPlanError
from ..views import leadviews
from ..vtkDBSCore import vtkDBSLead
from ..vtkDBSWidgets import vtkDBSQuadView
from .document import PlanDocument, apply_state, lead_state
from .jobs import exact_solve, precompute
from .overlay import FieldOverlay

#: The part of the render window the quad view takes (the trajectory views below).
QUAD_RECT = (0.0, 0.3, 1.0, 1.0)
TRAJECTORY_RECT = (0.0, 0.0, 1.0, 0.3)
#: Slice zoom of the quad view (1 is the whole head): the VTA is millimetres wide.
SLICE_ZOOM = 4.0
#: Seconds without an edit before an approximate live field is replaced by
#: the exact solve.
PAUSE_SECONDS = 1.5
#: The model of a lead added to a case without leads.
DEFAULT_MODEL = "Medtronic 3389"
#: Frames per second asked of the 3D scene while the user edits.
INTERACTIVE_RATE = 20.0
STATES = ("off", "cathode", "anode")
UNITS = ("V", "mA")


# ---------------------------------------------------------------------------
# Undo commands


class LeadEdit(QtWidgets.QUndoCommand):
    """A change of one lead (trajectory, model, rotation, contacts);
    consecutive edits of the same control merge into one step."""

    def __init__(self, window, lead, before, after, text, merge=None):
        super().__init__(text)
        self.window, self.lead, self.before, self.after, self.merge = window, lead, before, after, merge

    def id(self):
        return 1 if self.merge else -1

    def mergeWith(self, other):
        if other.lead is self.lead and other.merge == self.merge:
            self.after = other.after
            return True
        return False

    def redo(self):
        self.window.apply_lead(self.lead, self.after)

    def undo(self):
        self.window.apply_lead(self.lead, self.before)


class LeadListEdit(QtWidgets.QUndoCommand):
    """Add, remove, duplicate, show or hide leads: the whole list before and after."""

    def __init__(self, window, before, after, text):
        super().__init__(text)
        self.window, self.before, self.after = window, before, after

    def redo(self):
        self.window.set_lead_list(*self.after)

    def undo(self):
        self.window.set_lead_list(*self.before)


class ThresholdEdit(QtWidgets.QUndoCommand):
    def __init__(self, window, before, after):
        super().__init__("VTA threshold")
        self.window, self.before, self.after = window, before, after

    def id(self):
        return 2

    def mergeWith(self, other):
        self.after = other.after
        return True

    def redo(self):
        self.window.set_threshold(self.after)

    def undo(self):
        self.window.set_threshold(self.before)


# ---------------------------------------------------------------------------
# The window


def _spin(low, high, decimals=2, step=0.5, suffix=""):
    box = QtWidgets.QDoubleSpinBox()
    box.setRange(low, high)
    box.setDecimals(decimals)
    box.setSingleStep(step)
    box.setSuffix(suffix)
    box.setKeyboardTracking(False)
    box.setMinimumWidth(40)
    box.setSizePolicy(QtWidgets.QSizePolicy.Ignored, QtWidgets.QSizePolicy.Fixed)
    return box


class PlannerWindow(QtWidgets.QMainWindow):
    """The planner on one case file. `unit_overrides` (UnitSettings fields,
    e.g. a coarser mesh in tests) and `cache_folder` change how the live
    field is computed and where it is cached."""

    def __init__(self, case_path, outdir=None, unit_overrides=None, cache_folder=None,
                 size=(1280, 800)):
        super().__init__()
        self.doc = PlanDocument(case_path)
        self.outdir = Path(outdir) if outdir else Path("out") / self.doc.case.name
        self.unit_overrides = dict(unit_overrides or {})
        self.cache_folder = Path(cache_folder) if cache_folder else livefield.cache_dir()
        self.exact, self.exact_why = livefield.is_exact_for(self.doc.case)
        self.mri = self.doc.load_mri()
        self.undo_stack = QtWidgets.QUndoStack(self)
        self.selected = 0 if self.doc.leads else -1
        self.units = {}        # model name -> UnitFields
        self.precomputing = {}  # model name -> Job
        self.lives = {}        # id(lead) -> LiveField
        self.overlays = {}     # id(lead) -> FieldOverlay
        self.exact_job = None  # (Job, lead, output path)
        self.exact_shown = set()  # id(lead) of leads showing the exact solve
        self.drag_before = None
        self._geometry = {}    # id(lead) -> (target, entry, rotation) last drawn
        self._stimulation = {}  # id(lead) -> (modes, values) last combined
        self._still_sample = None
        self.quad = None
        self.trajectory = None
        self.convention = leadviews.DISPLAY_CONVENTION
        self.slice_window = None
        self.run_process = None
        self.last_render_seconds = 0.0
        self._updating_panel = False
        self.setWindowTitle(f"DBSPlan — {self.doc.path.name}")
        self.resize(*size)
        self.still_timer = QtCore.QTimer(self)
        self.still_timer.setSingleShot(True)
        self.still_timer.timeout.connect(lambda: self.render(still=True, moved=True))
        self._build_vtk()
        self._build_panel()
        self._build_actions()
        self.rebuild_views()
        self._start_live_fields()
        self.poll_timer = QtCore.QTimer(self)
        self.poll_timer.timeout.connect(self.poll_jobs)
        self.poll_timer.start(100)
        self.pause_timer = QtCore.QTimer(self)
        self.pause_timer.setSingleShot(True)
        self.pause_timer.timeout.connect(self.start_exact_solve)
        self.refresh_panel()

    # -- construction -------------------------------------------------------

    def _build_vtk(self):
        self.vtk_widget = QVTKRenderWindowInteractor(self)
        self.setCentralWidget(self.vtk_widget)
        self.render_window = self.vtk_widget.GetRenderWindow()
        # Multisampling costs a resolve per frame on software OpenGL (Xvfb's
        # llvmpipe): off, as the offscreen pictures have it.
        self.render_window.SetMultiSamples(0)
        self.interactor = self.render_window.GetInteractor()
        self.style = vtkInteractorStyleTrackballCamera()
        # The camera turns only in the 3D scene: slice views keep their planes.
        for event, handler in (("LeftButtonPressEvent", self.style.OnLeftButtonDown),
                               ("MiddleButtonPressEvent", self.style.OnMiddleButtonDown),
                               ("RightButtonPressEvent", self.style.OnRightButtonDown),
                               ("MouseWheelForwardEvent", self.style.OnMouseWheelForward),
                               ("MouseWheelBackwardEvent", self.style.OnMouseWheelBackward)):
            self.style.AddObserver(event, self._only_in_scene(handler))
        self.interactor.SetInteractorStyle(self.style)

    def _only_in_scene(self, handler):
        def forward(_obj, _event):
            x, y = self.interactor.GetEventPosition()
            poked = self.interactor.FindPokedRenderer(x, y)
            if self.quad is not None and poked is self.quad.GetRenderer(vtkDBSQuadView.Scene3D):
                handler()
        return forward

    def _build_panel(self):
        dock = QtWidgets.QDockWidget("Planning", self)
        dock.setFeatures(QtWidgets.QDockWidget.NoDockWidgetFeatures)
        panel = QtWidgets.QWidget()
        layout = QtWidgets.QVBoxLayout(panel)

        leads_box = QtWidgets.QGroupBox("Leads")
        leads_layout = QtWidgets.QVBoxLayout(leads_box)
        self.lead_list = QtWidgets.QListWidget()
        self.lead_list.setMaximumHeight(64)
        self.lead_list.currentRowChanged.connect(self.select_lead)
        self.lead_list.itemChanged.connect(self._visibility_changed)
        leads_layout.addWidget(self.lead_list)
        buttons = QtWidgets.QHBoxLayout()
        for text, slot in (("Add", self.add_lead), ("Duplicate", self.duplicate_lead),
                           ("Remove", self.remove_lead)):
            button = QtWidgets.QPushButton(text)
            button.clicked.connect(slot)
            buttons.addWidget(button)
        leads_layout.addLayout(buttons)
        layout.addWidget(leads_box)

        lead_box = QtWidgets.QGroupBox("Selected lead")
        form = QtWidgets.QFormLayout(lead_box)
        self.model_box = QtWidgets.QComboBox()
        self.model_box.addItems(catalogue.model_names())
        self.model_box.setSizeAdjustPolicy(QtWidgets.QComboBox.AdjustToMinimumContentsLengthWithIcon)
        self.model_box.setMinimumContentsLength(14)
        self.model_box.setCurrentText(DEFAULT_MODEL)
        self.model_box.currentTextChanged.connect(self._model_changed)
        form.addRow("Model", self.model_box)
        self.target_boxes = [_spin(-1000, 1000, 2, 0.5) for _ in range(3)]
        self.entry_boxes = [_spin(-1000, 1000, 2, 0.5) for _ in range(3)]
        for name, boxes in (("Target", self.target_boxes), ("Entry", self.entry_boxes)):
            row = QtWidgets.QHBoxLayout()
            for box in boxes:
                box.valueChanged.connect(self._trajectory_changed)
                row.addWidget(box)
            form.addRow(f"{name} R A S (mm)", row)
        self.rotation_box = _spin(-360, 360, 1, 5.0, " °")
        self.rotation_box.valueChanged.connect(self._trajectory_changed)
        form.addRow("Rotation", self.rotation_box)
        layout.addWidget(lead_box)

        contacts_box = QtWidgets.QGroupBox("Contacts")
        contacts_layout = QtWidgets.QVBoxLayout(contacts_box)
        self.contacts = QtWidgets.QTableWidget(0, 3)
        self.contacts.setHorizontalHeaderLabels(["state", "amplitude", "unit"])
        self.contacts.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.Stretch)
        self.contacts.verticalHeader().setDefaultSectionSize(24)
        self.contacts.setMinimumHeight(4 * 24 + 28)
        self.contacts.setSizeAdjustPolicy(QtWidgets.QAbstractScrollArea.AdjustToContents)
        contacts_layout.addWidget(self.contacts)
        layout.addWidget(contacts_box)

        field_box = QtWidgets.QGroupBox("Field")
        field_form = QtWidgets.QFormLayout(field_box)
        self.threshold_box = _spin(0.001, 1000, 3, 0.05, " V/mm")
        self.threshold_box.setValue(self.doc.vta_threshold)
        self.threshold_box.valueChanged.connect(self._threshold_changed)
        field_form.addRow("VTA threshold", self.threshold_box)
        self.field_label = QtWidgets.QLabel()
        self.field_label.setWordWrap(True)
        field_form.addRow(self.field_label)
        self.field_progress = QtWidgets.QProgressBar()
        self.field_progress.setRange(0, 100)
        self.field_progress.hide()
        field_form.addRow(self.field_progress)
        layout.addWidget(field_box)

        display_box = QtWidgets.QGroupBox("Display")
        display_form = QtWidgets.QFormLayout(display_box)
        self.window_boxes = [_spin(-1e6, 1e6, 1, 10.0) for _ in range(2)]
        row = QtWidgets.QHBoxLayout()
        for box in self.window_boxes:
            box.valueChanged.connect(self._window_changed)
            row.addWidget(box)
        display_form.addRow("Window (low, high)", row)
        self.convention_box = QtWidgets.QComboBox()
        self.convention_box.addItems(["radiological", "neurological"])
        self.convention_box.currentTextChanged.connect(self._convention_changed)
        display_form.addRow("Convention", self.convention_box)
        layout.addWidget(display_box)

        layout.addStretch(1)

        scroll = QtWidgets.QScrollArea()
        scroll.setWidget(panel)
        scroll.setWidgetResizable(True)
        scroll.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarAlwaysOff)
        # Always there: the panel's width (and the window's layout) does not
        # change when a group grows or shrinks (a progress bar, a long note).
        scroll.setVerticalScrollBarPolicy(QtCore.Qt.ScrollBarAlwaysOn)
        scroll.setMinimumWidth(380)
        scroll.setMaximumWidth(380)
        dock.setWidget(scroll)
        self.addDockWidget(QtCore.Qt.RightDockWidgetArea, dock)

    def _build_actions(self):
        toolbar = self.addToolBar("Edit")
        toolbar.setMovable(False)
        undo = self.undo_stack.createUndoAction(self, "Undo")
        undo.setShortcut("Ctrl+Z")
        redo = self.undo_stack.createRedoAction(self, "Redo")
        redo.setShortcut("Ctrl+Shift+Z")
        save = QtWidgets.QAction("Save", self)
        save.setShortcut("Ctrl+S")
        save.triggered.connect(self.save)
        for action in (undo, redo, save):
            toolbar.addAction(action)
        self.undo_action, self.redo_action = undo, redo
        toolbar.addSeparator()
        for text, slot in (("Save", self.save), ("Run", self.run_case), ("Cancel", self.cancel_run)):
            button = QtWidgets.QPushButton(text)
            button.clicked.connect(slot)
            setattr(self, f"{text.lower()}_button", button)
        # Save is the toolbar action; the button is kept for scripts and tests.
        toolbar.addWidget(self.run_button)
        toolbar.addWidget(self.cancel_button)
        self.cancel_button.setEnabled(False)
        self.run_progress = QtWidgets.QProgressBar()
        self.run_progress.setRange(0, 100)
        self.run_progress.setValue(0)
        self.run_progress.setMaximumWidth(220)
        toolbar.addWidget(self.run_progress)
        self.run_label = QtWidgets.QLabel(f"  Run writes into {self.outdir.name}/")
        self.run_label.setToolTip(str(self.outdir))
        toolbar.addWidget(self.run_label)

    # -- the views ----------------------------------------------------------

    def visible_leads(self):
        return [lead for lead, shown in zip(self.doc.leads, self.doc.visible) if shown]

    def selected_lead(self):
        if 0 <= self.selected < len(self.doc.leads):
            return self.doc.leads[self.selected]
        return None

    def _focus(self):
        lead = self.selected_lead()
        if lead is not None:
            return self.doc.focus_of(lead)
        dims = np.array(self.mri.GetDimensions())
        return (imageio.voxel_to_world(self.mri) @ np.append((dims - 1) / 2.0, 1.0))[:3]

    def rebuild_views(self):
        """(Re)builds the quad and trajectory views for the visible leads."""
        for overlay in self.overlays.values():
            overlay.remove()
        self.overlays = {}
        if self.quad is not None:
            for lead in range(self.quad.GetNumberOfLeads()):
                for viewport in range(4):
                    self.quad.GetLeadWidget(lead, viewport).Off()
            if self.quad.GetToggleButtons() is not None:
                self.quad.GetToggleButtons().Off()
            for viewport in range(4):
                self.render_window.RemoveRenderer(self.quad.GetRenderer(viewport))
        if self.trajectory is not None:
            for viewport in range(3):
                self.render_window.RemoveRenderer(self.trajectory.GetRenderer(viewport))
        leads = self.visible_leads()
        self.quad = leadviews.quad_view(self.mri, leads, self._focus(), size=None,
                                        zoom=SLICE_ZOOM, convention=self.convention,
                                        window=self.slice_window)
        self.quad.SetRenderWindow(self.render_window)
        rect = QUAD_RECT if leads else (0.0, 0.0, 1.0, 1.0)
        self.quad.SetViewportRectangle(*rect)
        self.quad.SetInteractor(self.interactor)
        self.quad.EnableInteraction()
        for index in range(len(leads)):
            for viewport in range(4):
                widget = self.quad.GetLeadWidget(index, viewport)
                widget.GetLeadRepresentation().SetConstraintModeToMoveParallel()
                widget.AddObserver("StartInteractionEvent", self._drag_started)
                widget.AddObserver("InteractionEvent", self._dragging)
                widget.AddObserver("EndInteractionEvent", self._drag_ended)
        self.trajectory = None
        if leads:
            selected = self.selected_lead()
            index = leads.index(selected) if selected in leads else 0
            self.trajectory = leadviews.trajectory_view(self.mri, leads, index, size=None,
                                                        convention=self.convention,
                                                        window=self.slice_window)
            self.trajectory.SetRenderWindow(self.render_window)
            self.trajectory.SetViewportRectangle(*TRAJECTORY_RECT)
        self._still_sample = None
        self.render(still=True, moved=True)
        for lead in leads:
            self._add_overlay(lead)
        self.render(still=True, moved=True)
        if self.slice_window is None:
            window = [0.0, 0.0]
            self.quad.GetSliceWindow(window)
            self._updating_panel = True
            for box, value in zip(self.window_boxes, window):
                box.setValue(value)
            self._updating_panel = False

    def _add_overlay(self, lead):
        live = self.lives.get(id(lead))
        if live is None or id(lead) in self.overlays or not self._shown(lead):
            return
        overlay = FieldOverlay(live)
        overlay.add_to_scene(self.quad.GetRenderer(vtkDBSQuadView.Scene3D))
        for viewport, plane in ((vtkDBSQuadView.Axial, self.quad.GetAxialPlane()),
                                (vtkDBSQuadView.Sagittal, self.quad.GetSagittalPlane()),
                                (vtkDBSQuadView.Coronal, self.quad.GetCoronalPlane())):
            overlay.add_to_slice(self.quad.GetRenderer(viewport), plane)
        if self.trajectory is not None:
            for viewport in range(3):
                overlay.add_to_slice(self.trajectory.GetRenderer(viewport),
                                     self.trajectory.GetSlicePlane(viewport))
        self.overlays[id(lead)] = overlay

    def _shown(self, lead):
        return any(lead is other for other in self.visible_leads())

    def render(self, still=False, moved=False):
        """Renders the window (the quad view's legend updated; the trajectory
        views re-placed when a lead `moved`). While the user edits, the 3D
        scene's ray caster casts a quarter of the rays (ImageSampleDistance
        2); after a pause (or `still`) one full-quality frame follows."""
        started = time.perf_counter()
        self._scene_quality(still)
        if moved and self.trajectory is not None:
            # Planes and cameras only: the one frame below shows them.
            self.trajectory.PlaceViews()
        self.quad.Render()
        self.last_render_seconds = time.perf_counter() - started
        if not still:
            self.still_timer.start(int(PAUSE_SECONDS * 1000))

    def _scene_quality(self, still):
        volumes = self.quad.GetRenderer(vtkDBSQuadView.Scene3D).GetVolumes()
        volumes.InitTraversal()
        volume = volumes.GetNextVolume()
        if volume is None:
            return
        mapper = volume.GetMapper()
        if hasattr(mapper, "SetImageSampleDistance"):
            if self._still_sample is None:
                self._still_sample = (mapper.GetImageSampleDistance(), mapper.GetSampleDistance())
            image, sample = self._still_sample
            mapper.SetImageSampleDistance(image if still else 2.0 * image)
            mapper.SetSampleDistance(sample if still else 2.0 * sample)

    # -- the live field -------------------------------------------------------

    def unit_settings(self, model):
        return livefield.UnitSettings.for_case(self.doc.case, model, **self.unit_overrides)

    def _start_live_fields(self):
        for lead in self.doc.leads:
            self._ensure_live(lead)
        self.update_field_label()

    def _ensure_live(self, lead):
        """A LiveField for `lead` when its model's unit fields are there;
        else starts computing them (another process)."""
        model = lead.GetModel().GetName()
        live = self.lives.get(id(lead))
        if live is not None and live.units.settings.model == model:
            return live
        if live is not None:
            self._drop_live(lead)
        units = self.units.get(model)
        if units is None:
            settings = self.unit_settings(model)
            path = self.cache_folder / f"unitfields-{settings.key(livefield.model_geometry(livefield.canonical_lead(model)))}.npz"
            if path.is_file():
                try:
                    units = livefield.UnitFields.load(path, settings, path.stem.split("-", 1)[1])
                    self.units[model] = units
                except livefield.LiveFieldError:
                    units = None
            if units is None:
                if model not in self.precomputing:
                    self.precomputing[model] = precompute(settings, self.cache_folder)
                return None
        live = livefield.LiveField(units, lead, self.doc.vta_threshold)
        self.lives[id(lead)] = live
        if self.quad is not None and self._shown(lead):
            self._add_overlay(lead)
        return live

    def _drop_live(self, lead):
        overlay = self.overlays.pop(id(lead), None)
        if overlay is not None:
            overlay.remove()
        self.lives.pop(id(lead), None)
        self.exact_shown.discard(id(lead))

    def poll_jobs(self):
        finished = []
        for model, job in self.precomputing.items():
            final = job.poll()
            if final is not None:
                finished.append((model, final))
        for model, (kind, value) in finished:
            del self.precomputing[model]
            if kind == "error":
                self.statusBar().showMessage(f"live field of {model}: {value}")
                continue
            settings = self.unit_settings(model)
            units, _ = livefield.unit_fields(settings, self.cache_folder)
            self.units[model] = units
            for lead in self.doc.leads:
                if lead.GetModel().GetName() == model:
                    self._ensure_live(lead)
            self.render()
        if self.exact_job is not None:
            job, lead, output = self.exact_job
            final = job.poll()
            if final is not None:
                self.exact_job = None
                live = self.lives.get(id(lead))
                if final[0] == "done" and live is not None and not job.cancelled:
                    live.magnitude[...] = np.load(output)
                    live._scalars.Modified()
                    live.image.Modified()
                    live._measure()
                    self.exact_shown.add(id(lead))
                    if id(lead) in self.overlays:
                        self.overlays[id(lead)].changed()
                    self.render()
                elif final[0] == "error":
                    self.statusBar().showMessage(f"exact field: {final[1]}")
        self.update_field_label()

    def update_field_label(self):
        lead = self.selected_lead()
        lines = []
        if self.precomputing:
            progress = max(job.progress for job in self.precomputing.values())
            lines.append("Live field: computing the unit fields of "
                         f"{', '.join(self.precomputing)} (first use of this model; cached "
                         "for later sessions)")
            self.field_progress.setValue(int(100 * progress))
            self.field_progress.show()
        elif self.exact_job is not None:
            lines.append("Exact solve on the patient mesh running (the live field stays "
                         "on screen until it is done)")
            self.field_progress.setValue(int(100 * self.exact_job[0].progress))
            self.field_progress.show()
        else:
            self.field_progress.hide()
        live = self.lives.get(id(lead)) if lead is not None else None
        if lead is not None and live is not None:
            if id(lead) in self.exact_shown:
                kind = "exact FEM solve of this lead (replaced the live field)"
            elif self.exact:
                kind = f"live, exact in {self.exact_why}"
            else:
                kind = f"live, APPROXIMATE ({self.exact_why}); the exact solve follows a pause"
            text = f"On screen: {kind}. VTA {live.vta_mm3:.1f} mm³ at {live.threshold:g} V/mm"
            if live.clipped:
                text += " (reaches the edge of the live field's lattice: larger in reality)"
            lines.append(text)
        elif lead is not None:
            lines.append("On screen: no field yet for this lead")
        self.field_label.setText("\n".join(lines))

    def start_exact_solve(self):
        """After a pause: the exact solve of the selected lead replaces an approximate live field."""
        lead = self.selected_lead()
        if self.exact or lead is None or id(lead) not in self.lives or self.exact_job is not None:
            return
        if all(lead.GetContactState(k) == vtkDBSLead.Off for k in range(lead.GetNumberOfContacts())):
            return
        live = self.lives[id(lead)]
        output = Path(tempfile.mkdtemp(prefix="dbsplan-exact-")) / "magnitude.npy"
        lattice = {"origin": live.units.origin, "dims": live.units.dims,
                   "spacing": live.units.spacing}
        options = self.doc.case.field_settings().__dict__
        self.exact_job = (exact_solve(lead_state(lead), options, lattice, output), lead, output)

    def _cancel_exact(self):
        if self.exact_job is not None:
            self.exact_job[0].cancel(wait=0.0)
            self.exact_job = None

    # -- edits ----------------------------------------------------------------

    def apply_lead(self, lead, state):
        """Sets a lead to a state (from an undo command) and updates everything."""
        apply_state(lead, state)
        self.lead_edited(lead)

    def lead_edited(self, lead):
        """After any change of a lead: its live field, the slices (when it
        moved), the panel, a frame."""
        self._cancel_exact()
        geometry = (tuple(lead.GetTarget()), tuple(lead.GetEntry()), lead.GetRotation())
        moved = self._geometry.get(id(lead)) != geometry
        self._geometry[id(lead)] = geometry
        stimulation = livefield.lead_stimulation(lead)
        stimulated = self._stimulation.get(id(lead)) != stimulation
        self._stimulation[id(lead)] = stimulation
        live = self._ensure_live(lead)
        if live is not None:
            overlay = self.overlays.get(id(lead))
            if stimulated or id(lead) in self.exact_shown:
                live.update()
                if overlay is not None:
                    overlay.changed()
            if overlay is not None:
                overlay.moved()
        self.exact_shown.discard(id(lead))
        if moved and lead is self.selected_lead():
            self.quad.SetFocus(*self.doc.focus_of(lead))
        self.refresh_panel()
        self.render(moved=moved)
        if not self.exact:
            self.pause_timer.start(int(PAUSE_SECONDS * 1000))

    def set_lead_list(self, leads, visible, selected):
        self.doc.leads = list(leads)
        self.doc.visible = list(visible)
        self.selected = selected if selected < len(leads) else len(leads) - 1
        for key in list(self.lives):
            if not any(id(lead) == key for lead in leads):
                self.lives.pop(key)
        self.rebuild_views()
        for lead in leads:
            self._ensure_live(lead)
        self.refresh_panel()
        self.render()

    def _list_state(self):
        return list(self.doc.leads), list(self.doc.visible), self.selected

    def add_lead(self):
        focus = self._focus() if self.selected_lead() is None else \
            np.array(self.selected_lead().GetTarget()) + [3.0, 0.0, 0.0]
        lead = self.doc.new_lead(self.model_box.currentText() or "Medtronic 3389", focus,
                                 np.asarray(focus) + [0.0, 20.0, 60.0])
        before = self._list_state()
        after = (before[0] + [lead], before[1] + [True], len(before[0]))
        self.undo_stack.push(LeadListEdit(self, before, after, "add lead"))

    def duplicate_lead(self):
        lead = self.selected_lead()
        if lead is None:
            return
        copy = self.doc.duplicate(lead)
        before = self._list_state()
        after = (before[0] + [copy], before[1] + [True], len(before[0]))
        self.undo_stack.push(LeadListEdit(self, before, after, "duplicate lead"))

    def remove_lead(self):
        if self.selected_lead() is None:
            return
        before = self._list_state()
        leads, visible = list(before[0]), list(before[1])
        del leads[self.selected], visible[self.selected]
        self.undo_stack.push(LeadListEdit(self, before, (leads, visible, max(0, self.selected - 1)),
                                          "remove lead"))

    def _visibility_changed(self, item):
        if self._updating_panel:
            return
        row = self.lead_list.row(item)
        shown = item.checkState() == QtCore.Qt.Checked
        if row < 0 or self.doc.visible[row] == shown:
            return
        before = self._list_state()
        visible = list(before[1])
        visible[row] = shown
        self.undo_stack.push(LeadListEdit(self, before, (before[0], visible, row),
                                          "show lead" if shown else "hide lead"))

    def select_lead(self, row):
        if self._updating_panel or row < 0 or row == self.selected:
            return
        self.selected = row
        lead = self.selected_lead()
        if self.trajectory is not None and self._shown(lead):
            self.trajectory.SetSelectedLead(self.visible_leads().index(lead))
        self.quad.SetFocus(*self.doc.focus_of(lead))
        self.refresh_panel()
        self.render()

    def _edit(self, lead, change, text, merge):
        before = lead_state(lead)
        after = lead_state(lead)
        change(after)
        if after != before:
            self.undo_stack.push(LeadEdit(self, lead, before, after, text, merge))

    def _trajectory_changed(self, _value=None):
        lead = self.selected_lead()
        if self._updating_panel or lead is None:
            return

        def change(state):
            state["target"] = [b.value() for b in self.target_boxes]
            state["entry"] = [b.value() for b in self.entry_boxes]
            state["rotation_deg"] = self.rotation_box.value()
        self._edit(lead, change, "move lead", "trajectory")

    def _model_changed(self, model):
        lead = self.selected_lead()
        if self._updating_panel or lead is None or not model:
            return

        def change(state):
            state["model"] = model
            count = catalogue.find_model(model).number_of_contacts
            state["contacts"] = [c for c in state["contacts"] if c["index"] < count]
        self._edit(lead, change, "change model", None)

    def _contact_changed(self, row):
        lead = self.selected_lead()
        if self._updating_panel or lead is None:
            return
        state_box = self.contacts.cellWidget(row, 0)
        amplitude_box = self.contacts.cellWidget(row, 1)
        unit_box = self.contacts.cellWidget(row, 2)

        def change(state):
            others = [c for c in state["contacts"] if c["index"] != row]
            if state_box.currentText() != "off":
                others.append({"index": row, "state": state_box.currentText(),
                               "amplitude": amplitude_box.value(), "unit": unit_box.currentText()})
            state["contacts"] = sorted(others, key=lambda c: c["index"])
        self._edit(lead, change, f"contact {row}", f"contact{row}")

    def set_contact(self, index, state, amplitude, unit="V"):
        """What the contacts table does for contact `index` (also for scripts)."""
        lead = self.selected_lead()

        def change(lead_state_):
            others = [c for c in lead_state_["contacts"] if c["index"] != index]
            if state != "off":
                others.append({"index": index, "state": state, "amplitude": float(amplitude),
                               "unit": unit})
            lead_state_["contacts"] = sorted(others, key=lambda c: c["index"])
        self._edit(lead, change, f"contact {index}", f"contact{index}")

    def _threshold_changed(self, value):
        if self._updating_panel:
            return
        self.undo_stack.push(ThresholdEdit(self, self.doc.vta_threshold, value))

    def set_threshold(self, value):
        self.doc.vta_threshold = float(value)
        for lead_id, live in self.lives.items():
            live.set_threshold(value)
            if lead_id in self.overlays:
                self.overlays[lead_id].changed()
        self._updating_panel = True
        self.threshold_box.setValue(value)
        self._updating_panel = False
        self.update_field_label()
        self.render()

    def _window_changed(self, _value):
        if self._updating_panel:
            return
        low, high = (b.value() for b in self.window_boxes)
        if high <= low:
            return
        self.slice_window = (low, high)
        self.quad.SetSliceWindow(low, high)
        if self.trajectory is not None:
            self.trajectory.SetSliceWindow(low, high)
        self.render()

    def _convention_changed(self, convention):
        if self._updating_panel or convention == self.convention:
            return
        self.convention = convention
        self.rebuild_views()

    # -- dragging in the views --------------------------------------------------

    def _drag_started(self, widget, _event):
        lead = widget.GetLeadRepresentation().GetLead()
        self.drag_before = (lead, lead_state(lead))

    def _dragging(self, widget, _event):
        lead = widget.GetLeadRepresentation().GetLead()
        overlay = self.overlays.get(id(lead))
        if overlay is not None:
            overlay.moved()
        self._cancel_exact()
        self.exact_shown.discard(id(lead))
        self.refresh_panel(trajectory_only=True)

    def _drag_ended(self, widget, _event):
        lead = widget.GetLeadRepresentation().GetLead()
        if self.drag_before is None or self.drag_before[0] is not lead:
            return
        before = self.drag_before[1]
        self.drag_before = None
        after = lead_state(lead)
        reselected = lead is not self.selected_lead()
        if reselected:
            self.selected = next(i for i, other in enumerate(self.doc.leads) if other is lead)
            if self.trajectory is not None and self._shown(lead):
                self.trajectory.SetSelectedLead(self.visible_leads().index(lead))
        if after != before:
            # The step's redo (lead_edited) draws the one frame of the release.
            self.undo_stack.push(LeadEdit(self, lead, before, after, "drag lead"))
        elif reselected:
            # A click on another lead's handle: the views follow it.
            self.quad.SetFocus(*self.doc.focus_of(lead))
            self.refresh_panel()
            self.render(moved=True)
        else:
            return  # nothing changed: the widget's own frame is the only one
        # vtkLineWidget2 renders again after this event: that frame would
        # only repeat the one just drawn (_skip_next_render).
        self._skip_next_render()

    def _skip_next_render(self):
        """The interactor's next Render() draws nothing (a widget's render
        right after the window drew the same frame); back on at its
        RenderEvent, or when the event loop runs again."""
        interactor = self.interactor
        if not interactor.GetEnableRender():
            return
        interactor.EnableRenderOff()

        def restore(*_args):
            if observer[0] is not None:
                interactor.RemoveObserver(observer[0])
                observer[0] = None
            interactor.EnableRenderOn()
        observer = [interactor.AddObserver("RenderEvent", restore)]
        QtCore.QTimer.singleShot(0, restore)

    # -- the panel ----------------------------------------------------------------

    def refresh_panel(self, trajectory_only=False):
        self._updating_panel = True
        try:
            lead = self.selected_lead()
            if not trajectory_only:
                texts = [f"{other.GetName()} — {other.GetModel().GetName()}"
                         for other in self.doc.leads]
                if [self.lead_list.item(i).text() for i in range(self.lead_list.count())] != texts:
                    self.lead_list.clear()
                    for text in texts:
                        item = QtWidgets.QListWidgetItem(text)
                        item.setFlags(item.flags() | QtCore.Qt.ItemIsUserCheckable)
                        self.lead_list.addItem(item)
                for i, shown in enumerate(self.doc.visible):
                    self.lead_list.item(i).setCheckState(
                        QtCore.Qt.Checked if shown else QtCore.Qt.Unchecked)
                self.lead_list.setCurrentRow(self.selected)
            if lead is None:
                self.contacts.setRowCount(0)
                return
            for box, value in zip(self.target_boxes, lead.GetTarget()):
                box.setValue(value)
            for box, value in zip(self.entry_boxes, lead.GetEntry()):
                box.setValue(value)
            self.rotation_box.setValue(lead.GetRotation())
            if trajectory_only:
                return
            model = lead.GetModel()
            self.model_box.setCurrentText(model.GetName())
            self.rotation_box.setEnabled(model.GetSegmentsPerRing() > 1)
            self._fill_contacts(lead)
        finally:
            self._updating_panel = False
        self.update_field_label()

    def _fill_contacts(self, lead):
        """The contacts table of `lead`: widgets made once per lead and model,
        then only their values set (a widget being edited stays alive)."""
        n = lead.GetNumberOfContacts()
        layout = (id(lead), lead.GetModel().GetName())
        if getattr(self, "_contacts_layout", None) != layout or self.contacts.rowCount() != n:
            self._contacts_layout = layout
            self.contacts.setRowCount(n)
            self.contacts.setVerticalHeaderLabels([str(k) for k in range(n)])
            for k in range(n):
                state = QtWidgets.QComboBox()
                state.addItems(STATES)
                amplitude = _spin(-25.5, 25.5, 2, 0.1)
                unit = QtWidgets.QComboBox()
                unit.addItems(UNITS)
                state.currentIndexChanged.connect(lambda _v, row=k: self._contact_changed(row))
                amplitude.valueChanged.connect(lambda _v, row=k: self._contact_changed(row))
                unit.currentIndexChanged.connect(lambda _v, row=k: self._contact_changed(row))
                self.contacts.setCellWidget(k, 0, state)
                self.contacts.setCellWidget(k, 1, amplitude)
                self.contacts.setCellWidget(k, 2, unit)
                self.contacts.setRowHeight(k, 24)
        for k in range(n):
            self.contacts.cellWidget(k, 0).setCurrentIndex(lead.GetContactState(k))
            self.contacts.cellWidget(k, 1).setValue(lead.GetContactAmplitude(k))
            self.contacts.cellWidget(k, 2).setCurrentIndex(
                0 if lead.GetContactUnit(k) == vtkDBSLead.Volt else 1)

    # -- save and run -----------------------------------------------------------

    def save(self, _checked=False, destination=None):
        """Writes the plan back to its case file (validated, atomic)."""
        try:
            path = self.doc.save(destination)
        except DBSPlanError as error:
            self.statusBar().showMessage(f"not saved: {error}")
            return None
        self.undo_stack.setClean()
        self.statusBar().showMessage(f"saved {path}")
        return path

    def run_case(self, _checked=False):
        """Runs the batch outputs of the plan as it is now (another process)."""
        if self.run_process is not None:
            return
        self.outdir.mkdir(parents=True, exist_ok=True)
        path = self.save(destination=self.outdir / f"{self.doc.case.name}.plan.json")
        if path is None:
            return
        process = QtCore.QProcess(self)
        process.setProcessChannelMode(QtCore.QProcess.MergedChannels)
        process.readyReadStandardOutput.connect(self._run_output)
        process.finished.connect(self._run_finished)
        self.run_process = process
        self.run_progress.setValue(0)
        self.run_label.setText(f"  running {path.name}")
        self.cancel_button.setEnabled(True)
        self.run_button.setEnabled(False)
        process.start(sys.executable, ["-m", "dbsplan", "run", str(path), "-o", str(self.outdir)])

    def _run_output(self):
        text = bytes(self.run_process.readAllStandardOutput()).decode("utf-8", "replace")
        for line in text.splitlines():
            line = line.strip()
            if line.startswith("[") and "/" in line.split("]")[0]:
                done, total = line[1:].split("]")[0].split("/")
                finished = int(done) if line.endswith(" s") else int(done) - 1
                self.run_progress.setValue(int(100 * finished / max(1, int(total))))
                self.run_label.setText(line)
            elif line:
                self.run_label.setText(line)

    def _run_finished(self, code, _status):
        self.run_process = None
        self.cancel_button.setEnabled(False)
        self.run_button.setEnabled(True)
        if code == 0:
            self.run_progress.setValue(100)
            self.run_label.setText(f"  done: outputs and report.md in {self.outdir}")
        else:
            self.run_label.setText(f"run stopped (exit code {code}): {self.run_label.text()}")

    def cancel_run(self, _checked=False):
        if self.run_process is not None:
            self.run_process.terminate()

    def closeEvent(self, event):
        for job in self.precomputing.values():
            job.cancel(wait=0.5)
        self._cancel_exact()
        if self.run_process is not None:
            self.run_process.kill()
            self.run_process.waitForFinished(2000)
        self.vtk_widget.Finalize()
        super().closeEvent(event)


def main(case_path, outdir=None) -> int:
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    window = PlannerWindow(case_path, outdir)
    window.show()
    window.vtk_widget.Initialize()
    return app.exec_()
