set(classes
  vtkDBSElectrodeModel
  vtkDBSLead
  vtkDBSLeadGeometry)

vtk_module_add_module(DBS::Core
  CLASSES ${classes})

# The catalogue folder compiled in as the default search path: the source
# tree's Resources/Electrodes (DBSPLAN_RESOURCE_DIR or
# vtkDBSElectrodeModel::SetCatalogueDirectory override it).
vtk_module_definitions(DBS::Core PRIVATE
  "DBSPLAN_DEFAULT_ELECTRODE_DIR=\"${CMAKE_SOURCE_DIR}/Resources/Electrodes\"")

# GLM for the lead frame and the lead solid, inside the .cxx files only: no
# public header names a glm type (they stay quick for vtkWrapPython).
vtk_module_link(DBS::Core PRIVATE glm::glm)
