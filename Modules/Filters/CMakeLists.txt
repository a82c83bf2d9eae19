set(classes
  vtkDBSAnisotropicDiffusion
  vtkDBSHeadPhantomSource
  vtkDBSHistogramEqualization
  vtkDBSLeadReconstruction
  vtkDBSLeadVoxelizer
  vtkDBSPostOpCTSource
  vtkDBSPowerLawContrast
  vtkDBSSkullStrip
  vtkDBSTissueClassifier)

# Skull stripping's binary morphology and tissue statistics; the lead
# reconstruction's centre line, contact pattern and metal components (not VTK
# classes).
set(private_classes
  dbsBinaryMorphology
  dbsContactPattern
  dbsLeadCentreLine
  dbsMetalComponents
  dbsTissueStatistics)

# Private headers without a source file: counter-based noise of the
# phantoms, the voxel-to-world frame and trilinear sampler (the range-checked
# setters, dbsCheckedSetter.h, come from DBS::Core).
set(private_headers
  dbsCounterRandom.h
  dbsImageFrame.h)

vtk_module_add_module(DBS::Filters
  CLASSES ${classes}
  PRIVATE_CLASSES ${private_classes}
  PRIVATE_HEADERS ${private_headers})

# GLM is header-only; its vector types keep the geometry close to the GLSL
# that the renderer uses for the same computations. Eigen solves the lead
# reconstruction's least-squares fits. OpenCV provides CLAHE
# and fills the holes of 2-D slices in vtkDBSSkullStrip.
vtk_module_link(DBS::Filters PRIVATE glm::glm Eigen3::Eigen opencv_core opencv_imgproc)

# The diffusion kernel's polynomial exp clamps its argument with a float
# comparison; GCC vectorises that select only when it may assume the
# comparison raises no floating-point trap (results are unchanged).
if (CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(vtkDBSAnisotropicDiffusion.cxx
    PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")
endif ()
