// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The sequential instantiation of CGAL Mesh_3 (dbsMesh3Generate.h) and the
// dispatch between it and the parallel one (dbsMesh3Parallel.cxx).
#include "dbsMesh3Generate.h"

namespace dbs
{
namespace mesh3
{

bool ParallelAvailable()
{
#ifdef DBS_MESH3_PARALLEL
  return true;
#else
  return false;
#endif
}

bool Generate(const Input& input, Output& output)
{
  if (input.Parallel)
  {
#ifdef DBS_MESH3_PARALLEL
    return GenerateParallel(input, output);
#else
    output = Output();
    output.Error = "parallel meshing was asked for but DBSPlan was built without TBB";
    return false;
#endif
  }
  // Sequential: the result depends only on the input and the seed.
  return GenerateWith<CGAL::Sequential_tag>(input, output);
}

}
}
