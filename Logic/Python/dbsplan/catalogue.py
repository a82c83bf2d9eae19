"""The electrode catalogue: one JSON file per lead model in Resources/Electrodes."""
from dataclasses import dataclass
from functools import lru_cache
from typing import Dict, List, Optional, Tuple

from .errors import CatalogueError
from .resources import load_json, resource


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


def _check(model: ElectrodeModel, path) -> None:
    """The same rules vtkDBSElectrodeModel checks in C++ (README.md of the catalogue)."""
    def fail(message):
        raise CatalogueError(f"{path}: {model.name}: {message}")
    r = model.radius_mm
    if not model.diameter_mm > 0:
        fail(f"diameter_mm must be positive, got {model.diameter_mm}")
    if model.tip_shape != "hemisphere":
        fail(f"tip.shape {model.tip_shape!r} is not supported (only 'hemisphere')")
    if not model.contacts:
        fail("has no contacts")
    intervals: Dict[Tuple[float, float], list] = {}
    for (name, start, length), segment in zip(model.contacts, model.segments):
        if not length > 0 or start < 0:
            fail(f"contact {name}: start_mm {start} / length_mm {length} must be >= 0 / > 0")
        if start != 0 and start < r:
            fail(f"contact {name}: start_mm {start} lies on the tip cap (radius {r})")
        if start == 0 and length < r:
            fail(f"contact {name}: an active tip must be at least the radius ({r}) long")
        if segment is not None and not 0 < segment[1] < 360:
            fail(f"contact {name}: angle_extent_deg {segment[1]} must be in (0, 360)")
        intervals.setdefault((start, start + length), []).append((name, segment))
    spans = sorted(intervals)
    for (a0, a1), (b0, b1) in zip(spans, spans[1:]):
        if b0 < a1:
            fail(f"contacts overlap along the axis: [{a0}, {a1}] and [{b0}, {b1}] mm")
    for (a0, a1), members in intervals.items():
        rings = [n for n, seg in members if seg is None]
        if rings and len(members) > 1:
            fail(f"ring contact {rings[0]} shares [{a0}, {a1}] mm with other contacts")
        if not rings and len(members) != model.segments_per_ring:
            fail(f"[{a0}, {a1}] mm holds {len(members)} segments, segments_per_ring is "
                 f"{model.segments_per_ring}")
        arcs = sorted((seg[0] % 360.0, seg[1]) for _, seg in members if seg is not None)
        for i, (start, extent) in enumerate(arcs):
            following = arcs[(i + 1) % len(arcs)][0] + (360.0 if i + 1 == len(arcs) else 0.0)
            if len(arcs) > 1 and start + extent > following + 1e-9:
                fail(f"segments at [{a0}, {a1}] mm overlap in angle")


def load_model(path) -> ElectrodeModel:
    data = load_json(path)
    contacts = data["contacts"]
    model = ElectrodeModel(
        name=data["name"],
        manufacturer=data["manufacturer"],
        diameter_mm=float(data["diameter_mm"]),
        tip_shape=data["tip"]["shape"],
        tip_length_mm=float(data["tip"]["length_mm"]),
        contacts=tuple((c["name"], float(c["start_mm"]), float(c["length_mm"])) for c in contacts),
        source=data["source"],
        segments=tuple((float(c["angle_start_deg"]), float(c["angle_extent_deg"]))
                       if "angle_extent_deg" in c else None for c in contacts),
        segments_per_ring=int(data.get("segments_per_ring", 1)),
    )
    _check(model, path)
    return model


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
