"""The electrode catalogue: one JSON file per lead model in Resources/Electrodes."""
from dataclasses import dataclass
from functools import lru_cache
from typing import Dict, List, Tuple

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

    @property
    def number_of_contacts(self) -> int:
        return len(self.contacts)

    @property
    def active_length_mm(self) -> float:
        """From the tip end to the proximal edge of the last contact."""
        return max(start + length for _, start, length in self.contacts)


@lru_cache(maxsize=1)
def catalogue() -> Dict[str, ElectrodeModel]:
    models = {}
    for path in sorted(resource("Electrodes").glob("*.json")):
        data = load_json(path)
        model = ElectrodeModel(
            name=data["name"],
            manufacturer=data["manufacturer"],
            diameter_mm=float(data["diameter_mm"]),
            tip_shape=data["tip"]["shape"],
            tip_length_mm=float(data["tip"]["length_mm"]),
            contacts=tuple((c["name"], float(c["start_mm"]), float(c["length_mm"]))
                           for c in data["contacts"]),
            source=data["source"],
        )
        models[model.name] = model
    return models


def model_names() -> List[str]:
    return sorted(catalogue())


def find_model(name: str) -> ElectrodeModel:
    models = catalogue()
    if name not in models:
        raise KeyError(f"unknown electrode model '{name}'; known models: {', '.join(model_names())}")
    return models[name]
