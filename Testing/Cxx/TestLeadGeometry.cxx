// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSLeadGeometry against closed forms: inside / outside across the tip
// hemisphere, the shaft wall and the flat end at the entry, and the labels
// across contact edges and segment sides, for axis-aligned, oblique and
// rotated leads; the pieces against the catalogue's intervals and arcs; the
// label layout (one lead, and several through a collection); the radius
// along the axis; ball classification; and the refused builds.
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadGeometry.h"
#include "vtkDBSTestUtilities.h"

#include "vtkCollection.h"
#include "vtkNew.h"
#include "vtkSmartPointer.h"

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace
{
constexpr double Pi = 3.14159265358979323846;

vtkSmartPointer<vtkDBSLead> MakeLead(const char* model, const double target[3],
  const double direction[3], double length, double rotation = 0.0)
{
  auto lead = vtkSmartPointer<vtkDBSLead>::New();
  lead->SetName("probe");
  lead->SetModelName(model);
  const double norm = std::sqrt(direction[0] * direction[0] + direction[1] * direction[1] +
    direction[2] * direction[2]);
  lead->SetTarget(target[0], target[1], target[2]);
  lead->SetEntry(target[0] + length * direction[0] / norm,
    target[1] + length * direction[1] / norm, target[2] + length * direction[2] / norm);
  lead->SetRotation(rotation);
  return lead;
}

/// The world point at (s, rho, angle) of the lead frame, written out from
/// the lead's own frame vectors (not through the geometry).
void Point(vtkDBSLead* lead, double s, double rho, double angleDegrees, double p[3])
{
  double t[3], a[3], e1[3], e2[3];
  lead->GetTarget(t);
  lead->GetAxis(a);
  lead->GetReferenceDirection(e1);
  lead->GetSecondDirection(e2);
  const double c = std::cos(angleDegrees * Pi / 180.0), n = std::sin(angleDegrees * Pi / 180.0);
  for (int i = 0; i < 3; ++i)
  {
    p[i] = t[i] + s * a[i] + rho * (c * e1[i] + n * e2[i]);
  }
}

/// The solid around the tip, the shaft and the entry, and the labels across
/// every contact edge of a ring lead (3389: contacts [1.5, 3], [3.5, 5],
/// [5.5, 7], [7.5, 9] mm, r = 0.635 mm).
void CheckRingLead(vtkDBSLead* lead, const std::string& where)
{
  vtkNew<vtkDBSLeadGeometry> g;
  DBS_CHECK(g->Build(lead, 7), where << ": builds");
  const double r = 0.635, L = lead->GetLength();
  DBS_CHECK_NEAR(g->GetRadius(), r, 1e-15, where << ": radius");
  DBS_CHECK_NEAR(g->GetLength(), L, 1e-12, where << ": length");
  DBS_CHECK_NEAR(g->GetShaftLength(), L - r, 1e-12, where << ": shaft length");
  DBS_CHECK_NEAR(g->GetVolume(), Pi * r * r * (L - r) + 2.0 / 3.0 * Pi * r * r * r, 1e-12,
    where << ": volume");
  double p[3];
  const double eps = 1e-6;
  auto inside = [&](double s, double rho, double angle) {
    Point(lead, s, rho, angle, p);
    return g->IsInside(p);
  };
  for (double angle : { 0.0, 45.0, 137.0, 250.0, 359.0 })
  {
    // Shaft wall (cylinder of radius r).
    DBS_CHECK(inside(10.0, r - eps, angle), where << ": inside the shaft wall at " << angle);
    DBS_CHECK(!inside(10.0, r + eps, angle), where << ": outside the shaft wall at " << angle);
    // Tip: the hemisphere |p - P1| <= r about P1 = Target + r a. At polar
    // angle theta from -a, the surface is at s = r (1 - cos theta),
    // rho = r sin theta.
    for (double theta : { 0.0, 30.0, 60.0, 89.0 })
    {
      const double th = theta * Pi / 180.0;
      for (double f : { 1.0 - eps, 1.0 + eps })
      {
        const double s = r - f * r * std::cos(th), rho = f * r * std::sin(th);
        DBS_CHECK(inside(s, rho, angle) == (f < 1.0),
          where << ": tip at theta " << theta << ", factor " << f << ", angle " << angle);
      }
    }
    // The flat end at the entry.
    DBS_CHECK(inside(L - eps, 0.5 * r, angle), where << ": inside below the entry");
    DBS_CHECK(!inside(L + eps, 0.5 * r, angle), where << ": outside beyond the entry");
  }
  DBS_CHECK(inside(eps, 0.0, 0.0), where << ": the tip end on the axis is inside");
  DBS_CHECK(!inside(-eps, 0.0, 0.0), where << ": below the tip end is outside");

  // Labels: insulation 7, contact k 8 + k; across each contact edge.
  DBS_CHECK(g->GetLabelBase() == 7 && g->GetLastLabel() == 11, where << ": label block 7..11");
  vtkDBSElectrodeModel* model = lead->GetModel();
  for (int k = 0; k < 4; ++k)
  {
    for (double edge : { model->GetContactStart(k), model->GetContactEnd(k) })
    {
      const bool start = edge == model->GetContactStart(k);
      Point(lead, edge + (start ? eps : -eps), 0.5 * r, 100.0, p);
      DBS_CHECK(g->GetLabelAt(p) == 8 + k, where << ": contact " << k << " inside its edge " << edge);
      Point(lead, edge + (start ? -eps : eps), 0.5 * r, 100.0, p);
      DBS_CHECK(g->GetLabelAt(p) == 7, where << ": insulation beyond contact " << k << "'s edge");
    }
  }
  Point(lead, 5.0 + 0.25, r + eps, 0.0, p);
  DBS_CHECK(g->GetLabelAt(p) == -1, where << ": no label outside the solid");

  // Pieces: tip, 0, gap, 1, gap, 2, gap, 3, shaft.
  const double cuts[] = { 0.0, 1.5, 3.0, 3.5, 5.0, 5.5, 7.0, 7.5, 9.0, L };
  DBS_CHECK(g->GetNumberOfPieces() == 9, where << ": 9 pieces, got " << g->GetNumberOfPieces());
  for (int i = 0; i < g->GetNumberOfPieces() && i < 9; ++i)
  {
    DBS_CHECK_NEAR(g->GetPieceStart(i), cuts[i], 1e-12, where << ": piece " << i << " start");
    DBS_CHECK_NEAR(g->GetPieceEnd(i), cuts[i + 1], 1e-12, where << ": piece " << i << " end");
    DBS_CHECK(g->GetPieceAngleStart(i) == 0.0 && g->GetPieceAngleEnd(i) == 360.0,
      where << ": piece " << i << " is a whole ring");
    const int contact = i % 2 == 1 ? i / 2 : -1;
    const int kind = contact >= 0 ? vtkDBSLeadGeometry::ContactPiece
                                  : (i == 0 ? vtkDBSLeadGeometry::TipPiece
                                            : vtkDBSLeadGeometry::InsulationPiece);
    DBS_CHECK(g->GetPieceContact(i) == contact, where << ": piece " << i << " contact");
    DBS_CHECK(g->GetPieceKind(i) == kind, where << ": piece " << i << " kind");
    DBS_CHECK(g->GetPieceLabel(i) == (contact < 0 ? 7 : 8 + contact),
      where << ": piece " << i << " label");
    if (contact >= 0)
    {
      DBS_CHECK(g->GetPieceStart(i) == model->GetContactStart(contact) &&
          g->GetPieceEnd(i) == model->GetContactEnd(contact),
        where << ": piece " << i << " is contact " << contact << "'s catalogue interval");
    }
    g->GetPieceCentre(i, p);
    DBS_CHECK(g->FindPiece(p) == i, where << ": the centre of piece " << i << " is in it");
    // The point at mid-interval on the axis (s = mid, rho = 0).
    Point(lead, 0.5 * (cuts[i] + cuts[i + 1]), 0.0, 0.0, p);
    DBS_CHECK(g->FindPiece(p) == i, where << ": the axis at mid-piece " << i << " is in it");
  }
  // A point on contact 1's lower edge (s = 3.5, closed intervals) is in the
  // contact's piece, as its label says.
  Point(lead, 3.5, 0.3 * r, 10.0, p);
  DBS_CHECK(g->FindPiece(p) == (g->GetLabelAt(p) == 9 ? 3 : 2), where << ": edge point's piece");
  DBS_CHECK(g->FindPiece(p) >= 0, where << ": an edge point is in a piece");
  Point(lead, 10.0, 2.0 * r, 0.0, p);
  DBS_CHECK(g->FindPiece(p) == -1, where << ": no piece outside the solid");
}

void TestRingLeads()
{
  const double target[3] = { 3.0, -2.0, 5.0 };
  std::vector<std::vector<double>> directions = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 },
    { 0, 0, -1 }, { 1, 1, 1 }, { 0.35, -0.8, 0.5 }, { 1e-4, 1.0, 0.0 } };
  std::mt19937 random(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 5; ++i)
  {
    directions.push_back({ unit(random), unit(random), unit(random) });
  }
  for (std::size_t i = 0; i < directions.size(); ++i)
  {
    const auto& d = directions[i];
    auto lead = MakeLead("Medtronic 3389", target, d.data(), 20.0, 25.0 * static_cast<double>(i));
    CheckRingLead(lead, "3389 direction " + std::to_string(i));
  }
}

/// Abbott Infinity 6172: ring 1 [1.5, 3], segments 2A-2C and 3A-3C on
/// [3.5, 5] and [5.5, 7] (arcs of 97.79 deg from 311.1, 71.1, 191.1), ring 4
/// [7.5, 9]. Rotating the lead turns the segments with it.
void TestDirectionalLead()
{
  const double target[3] = { -4.0, 6.0, 1.0 };
  const double direction[3] = { 0.2, -0.3, 0.9 };
  for (double rotation : { 0.0, 40.0, -135.0 })
  {
    const std::string where = "6172 rotation " + std::to_string(rotation);
    auto lead = MakeLead("Abbott Infinity 6172", target, direction, 15.0, rotation);
    vtkNew<vtkDBSLeadGeometry> g;
    DBS_CHECK(g->Build(lead, vtkDBSLeadGeometry::FirstLeadLabel), where << ": builds");
    vtkDBSElectrodeModel* model = lead->GetModel();
    // 1 tip + ring + gap + 6 + gap + 6 + gap + ring + shaft.
    DBS_CHECK(g->GetNumberOfPieces() == 19, where << ": 19 pieces, got " << g->GetNumberOfPieces());
    int segments = 0, between = 0;
    for (int i = 0; i < g->GetNumberOfPieces(); ++i)
    {
      const double a0 = g->GetPieceAngleStart(i), a1 = g->GetPieceAngleEnd(i);
      DBS_CHECK(a0 >= 0.0 && a0 < 360.0 && a1 > a0 && a1 <= a0 + 360.0, where << ": arc " << i);
      const int k = g->GetPieceContact(i);
      if (a1 - a0 >= 360.0)
      {
        continue;
      }
      DBS_CHECK(g->GetPieceStart(i) == 3.5 || g->GetPieceStart(i) == 5.5,
        where << ": angular pieces only on the segmented rings");
      if (k >= 0)
      {
        ++segments;
        DBS_CHECK(model->IsContactSegment(k), where << ": piece " << i << " is a segment");
        DBS_CHECK(g->GetPieceStart(i) == model->GetContactStart(k) &&
            g->GetPieceEnd(i) == model->GetContactEnd(k),
          where << ": segment " << k << "'s interval");
        DBS_CHECK_NEAR(a0, model->GetContactAngleStart(k), 1e-9, where << ": segment " << k << " start");
        DBS_CHECK_NEAR(a1 - a0, model->GetContactAngleExtent(k), 1e-9,
          where << ": segment " << k << " extent");
        DBS_CHECK(g->GetPieceLabel(i) == vtkDBSLeadGeometry::FirstLeadLabel + 1 + k,
          where << ": segment label");
      }
      else
      {
        ++between;
        DBS_CHECK_NEAR(a1 - a0, 120.0 - 97.79, 1e-9, where << ": insulation between segments");
        DBS_CHECK(g->GetPieceKind(i) == vtkDBSLeadGeometry::InsulationPiece, where << ": its kind");
      }
      double p[3];
      g->GetPieceCentre(i, p);
      DBS_CHECK(g->FindPiece(p) == i, where << ": centre of angular piece " << i);
    }
    DBS_CHECK(segments == 6 && between == 6, where << ": 6 segments and 6 gaps between them, got "
                                               << segments << " and " << between);
    // Across segment 2B's sides (71.1 and 168.89 deg) at s = 4.25 on the
    // surface, the label changes from insulation to contact 2 and back.
    double p[3];
    const double r = model->GetRadius();
    const int b = g->GetLabel(2);
    Point(lead, 4.25, 0.999 * r, 71.1 + 0.01, p);
    DBS_CHECK(g->GetLabelAt(p) == b, where << ": inside 2B's first side");
    Point(lead, 4.25, 0.999 * r, 71.1 - 0.01, p);
    DBS_CHECK(g->GetLabelAt(p) == g->GetLabel(-1), where << ": outside 2B's first side");
    Point(lead, 4.25, 0.999 * r, 71.1 + 97.79 - 0.01, p);
    DBS_CHECK(g->GetLabelAt(p) == b, where << ": inside 2B's second side");
    Point(lead, 4.25, 0.999 * r, 71.1 + 97.79 + 0.01, p);
    DBS_CHECK(g->GetLabelAt(p) == g->GetLabel(-1), where << ": outside 2B's second side");
    // 2A wraps through 0 deg: 311.1 .. 48.89.
    Point(lead, 4.25, 0.5 * r, 0.0, p);
    DBS_CHECK(g->GetLabelAt(p) == g->GetLabel(1), where << ": 2A holds angle 0");
    const int piece = g->FindPiece(p);
    DBS_CHECK(piece >= 0 && g->GetPieceContact(piece) == 1 && g->GetPieceAngleEnd(piece) > 360.0,
      where << ": the piece at angle 0 is 2A's, wrapping past 360");
    // Angles of the frame: a world point at angle 100 deg reads back so.
    Point(lead, 6.0, 0.4, 100.0, p);
    double coordinates[3];
    g->WorldToLead(p, coordinates);
    DBS_CHECK_NEAR(coordinates[0], 6.0, 1e-12, where << ": s");
    DBS_CHECK_NEAR(coordinates[1], 0.4, 1e-12, where << ": rho");
    DBS_CHECK_NEAR(coordinates[2], 100.0, 1e-9, where << ": angle");
    double back[3];
    g->LeadToWorld(coordinates, back);
    DBS_CHECK_NEAR(std::hypot(back[0] - p[0], back[1] - p[1], back[2] - p[2]), 0.0, 1e-12,
      where << ": LeadToWorld inverts WorldToLead");
  }
}

/// An active tip (Cartesia Directional: contact 1 on [0, 1.5]) is a contact
/// piece, not the insulated tip.
void TestActiveTip()
{
  const double target[3] = { 0.0, 0.0, 0.0 };
  const double direction[3] = { 0.0, 0.6, 0.8 };
  auto lead = MakeLead("Boston Scientific Vercise Cartesia Directional", target, direction, 12.0);
  vtkNew<vtkDBSLeadGeometry> g;
  DBS_CHECK(g->Build(lead, 2), "Cartesia builds");
  DBS_CHECK(g->GetPieceKind(0) == vtkDBSLeadGeometry::ContactPiece && g->GetPieceContact(0) == 0,
    "the active tip is contact 0's piece");
  double p[3];
  Point(lead, 0.01, 0.0, 0.0, p);
  DBS_CHECK(g->GetLabelAt(p) == 3, "the tip end is contact 0");
  for (int i = 0; i < g->GetNumberOfPieces(); ++i)
  {
    DBS_CHECK(g->GetPieceKind(i) != vtkDBSLeadGeometry::TipPiece, "no insulated tip piece");
  }
}

void TestRadiusAndBounds()
{
  const double target[3] = { 1.0, 2.0, 3.0 };
  const double direction[3] = { 2.0, -1.0, 0.5 };
  auto lead = MakeLead("Medtronic SenSight B33005", target, direction, 18.0);
  vtkNew<vtkDBSLeadGeometry> g;
  DBS_CHECK(g->Build(lead, 2), "SenSight builds");
  const double r = 0.68;
  DBS_CHECK_NEAR(g->GetRadiusAt(0.0), 0.0, 1e-15, "radius at the tip end");
  DBS_CHECK_NEAR(g->GetRadiusAt(0.5 * r), r * std::sqrt(0.75), 1e-12, "radius at s = r / 2");
  DBS_CHECK_NEAR(g->GetRadiusAt(0.1), std::sqrt(r * r - (r - 0.1) * (r - 0.1)), 1e-12,
    "radius at s = 0.1");
  DBS_CHECK_NEAR(g->GetRadiusAt(r), r, 1e-15, "radius at s = r");
  DBS_CHECK_NEAR(g->GetRadiusAt(9.0), r, 1e-15, "radius on the shaft");
  DBS_CHECK_NEAR(g->GetRadiusAt(g->GetLength()), r, 1e-15, "radius at the entry");
  DBS_CHECK(g->GetRadiusAt(18.5) == 0.0 && g->GetRadiusAt(-0.5) == 0.0, "radius 0 off the solid");
  // The surface point at (s, angle) is on the surface: inside just below,
  // outside just above.
  for (double s : { 0.2, 0.68, 4.0, 17.9 })
  {
    double p[3], c[3];
    g->GetSurfacePoint(s, 33.0, p);
    g->WorldToLead(p, c);
    DBS_CHECK_NEAR(c[1], g->GetRadiusAt(s), 1e-12, "surface point at s " << s);
  }
  // The bounds hold the solid grown by the margin: points within r + 0.5 of
  // the shaft's axis and of the tip centre P1 (at s = r).
  double bounds[6];
  g->GetBounds(0.5, bounds);
  const double grown = 0.999 * (r + 0.5);
  std::mt19937 random(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < 400; ++i)
  {
    double p[3];
    const double angle = 360.0 * unit(random);
    if (i % 2 == 0)
    {
      Point(lead, r + (g->GetLength() - r) * unit(random), grown * unit(random), angle, p);
    }
    else
    {
      const double theta = 0.5 * Pi * unit(random);
      Point(lead, r - grown * std::cos(theta), grown * std::sin(theta), angle, p);
    }
    for (int a = 0; a < 3; ++a)
    {
      DBS_CHECK(p[a] >= bounds[2 * a] && p[a] <= bounds[2 * a + 1], "bounds hold point " << i);
    }
  }
  // Balls: wholly inside, wholly outside, crossing.
  double p[3];
  Point(lead, 9.0, 0.0, 0.0, p);
  DBS_CHECK(g->ClassifyBall(p, 0.1) == 1, "ball on the axis is inside");
  Point(lead, 9.0, r + 0.2, 0.0, p);
  DBS_CHECK(g->ClassifyBall(p, 0.1) == -1, "ball beyond the wall is outside");
  Point(lead, 9.0, r, 0.0, p);
  DBS_CHECK(g->ClassifyBall(p, 0.1) == 0, "ball on the wall crosses");
  Point(lead, -0.2, 0.0, 0.0, p);
  DBS_CHECK(g->ClassifyBall(p, 0.1) == -1, "ball below the tip is outside");
  DBS_CHECK(g->FindPiece(p) == -1, "the ball centre below the tip is in no piece");
  // Piece containment with margins (the mesher's check of its cells).
  DBS_CHECK(!g->PieceContains(1, 0.9, 10.0, 0.0, 0.0) && g->PieceContains(1, 0.9, 10.0, 0.2, 0.0),
    "an axial margin widens piece 1 [1, 2.5]");
}

void TestLabelLayout()
{
  const double target[3] = { 0.0, 0.0, 0.0 };
  const double d[3] = { 0.0, 0.0, 1.0 };
  auto left = MakeLead("Medtronic 3389", target, d, 20.0);
  left->SetName("left");
  auto right = MakeLead("Abbott Infinity 6172", target, d, 20.0);
  right->SetName("right");
  vtkNew<vtkCollection> leads;
  leads->AddItem(left);
  leads->AddItem(right);
  DBS_CHECK(vtkDBSLeadGeometry::GetLabel(leads, 0, -1) == 2 &&
      vtkDBSLeadGeometry::GetLabel(leads, 0, 3) == 6,
    "left: insulation 2, contacts 3..6");
  DBS_CHECK(vtkDBSLeadGeometry::GetLabel(leads, 1, -1) == 7 &&
      vtkDBSLeadGeometry::GetLabel(leads, 1, 7) == 15,
    "right: insulation 7, contacts 8..15");
  DBS_CHECK(vtkDBSLeadGeometry::GetLabel(leads, 1, 8) == -1 &&
      vtkDBSLeadGeometry::GetLabel(leads, 2, 0) == -1 &&
      vtkDBSLeadGeometry::GetLabel(leads, 0, -2) == -1 &&
      vtkDBSLeadGeometry::GetLabel(nullptr, 0, 0) == -1,
    "out of range");
  vtkNew<vtkDBSLeadGeometry> first, second;
  DBS_CHECK(first->Build(left, vtkDBSLeadGeometry::FirstLeadLabel), "left builds");
  DBS_CHECK(second->Build(right, first->GetLastLabel() + 1), "right builds after left");
  for (int k = -1; k < 8; ++k)
  {
    DBS_CHECK(second->GetLabel(k) == vtkDBSLeadGeometry::GetLabel(leads, 1, k),
      "chained bases agree with the collection, contact " << k);
  }
  DBS_CHECK(first->GetLabel(4) == -1 && first->GetLabel(-2) == -1, "one lead: out of range");
  DBS_CHECK(first->GetLabelName(-1) == "left/insulation", "insulation name");
  DBS_CHECK(second->GetLabelName(2) == "right/contact 2B", "contact name");
  DBS_CHECK(vtkDBSLeadGeometry::OutsideLabel == 0 && vtkDBSLeadGeometry::BrainLabel == 1,
    "fixed labels");
}

void TestRefusedBuilds()
{
  vtkNew<dbstest::MessageCollector> messages;
  vtkNew<vtkDBSLeadGeometry> g;
  messages->Watch(g);
  DBS_CHECK(!g->Build(nullptr, 2) && messages->ErrorContains("no lead"), "null lead");
  const double target[3] = { 0.0, 0.0, 0.0 };
  const double d[3] = { 0.0, 0.0, 1.0 };
  auto lead = MakeLead("Medtronic 3389", target, d, 20.0);
  DBS_CHECK(!g->Build(lead, -1) && messages->ErrorContains("label base -1"), "negative base");
  vtkNew<dbstest::MessageCollector> leadMessages;
  leadMessages->Watch(lead);
  lead->SetEntry(0.0, 0.0, 0.0);
  DBS_CHECK(!g->Build(lead, 2) && messages->ErrorContains("entry equals target"),
    "an invalid lead is refused with its validation message");
  DBS_CHECK(!g->IsBuilt() && g->GetNumberOfPieces() == 0, "a refused build leaves nothing");
  double p[3] = { 0.0, 0.0, 0.0 };
  DBS_CHECK(g->GetLabelAt(p) == -1, "no label from an empty geometry");
  lead->SetEntry(0.0, 0.0, 20.0);
  DBS_CHECK(g->Build(lead, 2) && g->IsBuilt(), "builds once the lead is valid");
  DBS_CHECK(g->GetPieceStart(99) != g->GetPieceStart(99) && messages->ErrorContains("piece 99"),
    "piece index out of range: NaN and an error");
}
} // namespace

int main(int, char*[])
{
  TestRingLeads();
  TestDirectionalLead();
  TestActiveTip();
  TestRadiusAndBounds();
  TestLabelLayout();
  TestRefusedBuilds();
  return dbstest::Summary("TestLeadGeometry");
}
