set(classes
  vtkDBSElectrodeModel
  vtkDBSLead
  vtkDBSLeadGeometry
  vtkDBSResources)

# The resource guard (dbs::AvailableMemory, CheckAllocation, ...) and the
# range-checked setter macro (DBS_CHECKED_SETTER): exported for the other
# modules of this build (readers, filters, mesher, solver), not wrapped and
# not installed (no installed header needs them).
vtk_module_add_module(DBS::Core
  CLASSES ${classes}
  SOURCES dbsResourceGuard.cxx
  PRIVATE_HEADERS dbsCheckedSetter.h dbsResourceGuard.h)

# No path into the source tree is compiled in: vtkDBSResources finds the
# resources relative to this library, through the install layout that the
# build tree mirrors (top-level CMakeLists.txt).
vtk_module_definitions(DBS::Core PRIVATE
  "DBSPLAN_RESOURCES_FROM_LIBDIR=\"${DBSPLAN_RESOURCES_FROM_LIBDIR}\"")
vtk_module_link(DBS::Core PRIVATE ${CMAKE_DL_LIBS})

# GLM for the lead frame and the lead solid, inside the .cxx files only: no
# public header names a glm type (they stay quick for vtkWrapPython).
vtk_module_link(DBS::Core PRIVATE glm::glm)
