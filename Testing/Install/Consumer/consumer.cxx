// DBSPlan — BSD 3-Clause licence, see LICENSE.
// A host application's first scene: phantom MRI -> skull strip -> a
// catalogue lead -> the fused vtkDBSMultiVolumeMapper, in a window the host
// made. Exits non-zero, with one line, on any failure.
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSHeadPhantomSource.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadActor.h"
#include "vtkDBSMultiVolumeMapper.h"
#include "vtkDBSResources.h"
#include "vtkDBSRigidRegistration.h"
#include "vtkDBSSkullStrip.h"

#include "vtkColorTransferFunction.h"
#include "vtkImageData.h"
#include "vtkMatrix4x4.h"
#include "vtkPNGWriter.h"
#include "vtkWindowToImageFilter.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkUnsignedCharArray.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"

#include <cmath>
#include <cstdio>
#include <string>

static int Fail(const std::string& message)
{
  std::fprintf(stderr, "consumer: %s\n", message.c_str());
  return 1;
}

int main(int argc, char* argv[])
{
  // argv[1]: the prefix the resources must come from; argv[2] (optional): a
  // PNG of the window, to look at.
  const std::string prefix = argc > 1 ? argv[1] : "";
  const std::string resources = vtkDBSResources::GetDirectory();
  std::printf("resources: %s\n", resources.c_str());
  if (!vtkDBSResources::GetErrorMessage().empty())
  {
    return Fail(vtkDBSResources::GetErrorMessage());
  }
  if (!prefix.empty() && resources.compare(0, prefix.size(), prefix) != 0)
  {
    return Fail("resources '" + resources + "' are not inside the prefix '" + prefix + "'");
  }

  vtkNew<vtkDBSHeadPhantomSource> phantom;
  phantom->SetDimensions(64, 64, 64);
  phantom->SetSpacing(3.0, 3.0, 3.0);
  phantom->UpdatePiece(0, 1, 0);
  vtkNew<vtkDBSSkullStrip> strip;
  strip->SetInputConnection(phantom->GetOutputPort(vtkDBSHeadPhantomSource::MRIPort));
  strip->Update();
  if (strip->GetErrorCode() != 0 || !strip->GetOutput() ||
    strip->GetOutput()->GetNumberOfPoints() == 0)
  {
    return Fail("skull stripping failed");
  }

  // CT -> MRI registration (ITK inside the library; this host needs no ITK):
  // the phantom's known CT matrix moves the origin to its translation.
  vtkNew<vtkDBSRigidRegistration> registration;
  registration->SetFixedConnection(phantom->GetOutputPort(vtkDBSHeadPhantomSource::MRIPort));
  registration->SetMovingConnection(phantom->GetOutputPort(vtkDBSHeadPhantomSource::CTPort));
  registration->Update();
  vtkNew<vtkMatrix4x4> found, truth;
  registration->GetMovingToFixedMatrix(found);
  phantom->GetCTToMRIMatrix(truth);
  double shift = 0.0;
  for (int r = 0; r < 3; ++r)
  {
    shift += (found->GetElement(r, 3) - truth->GetElement(r, 3)) * (found->GetElement(r, 3) - truth->GetElement(r, 3));
  }
  if (registration->GetErrorCode() != 0 || shift > 4.0)
  {
    return Fail("CT -> MRI registration failed or missed the phantom's matrix");
  }
  std::printf("registration: %d iterations, %.3f mm from the known matrix at the origin\n",
    registration->GetNumberOfIterations(), std::sqrt(shift));

  vtkNew<vtkDBSLead> lead;
  lead->SetName("left");
  if (!lead->SetModelName("Medtronic 3389"))
  {
    return Fail("the catalogue has no 'Medtronic 3389' (looked in " +
      vtkDBSElectrodeModel::GetCatalogueDirectory() + ")");
  }
  lead->SetTarget(-12.0, -13.0, -5.0);
  lead->SetEntry(-35.0, 20.0, 60.0);

  vtkNew<vtkDBSMultiVolumeMapper> mapper;
  mapper->SetMRIInputConnection(phantom->GetOutputPort(vtkDBSHeadPhantomSource::MRIPort));
  double range[2];
  phantom->GetOutput(vtkDBSHeadPhantomSource::MRIPort)->GetScalarRange(range);
  vtkNew<vtkColorTransferFunction> colour;
  colour->AddRGBPoint(range[0], 0.0, 0.0, 0.0);
  colour->AddRGBPoint(range[1], 1.0, 0.9, 0.8);
  vtkNew<vtkPiecewiseFunction> opacity;
  opacity->AddPoint(range[0], 0.0);
  opacity->AddPoint(range[0] + 0.3 * (range[1] - range[0]), 0.0);
  opacity->AddPoint(range[1], 0.6);
  vtkNew<vtkVolumeProperty> property;
  property->SetColor(colour);
  property->SetScalarOpacity(opacity);
  vtkNew<vtkVolume> volume;
  volume->SetMapper(mapper);
  volume->SetProperty(property);

  vtkNew<vtkDBSLeadActor> leadActor;
  leadActor->SetLead(lead);

  vtkNew<vtkRenderer> renderer;
  renderer->AddVolume(volume);
  renderer->AddActor(leadActor);
  renderer->ResetCamera();
  vtkNew<vtkRenderWindow> window;
  window->SetSize(200, 200);
  window->SetOffScreenRendering(1);
  window->AddRenderer(renderer);
  window->Render();
  // vtkRenderWindow's default multisampling (8 asked, what the context grants).
  std::printf("multisamples: %d\n", window->GetMultiSamples());
  if (!mapper->GetLastRenderSucceeded())
  {
    return Fail("the fused mapper reported a failed render");
  }

  vtkNew<vtkUnsignedCharArray> pixels;
  window->GetRGBACharPixelData(0, 0, 199, 199, 0, pixels);
  vtkIdType lit = 0;
  for (vtkIdType i = 0; i < pixels->GetNumberOfTuples(); ++i)
  {
    if (pixels->GetValue(4 * i) + pixels->GetValue(4 * i + 1) + pixels->GetValue(4 * i + 2) > 30)
    {
      ++lit;
    }
  }
  std::printf("lit pixels: %lld of %lld\n", static_cast<long long>(lit),
    static_cast<long long>(pixels->GetNumberOfTuples()));
  if (lit < pixels->GetNumberOfTuples() / 20)
  {
    return Fail("the fused image is blank");
  }
  if (argc > 2)
  {
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(window);
    vtkNew<vtkPNGWriter> png;
    png->SetInputConnection(grab->GetOutputPort());
    png->SetFileName(argv[2]);
    png->Write();
  }
  std::printf("consumer: ok\n");
  return 0;
}
