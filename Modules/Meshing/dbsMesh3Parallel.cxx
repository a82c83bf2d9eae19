// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The parallel (TBB) instantiation of CGAL Mesh_3, in its own translation
// unit: a second instantiation of every Mesh_3 template in dbsMesh3.cxx
// would double that file's compiler memory. Built only when TBB is found.
// CGAL's switch for concurrent Mesh_3 (in CGAL 5.5 only its examples and
// verbose output read it; Parallel_tag with CGAL_LINKED_WITH_TBB is what
// makes the triangulation, refinement and optimisers concurrent).
#define CGAL_CONCURRENT_MESH_3
#include "dbsMesh3Generate.h"

#ifndef CGAL_LINKED_WITH_TBB
#error "dbsMesh3Parallel.cxx needs CGAL::TBB_support (CGAL_LINKED_WITH_TBB)"
#endif

namespace dbs
{
namespace mesh3
{

bool GenerateParallel(const Input& input, Output& output)
{
  return GenerateWith<CGAL::Parallel_tag>(input, output);
}

}
}
