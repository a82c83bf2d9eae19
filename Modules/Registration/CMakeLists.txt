# ITK (Debian libinsighttoolkit5-dev) is a private dependency: no ITK type
# appears in a public header, the library links ITK privately, and hosts that
# consume DBSPlanConfig.cmake need neither ITK headers nor ITK's CMake files
# (Documentation/Registration.md). Only the ITK modules the filter uses are
# loaded, and their include directories are private to this target.
find_package(ITK 5.2 REQUIRED COMPONENTS
  ITKCommon ITKImageGrid ITKImageFilterBase ITKImageIntensity ITKThresholding
  ITKConnectedComponents ITKSmoothing ITKTransform ITKSpatialObjects
  ITKOptimizersv4 ITKMetricsv4 ITKRegistrationMethodsv4 ITKRegistrationCommon)

vtk_module_add_module(DBS::Registration
  CLASSES vtkDBSRigidRegistration
  SOURCES dbsITKImageBridge.cxx
  PRIVATE_HEADERS dbsITKImageBridge.h)

vtk_module_include(DBS::Registration PRIVATE ${ITK_INCLUDE_DIRS})
vtk_module_link(DBS::Registration PRIVATE ${ITK_LIBRARIES})
