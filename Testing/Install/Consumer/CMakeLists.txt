# A host application outside the DBSPlan tree: what Documentation/
# HostApplications.md shows, built by Testing/Install/TestInstalledPackage.cmake
# against an installed prefix.
cmake_minimum_required(VERSION 3.16)
project(DBSPlanConsumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)

find_package(DBSPlan 0.1 REQUIRED)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore IOImage RenderingCore RenderingOpenGL2 RenderingVolumeOpenGL2)

add_executable(consumer consumer.cxx)
target_link_libraries(consumer PRIVATE DBS::Core DBS::Filters DBS::Rendering DBS::Registration
  VTK::CommonCore VTK::IOImage VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingVolumeOpenGL2)
# Registers the OpenGL implementations of the render window and mappers.
vtk_module_autoinit(TARGETS consumer MODULES DBS::Rendering VTK::RenderingOpenGL2 VTK::RenderingVolumeOpenGL2)
