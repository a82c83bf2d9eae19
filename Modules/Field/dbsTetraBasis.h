// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsTetraBasis.h
 * @brief   Barycentric coordinates and the P1 / P2 Lagrange basis of a
 *          tetrahedron, shared by vtkDBSFieldSolver (assembly, |E|, error
 *          norms) and vtkDBSFieldResampler (the field on the image grid).
 *
 * Notation: x[0..3] the corners, J = [x1 - x0, x2 - x0, x3 - x0] (columns),
 * l = (l0, l1, l2, l3) the barycentric coordinates, (l1, l2, l3) = J^-1 (p - x0)
 * and l0 = 1 - l1 - l2 - l3. The basis is VTK's node order: P1 the corners
 * (phi_a = l_a), P2 (VTK_QUADRATIC_TETRA) the corners phi_a = l_a (2 l_a - 1)
 * then the six edge nodes phi_{4+e} = 4 l_i l_k, e = (i, k) in EdgeVertices
 * (e.g. Braess, "Finite Elements", ch. II §5; Zienkiewicz & Taylor vol. 1,
 * §8.8).
 *
 * Private to DBS::Field (not installed, not wrapped).
 */
#ifndef dbsTetraBasis_h
#define dbsTetraBasis_h

namespace dbs
{
namespace tetra
{
/// VTK_QUADRATIC_TETRA's edge order: edge node 4 + e lies between corners
/// EdgeVertices[e][0] and EdgeVertices[e][1].
constexpr int EdgeVertices[6][2] = { { 0, 1 }, { 1, 2 }, { 0, 2 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };

/// Number of nodes of the Lagrange tetrahedron of `order` (1: 4, 2: 10).
constexpr int NumberOfNodes(int order)
{
  return order == 1 ? 4 : 10;
}

/// J = [x1 - x0, x2 - x0, x3 - x0]: column c is the edge from corner 0 to corner c + 1.
inline void Jacobian(const double x[4][3], double j[3][3])
{
  for (int c = 0; c < 3; ++c)
  {
    for (int r = 0; r < 3; ++r)
    {
      j[r][c] = x[c + 1][r] - x[0][r];
    }
  }
}

/// Barycentric gradients g[a] = grad l_a of tetrahedron x (rows of J^-1 from
/// the cofactors times 1 / det J, g[0] = -(g[1] + g[2] + g[3])); returns
/// det J = 6 x the signed volume. For det J = 0, returns 0 and leaves g unset.
inline double BarycentricGradients(const double x[4][3], double g[4][3])
{
  double j[3][3];
  Jacobian(x, j);
  const double det = j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1]) -
    j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0]) +
    j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
  if (det == 0.0)
  {
    return 0.0;
  }
  // Rows of J^-1 are the gradients of l1, l2, l3 (cofactors / det).
  const double inv = 1.0 / det;
  g[1][0] = (j[1][1] * j[2][2] - j[1][2] * j[2][1]) * inv;
  g[1][1] = (j[0][2] * j[2][1] - j[0][1] * j[2][2]) * inv;
  g[1][2] = (j[0][1] * j[1][2] - j[0][2] * j[1][1]) * inv;
  g[2][0] = (j[1][2] * j[2][0] - j[1][0] * j[2][2]) * inv;
  g[2][1] = (j[0][0] * j[2][2] - j[0][2] * j[2][0]) * inv;
  g[2][2] = (j[0][2] * j[1][0] - j[0][0] * j[1][2]) * inv;
  g[3][0] = (j[1][0] * j[2][1] - j[1][1] * j[2][0]) * inv;
  g[3][1] = (j[0][1] * j[2][0] - j[0][0] * j[2][1]) * inv;
  g[3][2] = (j[0][0] * j[1][1] - j[0][1] * j[1][0]) * inv;
  for (int c = 0; c < 3; ++c)
  {
    g[0][c] = -(g[1][c] + g[2][c] + g[3][c]);
  }
  return det;
}

/// Barycentric coordinates of p from a given J^-1 (rows: grad l1, l2, l3) and corner x0.
inline void BarycentricCoordinates(
  const double inverseJacobian[3][3], const double x0[3], const double p[3], double l[4])
{
  const double d[3] = { p[0] - x0[0], p[1] - x0[1], p[2] - x0[2] };
  for (int r = 0; r < 3; ++r)
  {
    l[r + 1] = inverseJacobian[r][0] * d[0] + inverseJacobian[r][1] * d[1] +
      inverseJacobian[r][2] * d[2];
  }
  l[0] = 1.0 - l[1] - l[2] - l[3];
}

/// The P2 basis values at barycentric point l (10, VTK order).
inline void QuadraticValues(const double l[4], double phi[10])
{
  for (int a = 0; a < 4; ++a)
  {
    phi[a] = l[a] * (2.0 * l[a] - 1.0);
  }
  for (int e = 0; e < 6; ++e)
  {
    phi[4 + e] = 4.0 * l[EdgeVertices[e][0]] * l[EdgeVertices[e][1]];
  }
}

/// Basis values and gradients at barycentric point l (P1: 4, P2: 10, VTK
/// order), from the barycentric gradients g.
inline void Basis(
  int order, const double l[4], const double g[4][3], double phi[10], double dphi[10][3])
{
  if (order == 1)
  {
    for (int a = 0; a < 4; ++a)
    {
      phi[a] = l[a];
      for (int c = 0; c < 3; ++c)
      {
        dphi[a][c] = g[a][c];
      }
    }
    return;
  }
  QuadraticValues(l, phi);
  for (int a = 0; a < 4; ++a)
  {
    for (int c = 0; c < 3; ++c)
    {
      dphi[a][c] = (4.0 * l[a] - 1.0) * g[a][c];
    }
  }
  for (int e = 0; e < 6; ++e)
  {
    const int i = EdgeVertices[e][0], k = EdgeVertices[e][1];
    for (int c = 0; c < 3; ++c)
    {
      dphi[4 + e][c] = 4.0 * (l[k] * g[i][c] + l[i] * g[k][c]);
    }
  }
}

/// The finite-element function with nodal values `nodal` (4 or 10) at barycentric point l.
inline double Interpolate(int order, const double l[4], const double* nodal)
{
  if (order == 1)
  {
    return l[0] * nodal[0] + l[1] * nodal[1] + l[2] * nodal[2] + l[3] * nodal[3];
  }
  double phi[10];
  QuadraticValues(l, phi);
  double value = 0.0;
  for (int a = 0; a < 10; ++a)
  {
    value += phi[a] * nodal[a];
  }
  return value;
}
} // namespace tetra
} // namespace dbs

#endif
