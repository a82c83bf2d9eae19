"""The electrode catalogue: one JSON file per lead model in Resources/Electrodes,
parsed and checked by the C++ vtkDBSElectrodeModel (DBS::Core); this module
holds its figures as plain Python values."""
from dataclasses import dataclass
from functools import lru_cache
from typing import Dict, List, Optional, Tuple

from .errors import CatalogueError
from .resources import resource
from .vtkDBSCore import vtkDBSElectrodeModel


@dataclass(frozen=True)
class ElectrodeModel:
    name: str
    manufacturer: str
    diameter_mm: float
    tip_shape: str
    tip_length_mm: float
    contacts: Tuple[Tuple[str, float, float], ...]  # (name, start_mm, length_mm) from the tip
    source: str
    #: Per contact: (angle_start_deg, angle_extent_deg) for a segment, None for a ring.
    segments: Tuple[Optional[Tuple[float, float]], ...] = ()
    segments_per_ring: int = 1

    @property
    def radius_mm(self) -> float:
        return self.diameter_mm / 2.0

    @property
    def directional(self) -> bool:
        return self.segments_per_ring > 1

    @property
    def number_of_contacts(self) -> int:
        return len(self.contacts)

    @property
    def active_length_mm(self) -> float:
        """From the tip end to the proximal edge of the last contact."""
        return max(start + length for _, start, length in self.contacts)


def _from_cxx(cxx) -> ElectrodeModel:
    """The figures of a loaded vtkDBSElectrodeModel as an ElectrodeModel."""
    n = cxx.GetNumberOfContacts()
    return ElectrodeModel(
        name=cxx.GetName(),
        manufacturer=cxx.GetManufacturer(),
        diameter_mm=cxx.GetDiameter(),
        tip_shape=cxx.GetTipShape(),
        tip_length_mm=cxx.GetTipLength(),
        contacts=tuple((cxx.GetContactName(k), cxx.GetContactStart(k), cxx.GetContactLength(k))
                       for k in range(n)),
        source=cxx.GetSource(),
        segments=tuple((cxx.GetContactAngleStart(k), cxx.GetContactAngleExtent(k))
                       if cxx.IsContactSegment(k) else None for k in range(n)),
        segments_per_ring=cxx.GetSegmentsPerRing(),
    )


def load_model(path) -> ElectrodeModel:
    """One catalogue file, read and checked by vtkDBSElectrodeModel (the rules
    of Resources/Electrodes/README.md); a broken file raises CatalogueError."""
    cxx = vtkDBSElectrodeModel()
    # The message is raised here, not printed by VTK.
    cxx.AddObserver("ErrorEvent", lambda obj, event: None)
    if not cxx.LoadFile(str(path)):
        raise CatalogueError(cxx.GetErrorMessage())
    return _from_cxx(cxx)


@lru_cache(maxsize=1)
def catalogue() -> Dict[str, ElectrodeModel]:
    models = {}
    for path in sorted(resource("Electrodes").glob("*.json")):
        model = load_model(path)
        models[model.name] = model
    return models


def model_names() -> List[str]:
    return sorted(catalogue())


def find_model(name: str) -> ElectrodeModel:
    models = catalogue()
    if name not in models:
        raise KeyError(f"unknown electrode model '{name}'; known models: {', '.join(model_names())}")
    return models[name]
