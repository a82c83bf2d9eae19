set(classes
  vtkDBSElectrodeModel
  vtkDBSLead)

vtk_module_add_module(DBS::Core
  CLASSES ${classes}
  NOWRAP_HEADERS dbsLeadCapsule.h) # inline C++ only: the wrapper chews on glm for minutes

# The catalogue folder compiled in as the default search path: the source
# tree's Resources/Electrodes (DBSPLAN_RESOURCE_DIR or
# vtkDBSElectrodeModel::SetCatalogueDirectory override it).
vtk_module_definitions(DBS::Core PRIVATE
  "DBSPLAN_DEFAULT_ELECTRODE_DIR=\"${CMAKE_SOURCE_DIR}/Resources/Electrodes\"")

# GLM for the lead frame (axis, reference direction, rotation about the axis).
vtk_module_link(DBS::Core PUBLIC glm::glm)
