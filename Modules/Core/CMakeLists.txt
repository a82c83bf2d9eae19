set(classes
  vtkDBSElectrodeModel
  vtkDBSLead
  vtkDBSResources)

vtk_module_add_module(DBS::Core
  CLASSES ${classes}
  PRIVATE_HEADERS dbsLeadCapsule.h) # inline C++ only: the wrapper chews on glm for minutes

# No path into the source tree is compiled in: vtkDBSResources finds the
# resources relative to this library, through the install layout that the
# build tree mirrors (top-level CMakeLists.txt).
vtk_module_definitions(DBS::Core PRIVATE
  "DBSPLAN_RESOURCES_FROM_LIBDIR=\"${DBSPLAN_RESOURCES_FROM_LIBDIR}\"")
vtk_module_link(DBS::Core PRIVATE ${CMAKE_DL_LIBS})

# GLM for the lead frame, in .cxx files and private headers only.
vtk_module_link(DBS::Core PRIVATE glm::glm)
