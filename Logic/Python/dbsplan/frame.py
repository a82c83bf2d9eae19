# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Stereotactic frame coordinates (Leksell convention) and frame geometries.

Three coordinate systems meet here (Documentation/Registration.md):

* world millimetres of an image (RAS: +x right, +y anterior, +z superior);
* frame millimetres: the same RAS axis senses, but fixed to the frame, with
  the origin at the frame's centre. A frame registration gives the CT's
  ``ct_to_frame`` (CT world mm -> frame mm);
* Leksell coordinates, which a surgeon sets on a Leksell G frame: X, Y, Z in
  mm with the frame centre at (100, 100, 100), X growing towards the
  patient's left, Y towards anterior, Z towards inferior. So
  X = 100 - x, Y = 100 + y, Z = 100 - z in frame millimetres.

Trajectory angles (the arc system rotates about the frame's X axis; Sedrak
et al., "Coordinate systems for navigating stereotactic space", Cureus
12(6):e8578, 2020, Fig. 1: the ring angle is a rotation about x, the arc
angle one about y). With d the unit vector from the target towards the entry
in Leksell axes (X, Y, Z):

* ring angle = atan2(-d_Z, d_Y): 90 deg is a vertical trajectory, less than
  90 deg leans the entry anteriorly (typical STN ring angles 60-75 deg);
* arc angle = acos(d_X): 90 deg lies in the ring's sagittal plane, less than
  90 deg leans the entry towards the patient's left (X larger), more than
  90 deg towards the right.

so d = (cos arc, sin arc cos ring, -sin arc sin ring). The sense of the arc
angle differs between frame generations and software (some count it from
the other side): check it against the frame's manual before use.

A frame geometry file (``Resources/Frames/*.json``) lists the localiser rods
as straight segments in frame millimetres: ``{"name", "description",
"rods": [{"name", "from": [x,y,z], "to": [x,y,z], "radius"}]}``.
"""
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import List, Sequence, Tuple

import numpy as np

from .errors import DBSPlanError
from .resources import resource_dir

#: Leksell coordinates of the frame centre.
LEKSELL_CENTRE = 100.0
#: frame mm -> Leksell: X = 100 - x, Y = 100 + y, Z = 100 - z.
_SIGNS = np.array([-1.0, 1.0, -1.0])


class FrameError(DBSPlanError, ValueError):
    """A frame geometry file or frame coordinate that cannot be used."""


@dataclass
class Rod:
    name: str
    start: np.ndarray  #: frame mm
    end: np.ndarray    #: frame mm
    radius: float      #: mm

    @property
    def direction(self) -> np.ndarray:
        d = self.end - self.start
        return d / np.linalg.norm(d)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))


@dataclass
class FrameGeometry:
    name: str
    description: str
    rods: List[Rod]
    path: Path


def leksell_from_frame_mm(p: Sequence[float]) -> np.ndarray:
    """Frame millimetres (RAS senses, origin at the centre) -> Leksell X, Y, Z."""
    return LEKSELL_CENTRE + _SIGNS * np.asarray(p, dtype=float)


def frame_mm_from_leksell(xyz: Sequence[float]) -> np.ndarray:
    """Leksell X, Y, Z -> frame millimetres."""
    return _SIGNS * (np.asarray(xyz, dtype=float) - LEKSELL_CENTRE)


def _apply(m: np.ndarray, p) -> np.ndarray:
    return (np.asarray(m, float) @ np.append(np.asarray(p, float), 1.0))[:3]


def leksell_from_world(p, world_to_frame: np.ndarray) -> np.ndarray:
    """World mm of an image -> Leksell, through that image's world->frame matrix."""
    return leksell_from_frame_mm(_apply(world_to_frame, p))


def world_from_leksell(xyz, world_to_frame: np.ndarray) -> np.ndarray:
    """Leksell -> world mm of the image whose world->frame matrix is given."""
    return _apply(np.linalg.inv(np.asarray(world_to_frame, float)), frame_mm_from_leksell(xyz))


def ring_arc_deg(target_leksell, entry_leksell) -> Tuple[float, float]:
    """(ring, arc) in degrees of the trajectory from the target towards the entry."""
    d = np.asarray(entry_leksell, float) - np.asarray(target_leksell, float)
    n = np.linalg.norm(d)
    if n == 0:
        raise FrameError("target and entry are the same point: no trajectory angles")
    d /= n
    ring = math.degrees(math.atan2(-d[2], d[1]))
    arc = math.degrees(math.acos(max(-1.0, min(1.0, d[0]))))
    return ring, arc


def entry_from_ring_arc(target_leksell, ring_deg: float, arc_deg: float,
                        distance_mm: float) -> np.ndarray:
    """The Leksell point `distance_mm` from the target along the ring/arc trajectory."""
    r, a = math.radians(ring_deg), math.radians(arc_deg)
    d = np.array([math.cos(a), math.sin(a) * math.cos(r), -math.sin(a) * math.sin(r)])
    return np.asarray(target_leksell, float) + distance_mm * d


def lead_in_frame(target_world, entry_world, mri_to_frame: np.ndarray) -> dict:
    """A lead's target and entry (MRI world mm) in Leksell coordinates, with
    the ring and arc angles of its trajectory: what is set on the frame."""
    target = leksell_from_world(target_world, mri_to_frame)
    entry = leksell_from_world(entry_world, mri_to_frame)
    ring, arc = ring_arc_deg(target, entry)
    return {"target": target, "entry": entry, "ring_deg": ring, "arc_deg": arc}


def _vector3(value, where: str) -> np.ndarray:
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                       for v in value)):
        raise FrameError(f"{where}: expected 3 finite numbers, got {json.dumps(value)[:60]}")
    return np.array(value, dtype=float)


def load_geometry(name_or_path) -> FrameGeometry:
    """A frame geometry by file path or by name in Resources/Frames (without .json)."""
    path = Path(name_or_path)
    if not path.suffix:
        path = resource_dir() / "Frames" / f"{name_or_path}.json"
    if not path.is_file():
        known = sorted(p.stem for p in (resource_dir() / "Frames").glob("*.json"))
        raise FrameError(f"{path}: no such frame geometry (bundled: {', '.join(known)})")
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise FrameError(f"{path}: not a JSON frame geometry ({error})") from None
    if not isinstance(data, dict) or not isinstance(data.get("rods"), list) or len(data["rods"]) < 2:
        raise FrameError(f"{path}: rods: expected an array of at least 2 rods")
    rods = []
    for i, rod in enumerate(data["rods"]):
        where = f"{path}: rods[{i}]"
        if not isinstance(rod, dict):
            raise FrameError(f"{where}: expected an object")
        start, end = _vector3(rod.get("from"), f"{where}.from"), _vector3(rod.get("to"), f"{where}.to")
        if np.linalg.norm(end - start) < 10.0:
            raise FrameError(f"{where}: the rod is {np.linalg.norm(end - start):.1f} mm long; at least 10 mm")
        radius = rod.get("radius", 2.0)
        if not isinstance(radius, (int, float)) or not 0 < radius <= 20:
            raise FrameError(f"{where}.radius: {radius!r} is outside (0, 20] mm")
        rods.append(Rod(str(rod.get("name", f"rod{i}")), start, end, float(radius)))
    return FrameGeometry(str(data.get("name", path.stem)), str(data.get("description", "")), rods, path)
