// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The parallel (TBB) instantiation of CGAL Mesh_3, in its own translation
// unit: a second instantiation of every Mesh_3 template in dbsMesh3.cxx
// would double that file's compiler memory. Built only when TBB is found.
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
