"""Case-file leads as VTK objects: vtkDBSLead (DBS::Core) built from a
validated :class:`dbsplan.case.Lead`. The catalogue is the one C++ and Python
share: vtkDBSElectrodeModel reads the Electrodes folder that vtkDBSResources
finds (the same rule as :func:`dbsplan.resources.resource_dir`)."""
from .case import Lead
from .errors import LeadError
from .vtkDBSCore import vtkDBSElectrodeModel, vtkDBSLead

STATES = {"off": vtkDBSLead.Off, "cathode": vtkDBSLead.Cathode, "anode": vtkDBSLead.Anode}
UNITS = {"V": vtkDBSLead.Volt, "mA": vtkDBSLead.MilliAmpere}


def use_package_catalogue() -> None:
    """Drops any SetCatalogueDirectory override: back to the shared catalogue."""
    vtkDBSElectrodeModel.SetCatalogueDirectory("")


def vtk_lead(lead: Lead) -> vtkDBSLead:
    result = vtkDBSLead()
    result.SetName(lead.name)
    if not result.SetModelName(lead.model):
        raise LeadError(f"lead '{lead.name}': unknown electrode model '{lead.model}'")
    result.SetTarget(*lead.target)
    result.SetEntry(*lead.entry)
    result.SetRotation(lead.rotation_deg)
    for contact in lead.contacts:
        if not result.SetContact(contact.index, STATES[contact.state], contact.amplitude,
                                 UNITS[contact.unit]):
            raise LeadError(f"lead '{lead.name}': contact {contact.index} refused")
    if not result.Validate():
        raise LeadError(result.GetValidationMessage())
    return result
