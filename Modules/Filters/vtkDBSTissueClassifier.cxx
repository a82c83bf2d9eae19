// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSTissueClassifier.h"

#include "dbsCheckedSetter.h"
#include "dbsTissueStatistics.h"

#include "vtkDataArray.h"
#include "vtkFieldData.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkStringArray.h"
#include "vtkUnsignedCharArray.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

vtkStandardNewMacro(vtkDBSTissueClassifier);

namespace
{
constexpr int K = 3; // classes: CSF, grey, white (by increasing T1 mean)
constexpr double MinimumWeight = 0.005;
// Neighbouring classes must lie this many mean sigmas apart (else one tissue
// is missing from the mask and the mixture split another one).
constexpr double MinimumSeparation = 1.5;
const char* const ClassNames[K] = { "CSF", "grey matter", "white matter" };

/// The masked voxels' intensities of a typed scalar pointer.
template <class T>
void GatherValues(const T* data, const std::vector<vtkIdType>& voxels, std::vector<double>& y)
{
  y.resize(voxels.size());
  for (size_t i = 0; i < voxels.size(); ++i)
  {
    y[i] = static_cast<double>(data[voxels[i]]);
  }
}
} // namespace

/// The state of one update, handed from step to step.
struct vtkDBSTissueClassifier::Work
{
  int Dims[3] = { 0, 0, 0 };
  double AxisWeight[3] = { 1, 1, 1 };   // a_ij per axis
  std::vector<vtkIdType> Voxel;          // image index of masked voxel i
  std::vector<int32_t> Neighbours;       // 6 per masked voxel (-1: none)
  std::vector<double> Y;                 // intensity of masked voxel i
  std::vector<float> Q;                  // K probabilities per masked voxel
  std::vector<float> Next;               // the E-step's new Q
  std::array<dbs::tissue::Gaussian, K> G{};
  double SigmaFloor = 0.0;
};

vtkDBSTissueClassifier::vtkDBSTissueClassifier()
{
  this->SetNumberOfInputPorts(2);
  this->SetNumberOfOutputPorts(2);
}

const char* vtkDBSTissueClassifier::GetLabelName(int label)
{
  static const char* const names[NumberOfLabels] = { "outside", "CSF", "grey matter",
    "white matter" };
  return label >= 0 && label < NumberOfLabels ? names[label] : "";
}

void vtkDBSTissueClassifier::SetMaskData(vtkImageData* mask)
{
  this->SetInputData(1, mask);
}

void vtkDBSTissueClassifier::SetMaskConnection(vtkAlgorithmOutput* output)
{
  this->SetInputConnection(1, output);
}

DBS_CHECKED_SETTER(vtkDBSTissueClassifier, Beta, double, 0.0, 10.0)
DBS_CHECKED_SETTER(vtkDBSTissueClassifier, MaximumIterations, int, 1, 500)
DBS_CHECKED_SETTER(vtkDBSTissueClassifier, ConvergenceTolerance, double, 0.0, 1.0)

void vtkDBSTissueClassifier::SetInitialMeans(double csf, double grey, double white)
{
  if (!(std::isfinite(csf) && std::isfinite(white) && csf < grey && grey < white))
  {
    vtkErrorMacro("initial means " << csf << ", " << grey << ", " << white
                                   << " must be finite and strictly increasing (CSF < grey < white)");
    return;
  }
  this->InitialMeans[0] = csf;
  this->InitialMeans[1] = grey;
  this->InitialMeans[2] = white;
  this->Modified();
}

double vtkDBSTissueClassifier::GetClassWeight(int k) const
{
  return k >= 0 && k < K ? this->Weights[k] : 0.0;
}

double vtkDBSTissueClassifier::GetClassMean(int k) const
{
  return k >= 0 && k < K ? this->Means[k] : 0.0;
}

double vtkDBSTissueClassifier::GetClassSigma(int k) const
{
  return k >= 0 && k < K ? this->Sigmas[k] : 0.0;
}

int vtkDBSTissueClassifier::FillInputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  if (port == 1)
  {
    // Checked in RequestData, so that a missing mask gets its own message.
    info->Set(vtkAlgorithm::INPUT_IS_OPTIONAL(), 1);
  }
  return 1;
}

int vtkDBSTissueClassifier::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  int extent[6];
  double spacing[3], origin[3];
  inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  inInfo->Get(vtkDataObject::SPACING(), spacing);
  inInfo->Get(vtkDataObject::ORIGIN(), origin);
  for (int port = 0; port < 2; ++port)
  {
    vtkInformation* outInfo = outputVector->GetInformationObject(port);
    outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
    outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
    outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
    if (inInfo->Has(vtkDataObject::DIRECTION()))
    {
      outInfo->Set(vtkDataObject::DIRECTION(), inInfo->Get(vtkDataObject::DIRECTION()), 9);
    }
    vtkDataObject::SetPointDataActiveScalarInfo(
      outInfo, port == LabelPort ? VTK_UNSIGNED_CHAR : VTK_FLOAT, port == LabelPort ? 1 : K);
  }
  return 1;
}

int vtkDBSTissueClassifier::RequestUpdateExtent(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  // The mixture and the prior need the whole image.
  for (int port = 0; port < 2; ++port)
  {
    vtkInformation* inInfo = inputVector[port]->GetInformationObject(0);
    if (!inInfo)
    {
      continue;
    }
    int whole[6];
    inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
    inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), whole, 6);
  }
  return 1;
}

//------------------------------------------------------------------------------
// RequestData: validate, gather the masked voxels, the starting mixture,
// mean-field EM, labels and fractions (class documentation, steps 1-3).
int vtkDBSTissueClassifier::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* image = vtkImageData::GetData(inputVector[0]);
  vtkImageData* mask = inputVector[1]->GetNumberOfInformationObjects() > 0
    ? vtkImageData::GetData(inputVector[1])
    : nullptr;
  vtkImageData* labels = vtkImageData::GetData(outputVector, LabelPort);
  vtkImageData* fractions = vtkImageData::GetData(outputVector, FractionPort);
  this->IterationsRun = 0;
  this->LastChange = 0.0;
  this->MaskedVoxels = 0;
  Work w;
  if (!this->ValidateInput(image, mask, w) || !this->GatherVoxels(image, mask, w) ||
    !this->InitialiseClasses(w) || !this->RunMeanFieldEM(w))
  {
    return 0;
  }
  labels->CopyStructure(image);
  fractions->CopyStructure(image);
  this->WriteOutputs(w, labels, fractions);
  this->UpdateProgress(1.0);
  return 1;
}

int vtkDBSTissueClassifier::ValidateInput(vtkImageData* image, vtkImageData* mask, Work& w)
{
  if (!image || !image->GetPointData()->GetScalars())
  {
    vtkErrorMacro("no input image (port 0) or it has no scalars");
    return 0;
  }
  if (!mask || !mask->GetPointData()->GetScalars())
  {
    vtkErrorMacro("no brain mask (port 1, SetMaskData): the classifier needs a skull-stripped "
                  "brain mask on the image's grid");
    return 0;
  }
  if (image->GetNumberOfScalarComponents() != 1)
  {
    vtkErrorMacro("the image has " << image->GetNumberOfScalarComponents()
                                   << " components per voxel; expected 1 (a T1 intensity)");
    return 0;
  }
  int a[6], b[6];
  image->GetExtent(a);
  mask->GetExtent(b);
  if (!std::equal(a, a + 6, b))
  {
    vtkErrorMacro("the brain mask's extent [" << b[0] << " " << b[1] << " " << b[2] << " " << b[3]
                                              << " " << b[4] << " " << b[5]
                                              << "] differs from the image's [" << a[0] << " "
                                              << a[1] << " " << a[2] << " " << a[3] << " " << a[4]
                                              << " " << a[5] << "]");
    return 0;
  }
  image->GetDimensions(w.Dims);
  const double* s = image->GetSpacing();
  const double smallest = std::min({ std::abs(s[0]), std::abs(s[1]), std::abs(s[2]) });
  if (!(smallest > 0.0))
  {
    vtkErrorMacro("the image spacing has a zero component");
    return 0;
  }
  for (int d = 0; d < 3; ++d)
  {
    w.AxisWeight[d] = smallest / std::abs(s[d]);
  }
  return 1;
}

int vtkDBSTissueClassifier::GatherVoxels(vtkImageData* image, vtkImageData* mask, Work& w)
{
  const vtkIdType n = static_cast<vtkIdType>(w.Dims[0]) * w.Dims[1] * w.Dims[2];
  vtkDataArray* m = mask->GetPointData()->GetScalars();
  vtkDataArray* scalars = image->GetPointData()->GetScalars();
  std::vector<int32_t> index(n, -1);
  for (vtkIdType v = 0; v < n; ++v)
  {
    if (m->GetComponent(v, 0) != 0.0 && std::isfinite(scalars->GetComponent(v, 0)))
    {
      index[v] = static_cast<int32_t>(w.Voxel.size());
      w.Voxel.push_back(v);
    }
  }
  if (w.Voxel.size() < 27)
  {
    vtkErrorMacro("the brain mask holds " << w.Voxel.size()
                                          << " voxels with a finite intensity; at least 27 needed");
    return 0;
  }
  if (w.Voxel.size() >= static_cast<size_t>(std::numeric_limits<int32_t>::max()))
  {
    vtkErrorMacro("the brain mask holds " << w.Voxel.size() << " voxels; at most 2^31 - 1");
    return 0;
  }
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(GatherValues(
      static_cast<const VTK_TT*>(scalars->GetVoidPointer(0)), w.Voxel, w.Y));
    default:
      vtkErrorMacro("unsupported scalar type " << scalars->GetDataTypeAsString());
      return 0;
  }
  const vtkIdType nx = w.Dims[0], nxy = nx * w.Dims[1];
  w.Neighbours.assign(6 * w.Voxel.size(), -1);
  vtkSMPTools::For(0, static_cast<vtkIdType>(w.Voxel.size()), [&](vtkIdType lo, vtkIdType hi) {
    for (vtkIdType i = lo; i < hi; ++i)
    {
      const vtkIdType v = w.Voxel[i];
      const int ijk[3] = { static_cast<int>(v % nx), static_cast<int>((v / nx) % w.Dims[1]),
        static_cast<int>(v / nxy) };
      const vtkIdType stride[3] = { 1, nx, nxy };
      for (int d = 0; d < 3; ++d)
      {
        if (ijk[d] > 0)
        {
          w.Neighbours[6 * i + 2 * d] = index[v - stride[d]];
        }
        if (ijk[d] + 1 < w.Dims[d])
        {
          w.Neighbours[6 * i + 2 * d + 1] = index[v + stride[d]];
        }
      }
    }
  });
  this->MaskedVoxels = static_cast<vtkIdType>(w.Voxel.size());
  return 1;
}

int vtkDBSTissueClassifier::InitialiseClasses(Work& w)
{
  std::vector<double> sorted(w.Y);
  const size_t n = sorted.size();
  std::nth_element(sorted.begin(), sorted.begin() + n / 200, sorted.end());
  const double lo = sorted[n / 200];
  std::nth_element(sorted.begin(), sorted.begin() + (n - 1 - n / 200), sorted.end());
  const double hi = sorted[n - 1 - n / 200];
  if (!(hi > lo))
  {
    vtkErrorMacro("the masked intensities are constant (" << lo << "): nothing to classify");
    return 0;
  }
  dbs::tissue::Histogram h;
  h.Lo = lo;
  h.Width = (hi - lo) / 256.0;
  h.Counts.assign(256, 0.0);
  for (double y : w.Y)
  {
    if (y >= lo && y <= hi)
    {
      h.Counts[h.Bin(y)] += 1.0;
    }
  }
  w.SigmaFloor = h.Width;
  if (this->UseInitialMeans)
  {
    const double sigma = (this->InitialMeans[2] - this->InitialMeans[0]) / 6.0;
    for (int k = 0; k < K; ++k)
    {
      w.G[k] = { 1.0 / K, this->InitialMeans[k], std::max(sigma, w.SigmaFloor) };
    }
  }
  else
  {
    w.G = dbs::tissue::ThreeClasses(h);
  }
  // The likelihood-only posteriors start the mean field.
  w.Q.assign(K * w.Y.size(), 0.0f);
  vtkSMPTools::For(0, static_cast<vtkIdType>(w.Y.size()), [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      double u[K], top = -std::numeric_limits<double>::infinity();
      for (int k = 0; k < K; ++k)
      {
        const double z = (w.Y[i] - w.G[k].Mean) / w.G[k].Sigma;
        u[k] = std::log(w.G[k].Weight) - std::log(w.G[k].Sigma) - 0.5 * z * z;
        top = std::max(top, u[k]);
      }
      double sum = 0.0;
      for (double& x : u)
      {
        x = std::exp(x - top);
        sum += x;
      }
      for (int k = 0; k < K; ++k)
      {
        w.Q[K * i + k] = static_cast<float>(u[k] / sum);
      }
    }
  });
  return 1;
}

double vtkDBSTissueClassifier::EStep(Work& w, double beta)
{
  // Every voxel from its likelihood and its neighbours' last q (a Jacobi sweep).
  const vtkIdType n = static_cast<vtkIdType>(w.Y.size());
  std::vector<float>& next = w.Next;
  next.resize(w.Q.size());
  vtkSMPThreadLocal<double> change(0.0);
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    double& local = change.Local();
    for (vtkIdType i = begin; i < end; ++i)
    {
      double prior[K] = { 0.0, 0.0, 0.0 };
      if (beta > 0.0)
      {
        for (int d = 0; d < 6; ++d)
        {
          const int32_t j = w.Neighbours[6 * i + d];
          if (j >= 0)
          {
            for (int k = 0; k < K; ++k)
            {
              prior[k] += w.AxisWeight[d / 2] * w.Q[K * j + k];
            }
          }
        }
      }
      double u[K], top = -std::numeric_limits<double>::infinity();
      for (int k = 0; k < K; ++k)
      {
        const double z = (w.Y[i] - w.G[k].Mean) / w.G[k].Sigma;
        u[k] = std::log(w.G[k].Weight) - std::log(w.G[k].Sigma) - 0.5 * z * z + beta * prior[k];
        top = std::max(top, u[k]);
      }
      double sum = 0.0;
      for (double& x : u)
      {
        x = std::exp(x - top);
        sum += x;
      }
      for (int k = 0; k < K; ++k)
      {
        const float q = static_cast<float>(u[k] / sum);
        local = std::max(local, static_cast<double>(std::abs(q - w.Q[K * i + k])));
        next[K * i + k] = q;
      }
    }
  });
  w.Q.swap(next);
  double largest = 0.0;
  for (double c : change)
  {
    largest = std::max(largest, c);
  }
  return largest;
}

int vtkDBSTissueClassifier::MStep(Work& w, int iteration)
{
  // Weights, means and sigmas from the q-weighted moments.
  const vtkIdType n = static_cast<vtkIdType>(w.Y.size());
  double s0[K] = { 0, 0, 0 }, s1[K] = { 0, 0, 0 }, s2[K] = { 0, 0, 0 };
  for (vtkIdType i = 0; i < n; ++i)
  {
    for (int k = 0; k < K; ++k)
    {
      const double q = w.Q[K * i + k];
      s0[k] += q;
      s1[k] += q * w.Y[i];
    }
  }
  for (int k = 0; k < K; ++k)
  {
    if (!(s0[k] >= MinimumWeight * n))
    {
      vtkErrorMacro("the " << ClassNames[k] << " class collapsed (weight " << s0[k] / n << " < "
                           << MinimumWeight << ") after " << iteration
                           << " iterations: the masked image does not show three tissues");
      return 0;
    }
    w.G[k].Mean = s1[k] / s0[k];
  }
  for (vtkIdType i = 0; i < n; ++i)
  {
    for (int k = 0; k < K; ++k)
    {
      const double d = w.Y[i] - w.G[k].Mean;
      s2[k] += w.Q[K * i + k] * d * d;
    }
  }
  for (int k = 0; k < K; ++k)
  {
    w.G[k].Weight = s0[k] / n;
    w.G[k].Sigma = std::max(std::sqrt(s2[k] / s0[k]), w.SigmaFloor);
  }
  if (!(w.G[0].Mean < w.G[1].Mean && w.G[1].Mean < w.G[2].Mean))
  {
    vtkErrorMacro("the class means lost their T1 order (CSF " << w.G[0].Mean << ", grey "
                                                              << w.G[1].Mean << ", white "
                                                              << w.G[2].Mean << ")");
    return 0;
  }
  return 1;
}

int vtkDBSTissueClassifier::CheckSeparation(const Work& w)
{
  for (int k = 0; k + 1 < K; ++k)
  {
    const auto& a = w.G[k];
    const auto& b = w.G[k + 1];
    if (b.Mean - a.Mean < MinimumSeparation * 0.5 * (a.Sigma + b.Sigma))
    {
      vtkErrorMacro("the " << ClassNames[k] << " and " << ClassNames[k + 1]
                           << " classes overlap (means " << a.Mean << " +- " << a.Sigma << " and "
                           << b.Mean << " +- " << b.Sigma << ", less than " << MinimumSeparation
                           << " sigmas apart): the mask holds too little of one tissue (a brain "
                              "mask without CSF?); give InitialMeans or a mask with all three");
      return 0;
    }
  }
  return 1;
}

int vtkDBSTissueClassifier::RunMeanFieldEM(Work& w)
{
  // Phase 1: EM of the mixture alone (M-step after each E-step) to its
  // parameters. Phase 2: mean-field sweeps with the Potts prior at those
  // parameters (re-estimating them with the prior's posteriors shifts the
  // means of classes one or two voxels thick, measured on the phantom:
  // Documentation/Tissues.md).
  const int total = 2 * this->MaximumIterations;
  int done = 0;
  for (int phase = 0; phase < 2; ++phase)
  {
    const double beta = phase == 0 ? 0.0 : this->Beta;
    if (phase == 1 && !this->CheckSeparation(w))
    {
      return 0;
    }
    if (phase == 1 && beta == 0.0)
    {
      break;
    }
    for (int it = 0; it < this->MaximumIterations; ++it)
    {
      if (this->GetAbortExecute())
      {
        vtkErrorMacro("aborted after " << done << " iterations");
        return 0;
      }
      const double change = this->EStep(w, beta);
      ++done;
      if (phase == 0 && !this->MStep(w, done))
      {
        return 0;
      }
      this->IterationsRun = done;
      this->LastChange = change;
      this->UpdateProgress(0.05 + 0.9 * done / total);
      // The first E-step of phase 1 repeats the start's posteriors: no test there.
      if ((phase == 1 || it > 0) && change <= this->ConvergenceTolerance)
      {
        break;
      }
    }
  }
  for (int k = 0; k < K; ++k)
  {
    this->Weights[k] = w.G[k].Weight;
    this->Means[k] = w.G[k].Mean;
    this->Sigmas[k] = w.G[k].Sigma;
  }
  return 1;
}

void vtkDBSTissueClassifier::WriteOutputs(
  const Work& w, vtkImageData* labels, vtkImageData* fractions)
{
  const vtkIdType nvox = static_cast<vtkIdType>(w.Dims[0]) * w.Dims[1] * w.Dims[2];
  const vtkIdType n = static_cast<vtkIdType>(w.Y.size());
  vtkNew<vtkUnsignedCharArray> lab;
  lab->SetName("tissue");
  lab->SetNumberOfValues(nvox);
  lab->FillValue(Outside);
  vtkNew<vtkFloatArray> frac;
  frac->SetName("fractions");
  frac->SetNumberOfComponents(K);
  frac->SetNumberOfTuples(nvox);
  frac->FillValue(0.0f);
  vtkNew<vtkFloatArray> prob;
  prob->SetName("probabilities");
  prob->SetNumberOfComponents(K);
  prob->SetNumberOfTuples(nvox);
  prob->FillValue(0.0f);
  std::vector<int8_t> cls(n);
  for (vtkIdType i = 0; i < n; ++i)
  {
    const float* q = &w.Q[K * i];
    cls[i] = static_cast<int8_t>(std::max_element(q, q + K) - q);
    lab->SetValue(w.Voxel[i], static_cast<unsigned char>(CSF + cls[i]));
    for (int k = 0; k < K; ++k)
    {
      prob->SetTypedComponent(w.Voxel[i], k, q[k]);
    }
  }
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      const int a = cls[i];
      float f[K] = { 0.0f, 0.0f, 0.0f };
      f[a] = 1.0f;
      const int b = w.Y[i] < w.G[a].Mean ? a - 1 : a + 1;
      if (this->PartialVolume && b >= 0 && b < K)
      {
        bool border = false;
        for (int d = 0; d < 6 && !border; ++d)
        {
          const int32_t j = w.Neighbours[6 * i + d];
          border = j >= 0 && cls[j] == b;
        }
        if (border)
        {
          const double t =
            std::clamp((w.Y[i] - w.G[a].Mean) / (w.G[b].Mean - w.G[a].Mean), 0.0, 1.0);
          f[b] = static_cast<float>(t);
          f[a] = static_cast<float>(1.0 - t);
        }
      }
      for (int k = 0; k < K; ++k)
      {
        frac->SetTypedComponent(w.Voxel[i], k, f[k]);
      }
    }
  });
  labels->GetPointData()->SetScalars(lab);
  vtkNew<vtkStringArray> names;
  names->SetName("LabelNames");
  for (int l = 0; l < NumberOfLabels; ++l)
  {
    names->InsertNextValue(GetLabelName(l));
  }
  labels->GetFieldData()->AddArray(names);
  fractions->GetPointData()->SetScalars(frac);
  fractions->GetPointData()->AddArray(prob);
}

void vtkDBSTissueClassifier::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Beta: " << this->Beta << "\n";
  os << indent << "MaximumIterations: " << this->MaximumIterations << "\n";
  os << indent << "ConvergenceTolerance: " << this->ConvergenceTolerance << "\n";
  os << indent << "UseInitialMeans: " << this->UseInitialMeans << " (" << this->InitialMeans[0]
     << ", " << this->InitialMeans[1] << ", " << this->InitialMeans[2] << ")\n";
  os << indent << "PartialVolume: " << this->PartialVolume << "\n";
  for (int k = 0; k < K; ++k)
  {
    os << indent << ClassNames[k] << ": weight " << this->Weights[k] << ", mean "
       << this->Means[k] << ", sigma " << this->Sigmas[k] << "\n";
  }
  os << indent << "IterationsRun: " << this->IterationsRun << ", LastChange: "
     << this->LastChange << ", MaskedVoxels: " << this->MaskedVoxels << "\n";
}
