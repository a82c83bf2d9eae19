# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The quality report of a tetrahedral mesh: its figures as a dict
(mesh_quality.json) and as markdown (mesh_quality.md, a section of report.md).

The quality figures (all numpy over vtkDBSTetraMesher's two outputs):

- dihedral angles: for each tetrahedron the six angles between pairs of
  faces, pi minus the angle between their outward normals;
- radius-edge ratio: circumradius / shortest edge (sqrt(6)/4 = 0.612 for the
  regular tetrahedron; CGAL bounds it by CellRadiusEdgeRatio before the
  optimisers);
- volume per label against the label image's voxel volume (voxel count times
  voxel volume) and, for lead labels, against the exact catalogue volume;
- contact surface area: the triangles between a contact and any non-lead
  label, against the catalogue's lateral area 2 pi r (s1 - s0) * arc / 360
  (exact also on the hemispherical tip, a zone of a sphere);
- watertightness of each subdomain: its boundary triangles, oriented out of
  it, must pair every directed edge with its reverse;
- connected components: the face-connected components of each label's
  tetrahedra against the image's 6-connected components of that label and,
  for leads, every catalogue piece (tip, contacts, insulation gaps, segments)
  must hold tetrahedra of its label — a piece can go missing while its label
  exists elsewhere, which the per-label volumes do not show.
"""
import math
from typing import Dict, List

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkImagingMorphological import vtkImageConnectivityFilter

from . import catalogue, imageio
from . import leads as lead_module
from .vtkDBSCore import vtkDBSLeadGeometry

#: Radius-edge histogram bin edges (the regular tetrahedron is at 0.612).
RADIUS_EDGE_BINS = [0.6, 0.7, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, math.inf]


def arrays(grid, boundary):
    points = vtk_to_numpy(grid.GetPoints().GetData()).astype(float)
    tets = vtk_to_numpy(grid.GetCells().GetConnectivityArray()).reshape(-1, 4).astype(np.int64)
    labels = vtk_to_numpy(grid.GetCellData().GetArray("label")).astype(np.int64)
    if boundary is not None and boundary.GetNumberOfCells() > 0:
        tris = vtk_to_numpy(boundary.GetPolys().GetConnectivityArray()).reshape(-1, 3).astype(np.int64)
        pairs = vtk_to_numpy(boundary.GetCellData().GetArray("labels")).reshape(-1, 2).astype(np.int64)
    else:
        tris, pairs = np.zeros((0, 3), np.int64), np.zeros((0, 2), np.int64)
    return points, tets, labels, tris, pairs


def label_names(data) -> List[str]:
    names = data.GetFieldData().GetAbstractArray("LabelNames")
    if names is None:
        return []
    return [names.GetValue(i) for i in range(names.GetNumberOfValues())]


def tetra_volumes(points, tets):
    a, b, c, d = (points[tets[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0


def dihedral_angles(points, tets):
    """(n, 6) dihedral angles in degrees."""
    v = [points[tets[:, k]] for k in range(4)]
    normals = []
    for k in range(4):
        i, j, l = [m for m in range(4) if m != k]
        n = np.cross(v[j] - v[i], v[l] - v[i])
        # Outward: away from the opposite vertex.
        flip = np.einsum("ij,ij->i", n, v[k] - v[i]) > 0
        n[flip] *= -1
        normals.append(n / np.linalg.norm(n, axis=1, keepdims=True))
    angles = []
    for a in range(4):
        for b in range(a + 1, 4):
            cos = np.clip(np.einsum("ij,ij->i", normals[a], normals[b]), -1.0, 1.0)
            angles.append(180.0 - np.degrees(np.arccos(cos)))
    return np.stack(angles, axis=1)


def radius_edge_ratios(points, tets):
    p0 = points[tets[:, 0]]
    a, b, c = (points[tets[:, k]] - p0 for k in (1, 2, 3))
    aa, bb, cc = (np.einsum("ij,ij->i", x, x) for x in (a, b, c))
    num = (aa[:, None] * np.cross(b, c) + bb[:, None] * np.cross(c, a)
           + cc[:, None] * np.cross(a, b))
    den = 2.0 * np.einsum("ij,ij->i", a, np.cross(b, c))
    radius = np.linalg.norm(num, axis=1) / np.abs(den)
    edges = [points[tets[:, i]] - points[tets[:, j]] for i, j in
             ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))]
    shortest = np.min(np.stack([np.linalg.norm(e, axis=1) for e in edges], axis=1), axis=1)
    return radius / shortest


def triangle_areas(points, tris):
    a, b, c = (points[tris[:, k]] for k in range(3))
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def unmatched_edges(tris_oriented) -> int:
    """Directed edges without their reverse (0 for a closed oriented surface)."""
    if len(tris_oriented) == 0:
        return 0
    e = np.concatenate([tris_oriented[:, [0, 1]], tris_oriented[:, [1, 2]], tris_oriented[:, [2, 0]]])
    n = int(e.max()) + 1
    forward = e[:, 0] * n + e[:, 1]
    backward = e[:, 1] * n + e[:, 0]
    f_keys, f_counts = np.unique(forward, return_counts=True)
    b_keys, b_counts = np.unique(backward, return_counts=True)
    keys = np.union1d(f_keys, b_keys)
    fc = np.zeros(len(keys), np.int64)
    bc = np.zeros(len(keys), np.int64)
    fc[np.searchsorted(keys, f_keys)] = f_counts
    bc[np.searchsorted(keys, b_keys)] = b_counts
    return int(np.abs(fc - bc).sum() // 2)


def mesh_components(tets, labels) -> Dict[int, np.ndarray]:
    """label -> cell counts of its face-connected components (largest first)."""
    n = len(tets)
    if n == 0:
        return {}
    faces = np.sort(np.concatenate([tets[:, [1, 2, 3]], tets[:, [0, 2, 3]], tets[:, [0, 1, 3]],
                                    tets[:, [0, 1, 2]]]), axis=1)
    owner = np.tile(np.arange(n), 4)
    order = np.lexsort(faces.T[::-1])
    faces, owner = faces[order], owner[order]
    same = np.all(faces[1:] == faces[:-1], axis=1)
    a, b = owner[:-1][same], owner[1:][same]
    keep = labels[a] == labels[b]
    a, b = a[keep], b[keep]
    parent = np.arange(n)
    while True:  # hooking and pointer jumping until every edge joins one root
        pa, pb = parent[a], parent[b]
        differ = pa != pb
        if not differ.any():
            break
        low, high = np.minimum(pa[differ], pb[differ]), np.maximum(pa[differ], pb[differ])
        np.minimum.at(parent, high, low)
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
    result = {}
    for value in np.unique(labels):
        roots = parent[labels == value]
        _, sizes = np.unique(roots, return_counts=True)
        result[int(value)] = np.sort(sizes)[::-1]
    return result


def image_components(label_image, value) -> int:
    """6-connected components of one label in the image."""
    f = vtkImageConnectivityFilter()
    f.SetInputData(label_image)
    f.SetScalarRange(value, value)
    f.SetExtractionModeToAllRegions()
    f.Update()
    return int(f.GetNumberOfExtractedRegions())


def _lead_frame(vtk_lead):
    frame = {"target": np.array(vtk_lead.GetTarget(), float)}
    for key, getter in (("axis", vtk_lead.GetAxis), ("e1", vtk_lead.GetReferenceDirection),
                        ("e2", vtk_lead.GetSecondDirection)):
        v = [0.0, 0.0, 0.0]
        getter(v)
        frame[key] = np.array(v, float)
    frame["radius"] = vtk_lead.GetModel().GetRadius()
    return frame


def _label_at(label_image, points):
    """Nearest-voxel labels of world points (0 outside the image)."""
    values = imageio.scalars(label_image).reshape(-1)
    dims = np.array(label_image.GetDimensions())
    origin = np.array(label_image.GetOrigin())
    spacing = np.array(label_image.GetSpacing())
    m = label_image.GetDirectionMatrix()
    direction = np.array([[m.GetElement(i, j) for j in range(3)] for i in range(3)])
    ijk = np.rint(((np.atleast_2d(points) - origin) @ direction) / spacing).astype(np.int64)
    inside = np.all((ijk >= 0) & (ijk < dims), axis=1)
    result = np.zeros(len(ijk), np.int64)
    i = ijk[inside]
    result[inside] = values[i[:, 0] + dims[0] * (i[:, 1] + dims[1] * i[:, 2])]
    return result


def lead_piece_report(points, tets, labels, names, leads, label_image=None) -> List[dict]:
    """Every piece of every lead (vtkDBSLeadGeometry's, as vtkDBSTetraMesher
    seeds and checks them): its label, whether its centre is
    in the meshed domain (the image is not 0 there) and how many tetrahedra of
    its label have their centroid in it (within half the label's median edge)."""
    index = {name: value for value, name in enumerate(names)}
    centroids = points[tets].mean(axis=1)
    rows = []
    for lead in leads:
        base = index.get(f"{lead.name}/insulation")
        if base is None or not hasattr(lead, "target"):
            continue  # not a lead of this mesh, or no geometry to check against
        vlead = lead_module.vtk_lead(lead)
        f = _lead_frame(vlead)
        geometry = vtkDBSLeadGeometry()
        geometry.Build(vlead, base)
        for i in range(geometry.GetNumberOfPieces()):
            piece = {"s0": geometry.GetPieceStart(i), "s1": geometry.GetPieceEnd(i),
                     "a0": geometry.GetPieceAngleStart(i), "a1": geometry.GetPieceAngleEnd(i)}
            label = geometry.GetPieceLabel(i)
            mask = labels == label
            cells = tets[mask]
            if len(cells):
                edges = np.linalg.norm(points[cells[:, 0]] - points[cells[:, 1]], axis=1)
                margin = 0.5 * float(np.median(edges))
            else:
                margin = 0.0
            d = centroids[mask] - f["target"]
            s = d @ f["axis"]
            angle = np.degrees(np.arctan2(d @ f["e2"], d @ f["e1"])) % 360.0
            inside = (s >= piece["s0"] - margin) & (s <= piece["s1"] + margin)
            if piece["a1"] - piece["a0"] < 360.0:
                slack = np.degrees(margin / f["radius"])
                rel = (angle - (piece["a0"] - slack)) % 360.0
                inside &= rel <= (piece["a1"] - piece["a0"] + 2 * slack)
            centre = [0.0, 0.0, 0.0]
            geometry.GetPieceCentre(i, centre)
            in_domain = bool(_label_at(label_image, centre)[0] != 0) if label_image is not None else True
            name = names[label] if label < len(names) else str(label)
            arc = "" if piece["a1"] - piece["a0"] >= 360.0 else f", {piece['a0']:g}–{piece['a1']:g}°"
            rows.append({"lead": lead.name, "label": int(label), "name": name,
                         "piece": f"s {piece['s0']:g}–{piece['s1']:g} mm{arc}",
                         "in_domain": in_domain, "cells": int(inside.sum()),
                         "missing": bool(in_domain and not inside.any())})
    return rows


# -- the report ---------------------------------------------------------------------

def lead_parts(names: List[str], leads) -> Dict[int, dict]:
    """label -> {lead, part, contact index, exact area and volume} for lead labels
    named as vtkDBSLeadVoxelizer names them, with the case leads' models."""
    by_name = {lead.name: lead for lead in leads}
    parts = {}
    for value, name in enumerate(names):
        if "/" not in name:
            continue
        lead_name, part = name.split("/", 1)
        lead = by_name.get(lead_name)
        if lead is None:
            continue
        model = catalogue.find_model(lead.model)
        r = model.radius_mm
        entry = {"lead": lead_name, "part": part, "model": model.name}
        if part.startswith("contact "):
            contact = part[len("contact "):]
            k = [c[0] for c in model.contacts].index(contact) if contact in [c[0] for c in model.contacts] else None
            if k is not None:
                _, start, length = model.contacts[k]
                arc = model.segments[k][1] if model.segments and model.segments[k] else 360.0
                entry["contact"] = k
                entry["catalogue_area"] = 2.0 * math.pi * r * length * arc / 360.0
                # Volume of the capsule slice [start, start + length] times the arc fraction.
                entry["catalogue_volume"] = _capsule_volume(r, start, start + length) * arc / 360.0
        parts[value] = entry
    return parts


def _capsule_volume(r, s0, s1):
    """Volume of the lead solid between axial positions s0 < s1 (tip hemisphere
    of radius r from s = 0 to r, cylinder above)."""
    def below(s):  # volume from the tip end up to s
        if s <= r:
            h = s
            return math.pi * h * h * (r - h / 3.0)  # spherical cap of height h
        return 2.0 / 3.0 * math.pi * r ** 3 + math.pi * r * r * (s - r)
    return below(s1) - below(s0)


def quality(grid, boundary, label_image=None, leads=()) -> dict:
    points, tets, labels, tris, pairs = arrays(grid, boundary)
    names = label_names(grid)
    volumes = tetra_volumes(points, tets)
    dihedral = dihedral_angles(points, tets)
    ratios = radius_edge_ratios(points, tets)
    counts, voxel_volume = {}, None
    if label_image is not None:
        values = imageio.scalars(label_image).astype(np.int64)
        s = label_image.GetSpacing()
        voxel_volume = s[0] * s[1] * s[2]
        ids, n = np.unique(values, return_counts=True)
        counts = dict(zip(ids.tolist(), n.tolist()))
    parts = lead_parts(names, leads)
    lead_labels = set(parts)
    rows = []
    for value in sorted(set(labels.tolist()) | {k for k in counts if k != 0}):
        mask = labels == value
        row = {"label": int(value), "name": names[value] if value < len(names) else "",
               "cells": int(mask.sum()), "volume_mm3": float(volumes[mask].sum()),
               "min_dihedral_deg": float(dihedral[mask].min()) if mask.any() else None,
               "max_dihedral_deg": float(dihedral[mask].max()) if mask.any() else None}
        if voxel_volume is not None:
            row["voxel_volume_mm3"] = counts.get(value, 0) * voxel_volume
            row["relative_error_vs_voxels"] = ((row["volume_mm3"] - row["voxel_volume_mm3"])
                                               / row["voxel_volume_mm3"]) if row["voxel_volume_mm3"] else None
        exact = parts.get(value, {}).get("catalogue_volume")
        if exact:
            row["catalogue_volume_mm3"] = exact
            row["relative_error_vs_catalogue"] = (row["volume_mm3"] - exact) / exact
        # Watertightness: the label's triangles oriented out of it.
        first, second = pairs[:, 0] == value, pairs[:, 1] == value
        oriented = np.concatenate([tris[first], tris[second][:, [0, 2, 1]]])
        row["boundary_triangles"] = int(len(oriented))
        row["unmatched_edges"] = unmatched_edges(oriented)
        row["watertight"] = bool(len(oriented) > 0 and row["unmatched_edges"] == 0)
        rows.append(row)
    components = mesh_components(tets, labels)
    for row in rows:
        sizes = components.get(row["label"], np.zeros(0, np.int64))
        row["mesh_components"] = int(len(sizes))
        row["component_cells"] = sizes[:8].tolist()
        if label_image is not None and row["label"] not in lead_labels:
            row["image_components"] = image_components(label_image, row["label"])
    pieces = lead_piece_report(points, tets, labels, names, leads, label_image)
    missing = [r for r in rows if "image_components" in r and r["mesh_components"] < r["image_components"]]
    contacts = []
    areas = triangle_areas(points, tris)
    for value, part in sorted(parts.items()):
        if "catalogue_area" not in part:
            continue
        other = np.where(pairs[:, 0] == value, pairs[:, 1], np.where(pairs[:, 1] == value, pairs[:, 0], -1))
        outer = (other >= 0) & ~np.isin(other, list(lead_labels))
        area = float(areas[outer].sum())
        contacts.append({"label": value, "lead": part["lead"], "part": part["part"],
                         "model": part["model"], "mesh_area_mm2": area,
                         "catalogue_area_mm2": part["catalogue_area"],
                         "relative_error": (area - part["catalogue_area"]) / part["catalogue_area"]})
    hist, _ = np.histogram(ratios, bins=[0.0] + RADIUS_EDGE_BINS)
    outer_tris = tris[pairs[:, 1] == 0]
    return {
        "points": int(len(points)), "cells": int(len(tets)), "triangles": int(len(tris)),
        "min_dihedral_deg": float(dihedral.min()), "max_dihedral_deg": float(dihedral.max()),
        "radius_edge_max": float(ratios.max()), "radius_edge_median": float(np.median(ratios)),
        "radius_edge_histogram": {"bins": [0.0] + RADIUS_EDGE_BINS[:-1] + ["inf"],
                                  "counts": hist.tolist()},
        "negative_or_zero_volumes": int((volumes <= 0).sum()),
        "labels": rows, "contacts": contacts, "lead_pieces": pieces,
        "missing_lead_pieces": [p for p in pieces if p["missing"]],
        "labels_with_fewer_components": [{"label": r["label"], "name": r["name"],
                                          "mesh_components": r["mesh_components"],
                                          "image_components": r["image_components"]} for r in missing],
        "outer_boundary_unmatched_edges": unmatched_edges(outer_tris),
    }


def _pct(x):
    return "" if x is None else f"{100.0 * x:+.2f} %"


def quality_markdown(q: dict, title: str = "Mesh quality") -> str:
    out = [f"## {title}", "",
           f"{q['cells']} tetrahedra, {q['points']} points, {q['triangles']} boundary/interface triangles; "
           f"dihedral angles {q['min_dihedral_deg']:.2f}° .. {q['max_dihedral_deg']:.2f}°; "
           f"radius-edge ratio median {q['radius_edge_median']:.3f}, max {q['radius_edge_max']:.3f}; "
           f"{q['negative_or_zero_volumes']} cells of volume <= 0.", ""]
    out += ["| label | name | cells | volume (mm³) | voxel volume (mm³) | error vs voxels | "
            "catalogue volume (mm³) | error vs catalogue | dihedral min–max (°) | boundary triangles | watertight | "
            "components (mesh / image) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in q["labels"]:
        dih = (f"{r['min_dihedral_deg']:.1f}–{r['max_dihedral_deg']:.1f}"
               if r["min_dihedral_deg"] is not None else "")
        cat = r.get("catalogue_volume_mm3")
        out.append(f"| {r['label']} | {r['name']} | {r['cells']} | {r['volume_mm3']:.3f} | "
                   f"{r.get('voxel_volume_mm3', 0):.3f} | {_pct(r.get('relative_error_vs_voxels'))} | "
                   f"{'' if cat is None else f'{cat:.3f}'} | {_pct(r.get('relative_error_vs_catalogue'))} | "
                   f"{dih} | {r['boundary_triangles']} | "
                   f"{'yes' if r['watertight'] else 'no (%d open edges)' % r['unmatched_edges']} | "
                   f"{r.get('mesh_components', '')} / {r.get('image_components', '–')} |")
    out.append("")
    if q.get("lead_pieces"):
        missing = q["missing_lead_pieces"]
        out += [f"Lead pieces (every catalogue part of every lead must hold tetrahedra of its label): "
                f"{len(q['lead_pieces'])} pieces, "
                + (f"**{len(missing)} missing: " + ", ".join(f"{m['name']} {m['piece']}" for m in missing) + "**"
                   if missing else "none missing") + ".", "",
                "| lead | label | piece | in the domain | tetrahedra |", "|---|---|---|---|---|"]
        for piece in q["lead_pieces"]:
            out.append(f"| {piece['lead']} | {piece['name']} | {piece['piece']} | "
                       f"{'yes' if piece['in_domain'] else 'no'} | "
                       f"{piece['cells']}{' **missing**' if piece['missing'] else ''} |")
        out.append("")
    if q.get("labels_with_fewer_components"):
        out += ["Labels with fewer mesh components than image components: " + ", ".join(
            f"{m['label']} {m['name']} ({m['mesh_components']} / {m['image_components']})"
            for m in q["labels_with_fewer_components"]) + ".", ""]
    if q["contacts"]:
        out += ["Contact surface areas (triangles between the contact and tissue):", "",
                "| lead | contact | mesh area (mm²) | catalogue area (mm²) | error |", "|---|---|---|---|---|"]
        for c in q["contacts"]:
            out.append(f"| {c['lead']} | {c['part']} | {c['mesh_area_mm2']:.4f} | "
                       f"{c['catalogue_area_mm2']:.4f} | {_pct(c['relative_error'])} |")
        out.append("")
    h = q["radius_edge_histogram"]
    out += ["Radius-edge ratio histogram:", "", "| bin | cells |", "|---|---|"]
    for i, n in enumerate(h["counts"]):
        out.append(f"| {h['bins'][i]} – {h['bins'][i + 1] if i + 1 < len(h['bins']) else 'inf'} | {n} |")
    out.append("")
    return "\n".join(out)
