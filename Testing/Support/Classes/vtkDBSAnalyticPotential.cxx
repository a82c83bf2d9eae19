// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSAnalyticPotential.h"

#include "vtkObjectFactory.h"

#include <algorithm>
#include <cmath>

vtkStandardNewMacro(vtkDBSAnalyticPotential);

void vtkDBSAnalyticPotential::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Kind: " << this->Kind << "\n";
  os << indent << "Centre: " << this->Centre[0] << " " << this->Centre[1] << " " << this->Centre[2]
     << "\n";
  os << indent << "Axis: " << this->Axis[0] << " " << this->Axis[1] << " " << this->Axis[2] << "\n";
  os << indent << "InnerRadius: " << this->InnerRadius << "\n";
  os << indent << "InterfaceRadius: " << this->InterfaceRadius << "\n";
  os << indent << "OuterRadius: " << this->OuterRadius << "\n";
  os << indent << "InnerPotential: " << this->InnerPotential << "\n";
  os << indent << "InnerConductivity: " << this->InnerConductivity << "\n";
  os << indent << "OuterConductivity: " << this->OuterConductivity << "\n";
}

double vtkDBSAnalyticPotential::Distance(const double x[3], double direction[3]) const
{
  double d[3] = { x[0] - this->Centre[0], x[1] - this->Centre[1], x[2] - this->Centre[2] };
  if (this->Kind == CoaxialCylinders)
  {
    double a[3] = { this->Axis[0], this->Axis[1], this->Axis[2] };
    const double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    const double s = n > 0.0 ? 1.0 / n : 0.0;
    a[0] *= s;
    a[1] *= s;
    a[2] *= s;
    const double t = d[0] * a[0] + d[1] * a[1] + d[2] * a[2];
    d[0] -= t * a[0];
    d[1] -= t * a[1];
    d[2] -= t * a[2];
  }
  const double r = std::max(std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), 1e-12);
  direction[0] = d[0] / r;
  direction[1] = d[1] / r;
  direction[2] = d[2] / r;
  return r;
}

void vtkDBSAnalyticPotential::Coefficients(double r, double& a, double& b) const
{
  const double v0 = this->InnerPotential;
  const double ra = this->InnerRadius;
  const double rr = this->OuterRadius;
  switch (this->Kind)
  {
    case CoaxialCylinders:
      // V = a + b ln(rho): V(ra) = v0, V(rr) = 0.
      b = -v0 / std::log(rr / ra);
      a = -b * std::log(rr);
      return;
    case TwoLayerSphere:
    {
      const double rb = this->InterfaceRadius;
      const double ratio = this->InnerConductivity / this->OuterConductivity;
      const double b1 = v0 / ((1.0 / ra - 1.0 / rb) + ratio * (1.0 / rb - 1.0 / rr));
      if (r <= rb)
      {
        b = b1;
        a = v0 - b1 / ra;
      }
      else
      {
        b = ratio * b1;
        a = -b / rr;
      }
      return;
    }
    default:
      b = v0 / (1.0 / ra - 1.0 / rr);
      a = -b / rr;
      return;
  }
}

double vtkDBSAnalyticPotential::EvaluateFunction(double x[3])
{
  double direction[3];
  const double r = this->Distance(x, direction);
  double a, b;
  this->Coefficients(r, a, b);
  return this->Kind == CoaxialCylinders ? a + b * std::log(r) : a + b / r;
}

void vtkDBSAnalyticPotential::EvaluateGradient(double x[3], double g[3])
{
  double direction[3];
  const double r = this->Distance(x, direction);
  double a, b;
  this->Coefficients(r, a, b);
  // d/dr (b ln r) = b / r; d/dr (b / r) = -b / r^2.
  const double dvdr = this->Kind == CoaxialCylinders ? b / r : -b / (r * r);
  g[0] = dvdr * direction[0];
  g[1] = dvdr * direction[1];
  g[2] = dvdr * direction[2];
}

double vtkDBSAnalyticPotential::GetConductivityAt(const double x[3])
{
  if (this->Kind != TwoLayerSphere)
  {
    return this->InnerConductivity;
  }
  double direction[3];
  return this->Distance(x, direction) <= this->InterfaceRadius ? this->InnerConductivity
                                                               : this->OuterConductivity;
}

double vtkDBSAnalyticPotential::GetTotalCurrent()
{
  // Current density sigma |dV/dr| in S/m * V/mm = 1e3 A/m^2 = 1e-3 A/mm^2,
  // times the area in mm^2.
  double a, b;
  this->Coefficients(this->InnerRadius, a, b);
  const double pi = 3.14159265358979323846;
  if (this->Kind == CoaxialCylinders)
  {
    return -2.0 * pi * this->InnerConductivity * b * 1e-3;
  }
  return 4.0 * pi * this->InnerConductivity * b * 1e-3;
}
