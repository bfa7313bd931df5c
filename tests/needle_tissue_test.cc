// The needle–tissue contact on its own, with the needle posed directly (no
// arm): the body pressing the surface, the penetration metric, and the
// inverse of the deformation where an indentation makes it steep.
#include <cmath>

#include <gtest/gtest.h>

#include "sim/needle_tissue.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

constexpr double kDip_m = 0.2e-3;          // how far the needle's lowest point is put below the surface
constexpr double kDipTol = 0.2;            // surface under it pressed to that level within 20 %
constexpr double kInverseTol_m = 1e-7;     // RestPointAt: X + u(X) reproduces the point
constexpr double kPressedDepthTol_m = 20e-6;  // centreline depth in tissue between body contacts

Scenario Block() {
  Scenario s = octsuture::testing::ExactBench({});
  s.tissue.roughness_rms_m = 0.0;
  s.tissue.mesh.fine_spacing_m = 0.35e-3;
  return s;
}

// The needle in T's xy plane, convex side down, turned by alpha about z so
// that its lowest point is on the body (σ = L + r·alpha) and the tip is up in
// the air; that lowest point at (x0, y_low, 0).
Pose ArcDown(const NeedleGeometry& g, double alpha, double x0, double y_low) {
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double r = g.radius_m();
  const Eigen::Vector3d low_N(-r * std::sin(alpha), r * (1.0 - std::cos(alpha)), 0.0);
  X.translation() = Eigen::Vector3d(x0, y_low, 0.0) - X.linear() * low_N;
  return X;
}

struct Posed {
  Scenario s = Block();
  Tissue tissue{s, Pose::Identity()};
  double x0 = s.wound.offset_m + 0.5 * s.wound.width_m + 2.75e-3;  // on the flat beside the wound
};

// Tissue::PrepareSolver factorises on a thread of its own (on one BLAS
// thread): the solver it hands over answers as the one built on first use
// does, but for the rounding that OpenBLAS's thread count changes (to the
// bit with OPENBLAS_NUM_THREADS=1)
constexpr double kBlasRoundingTol = 1e-12;  // relative to the largest response

TEST(TissueSolver, FactorisedAheadOnAnotherThreadAnswersTheSame) {
  const Scenario s = Block();
  Tissue ahead(s, Pose::Identity()), on_use(s, Pose::Identity());
  ahead.PrepareSolver();
  ahead.PrepareSolver();  // (once)
  // a point under the flat beside the wound
  const GridPoint p = LocatePoint(ahead.grid(), Eigen::Vector3d(s.wound.offset_m + 0.5 * s.wound.width_m + 2.75e-3, -1.0e-3, 0.3e-3));
  ASSERT_GE(p.hex, 0);
  std::vector<ElasticSolver::Row> rows;
  for (int a = 0; a < 3; ++a) rows.push_back(ahead.Solver().PointRow(p, Eigen::Vector3d::Unit(a), 0.0));
  const Eigen::MatrixXd G_ahead = ahead.Solver().UnitResponses(rows), G = on_use.Solver().UnitResponses(rows);
  ASSERT_EQ(G_ahead.rows(), G.rows());
  ASSERT_GT(G.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LE((G_ahead - G).cwiseAbs().maxCoeff(), kBlasRoundingTol * G.cwiseAbs().maxCoeff());
}

TEST(NeedleTissue, BodyPressesTheSurfaceItLiesOnAndLetsGo) {
  Posed w;
  const NeedleGeometry& g = w.s.needle;
  NeedleTissueParams params;
  params.puncture_force_n = w.s.materials.phantom.puncture_force_n;
  NeedleTissue contact(&w.tissue, g, params);
  const double alpha = 0.8;
  // precondition: flat surface under the whole contact
  for (double dx = -1.5e-3; dx <= 1.5e-3; dx += 0.1e-3) ASSERT_NEAR(w.tissue.wound().TopHeight(w.x0 + dx, 0.0), 0.0, 1e-9);
  contact.Update(ArcDown(g, alpha, w.x0, -kDip_m), 0.0);
  // the tip is above the tissue: no puncture, no crossing
  EXPECT_EQ(contact.tip_state(), NeedleTissue::Tip::kOutside);
  EXPECT_TRUE(contact.crossings().empty());
  // the surface under the lowest point is down at the centreline's level
  const Eigen::Vector3d under(w.x0, -1e-9, 0.0);
  EXPECT_NEAR(contact.DisplacementAt(under).y(), -kDip_m, kDipTol * kDip_m);
  // the tissue pushes the needle up, with little sideways (frictionless, symmetric)
  const Eigen::Vector3d F = contact.Force_T();
  EXPECT_GT(F.y(), 0.0);
  EXPECT_LT(std::hypot(F.x(), F.z()), 0.2 * F.y());
  // and the needle is nowhere deeper in the tissue than the sag between contacts
  EXPECT_LT(contact.UntrackedPenetration(), kPressedDepthTol_m);
  // the body points' contact problem was solved (its active set settled):
  // eleven points 0.25 mm apart over a 0.35 mm mesh, more than its nodes
  // under them resolve, so that without the contact compliance the problem
  // is singular and the active set cycles
  EXPECT_EQ(contact.unconverged_solves(), 0);
  // lifted clear, the contacts let go and the surface is back at rest
  contact.Update(ArcDown(g, alpha, w.x0, 1e-3), 0.01);
  EXPECT_LT(contact.Force_T().norm(), 1e-12);
  EXPECT_LT(contact.DisplacementAt(under).norm(), 1e-12);
}

TEST(NeedleTissue, PenetrationMetricSeesABodyThatPassesIntoTheTissue) {
  Posed w;
  NeedleTissueParams params;
  params.body_contact = false;  // the body does not press: it sinks into the surface
  NeedleTissue contact(&w.tissue, w.s.needle, params);
  contact.Update(ArcDown(w.s.needle, 0.8, w.x0, -kDip_m), 0.0);
  EXPECT_LT(contact.Force_T().norm(), 1e-12);
  // the lowest point is kDip_m under the surface, and nothing holds the tissue there
  EXPECT_NEAR(contact.UntrackedPenetration(), kDip_m, 2e-6);
}

TEST(NeedleTissue, RestPointInvertsASteepIndentation) {
  Posed w;
  const NeedleGeometry& g = w.s.needle;
  NeedleTissueParams params;
  params.puncture_force_n = 1e3;  // never punctures: the tip indents as deep as it is pushed
  NeedleTissue contact(&w.tissue, g, params);
  // the tip straight down onto the flat, then 1 mm into it
  Pose X = Pose::Identity();
  X.linear() = Eigen::AngleAxisd(-0.5 * M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();  // x_N = −y_T
  for (int i = 0; i <= 60; ++i) {
    const double tip_y = 0.2e-3 - i * 20e-6;
    X.translation() = Eigen::Vector3d(w.x0, tip_y, 0.0) - X.linear() * g.p_NTip();
    contact.Update(X, 0.01 * i);
  }
  ASSERT_EQ(contact.tip_state(), NeedleTissue::Tip::kIndenting);
  const Eigen::Vector3d tip = X * g.p_NTip();
  ASSERT_LT(tip.y(), -0.9e-3);
  // the tip's own material point, and points of the dimple around it, map back
  for (double dx : {0.0, 0.1e-3, 0.3e-3, 0.6e-3, 1.2e-3}) {
    for (double depth : {1e-9, 0.2e-3, 0.5e-3}) {
      const Eigen::Vector3d Xr(w.x0 + dx, -depth, 0.0);
      const Eigen::Vector3d p = Xr + contact.DisplacementAt(Xr);
      const Eigen::Vector3d back = contact.RestPointAt(p);
      EXPECT_LT((back + contact.DisplacementAt(back) - p).norm(), kInverseTol_m)
          << "rest point " << Xr.transpose() << " now at " << p.transpose();
    }
  }
  // the tip's material point is the patch's centre, on the rest surface:
  // in the block, or over it by no more than the inverse's tolerance (its
  // side of the surface is rounding's: 5e-14 m over it, in one build)
  const Eigen::Vector3d X_tip = contact.RestPointAt(tip);
  EXPECT_LT((X_tip + contact.DisplacementAt(X_tip) - tip).norm(), kInverseTol_m);
  EXPECT_TRUE(contact.InsideRest(X_tip) || contact.InsideRest(X_tip - kInverseTol_m * Eigen::Vector3d::UnitY()))
      << "the tip's rest point " << X_tip.transpose() << " is outside the block";
}

// The needle turned about a fixed centre in T's xy plane, the tip travelling
// toward −x along the bottom of its circle: at angle phi the tip has turned
// phi past the circle's lowest point.
Pose Turned(const NeedleGeometry& g, const Eigen::Vector3d& C, double phi) {
  Pose X = Pose::Identity();
  X.linear().col(0) = Eigen::Vector3d(-std::cos(phi), std::sin(phi), 0.0);  // x_N: travel
  X.linear().col(1) = Eigen::Vector3d(std::sin(phi), std::cos(phi), 0.0);   // y_N: toward the centre
  X.linear().col(2) = Eigen::Vector3d(0.0, 0.0, -1.0);
  X.translation() = C - X.linear() * g.p_NC();
  return X;
}

TEST(NeedleTissue, ACrossingIsNeverThroughTheBlocksSides) {
  // the tip's circle dips 0.1 mm into a wide flat-floored wound's floor and
  // comes out through the block's top beyond the far wall: the rest-mapped
  // tip once jumped out of the block through its side, 7 mm away, and that
  // counted as an exit there and an entry on the other side (six crossings)
  Scenario s = Block();
  s.wound.shape = "notch";
  s.wound.width_m = 5e-3;
  s.wound.depth_m = 1.7e-3;
  s.wound.notch_floor = 0.4;
  Tissue tissue(s, Pose::Identity());
  const NeedleGeometry& g = s.needle;
  NeedleTissueParams params;
  params.puncture_force_n = s.materials.phantom.puncture_force_n;
  params.friction_n_per_m = s.materials.phantom.friction_n_per_m;
  NeedleTissue contact(&tissue, g, params);
  const double x_low = -0.5e-3, dip = 0.1e-3;
  const Eigen::Vector3d C(x_low, tissue.wound().TopHeight(x_low, 0.0) - dip + g.radius_m(), 0.0);
  int updates = 0;
  for (double phi = -0.35; phi <= 0.9; phi += 0.002) contact.Update(Turned(g, C, phi), 0.004 * updates++);
  // in through the floor, out through the top beyond the far wall; each on the rest surface
  ASSERT_EQ(contact.crossings().size(), 2u);
  EXPECT_TRUE(contact.crossings()[0].entry);
  EXPECT_FALSE(contact.crossings()[1].entry);
  for (const Crossing& c : contact.crossings())
    EXPECT_NEAR(c.X_T.y(), tissue.wound().TopHeight(c.X_T.x(), c.X_T.z()), 1e-6) << "crossing at t = " << c.time_s << " s";
}

}  // namespace
}  // namespace octsuture::sim
