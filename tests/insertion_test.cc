// Scripted stitches in the simulated world: ground truth against the
// analytic arc–surface intersections, stability and relaxation.
#include <cmath>

#include <gtest/gtest.h>

#include "sim/insertion.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

constexpr double kCrossingTol_m = 5e-6;  // acceptance: analytic crossings within 5 µm
constexpr double kOnSurfaceTol_m = 1e-6;     // a crossing's rest point on the rest surface
constexpr double kPenetrationTol_m = 1e-6;  // needle in tissue off its track, beyond one spacing plus its width

Scenario Exact() {
  Scenario s = octsuture::testing::ExactBench({});
  s.errors.grasp = false;
  s.errors.repeatability = false;
  s.errors.tissue_deformation = false;
  s.tissue.roughness_rms_m = 0.0;
  s.oct.placement_error.position_m = 0.0;  // the stitch plane is the OCT's B-scan plane: keep it the tissue's
  s.oct.placement_error.angle_rad = 0.0;
  s.tissue.mesh.fine_spacing_m = 0.4e-3;
  return s;
}

struct Stitch {
  Scenario s;
  World world;
  const Tissue& tissue;
  InsertionResult r;
  const StitchAccount& st;
  explicit Stitch(const Scenario& sc)
      : s(sc), world(s, "(test)"), tissue(world.tissue()), r(RunInsertion(world)), st(r.account) {}
};

TEST(Insertion, RigidCrossingsAreTheArcSurfaceIntersections) {
  const Stitch run(Exact());
  ASSERT_TRUE(run.r.ok) << run.r.message;
  ASSERT_EQ(run.st.crossings.size(), 4u);
  // the tip point turns about the centre on a circle of radius √(r² + L²)
  const NeedleGeometry& g = run.s.needle;
  const double rho = std::hypot(g.radius_m(), g.tip_length_m);
  const double D = run.s.wound.depth_m, hw = 0.5 * run.s.wound.width_m, cx = run.s.wound.offset_m;
  ASSERT_DOUBLE_EQ(run.r.depth_fraction, 0.8);
  const double cy = g.radius_m() - 0.8 * D;  // centre height above the unwounded surface
  const double x_top = std::sqrt(rho * rho - cy * cy);
  // a V wall y = −D (1 − u/hw), u = |x − cx|: (1 + D²/hw²) u² − 2 D (D + cy) u / hw + (D + cy)² − ρ² = 0
  const double a = 1.0 + D * D / (hw * hw), b = -2.0 * D * (D + cy) / hw, c = (D + cy) * (D + cy) - rho * rho;
  const double u_wall = (-b - std::sqrt(b * b - 4 * a * c)) / (2 * a);
  ASSERT_GT(u_wall, 0.0);
  ASSERT_LT(u_wall, hw);
  const Eigen::Vector3d expected[4] = {{cx + x_top, 0.0, 0.0},
                                       {cx + u_wall, -D * (1.0 - u_wall / hw), 0.0},
                                       {cx - u_wall, -D * (1.0 - u_wall / hw), 0.0},
                                       {cx - x_top, 0.0, 0.0}};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(run.st.crossings[i].entry, i % 2 == 0);
    EXPECT_LT((run.st.crossings[i].X_T - expected[i]).norm(), kCrossingTol_m)
        << "crossing " << i << ": " << run.st.crossings[i].X_T.transpose() << " vs " << expected[i].transpose();
  }
  // rigid: the relaxed points are where they were crossed
  for (int i = 0; i < 4; ++i) EXPECT_LT((run.st.p_O_relaxed[i] - run.st.p_O_crossing[i]).norm(), 1e-12);
}

class DeformableInsertion : public ::testing::TestWithParam<const char*> {};

TEST_P(DeformableInsertion, RunsStablyAndRelaxes) {
  Scenario s = octsuture::testing::ExactBench({});
  s.seed = 11;
  s.wound.shape = GetParam();
  s.tissue.mesh.fine_spacing_m = 0.35e-3;  // coarse: the test stays fast
  s.tissue.residual_deformation = 0.0;
  const Stitch run(s);
  ASSERT_TRUE(run.r.ok) << run.r.message;
  EXPECT_TRUE(run.st.finite);
  // the needle indents, drags and pushes the tissue: the points move, but boundedly
  EXPECT_GT(run.st.max_track_displacement_m, 10e-6);
  EXPECT_LT(run.st.max_track_displacement_m, 3e-3);
  EXPECT_GT(run.st.max_force_n, 0.0);
  EXPECT_LT(run.st.max_force_n, 1.0);
  // no residual: after pull-through the tissue is back at rest
  EXPECT_LT(run.tissue.displacement().cwiseAbs().maxCoeff(), 1e-12);
  // and the suture runs through the tissue from the first crossing to the last
  ASSERT_GT(run.st.suture_O.size(), 10u);
}

INSTANTIATE_TEST_SUITE_P(Shapes, DeformableInsertion, ::testing::Values("v", "random"));

TEST(Insertion, RandomWoundsTiltsAndGraspsRunStably) {
  // a sample of the study `octsuture insertions` runs (there: 200), on a coarse mesh
  // One track (exactly four crossings): all 10 today.  Over more stitches the
  // needle–tissue model still makes re-entries (README), so this sample is
  // a regression guard, not the 98 % the scripted stitches are meant to reach.
  constexpr int kMinOneTrack = 10;
  Scenario base = octsuture::testing::ExactBench({});
  base.tissue.mesh.fine_spacing_m = 0.5e-3;
  int one_track = 0;
  for (int i = 0; i < 10; ++i) {
    const Scenario s = RandomStitchScenario(base, i);
    const Stitch run(s);
    one_track += run.r.ok;
    EXPECT_TRUE(run.r.ok || run.st.released) << "trial " << i << " (" << s.wound.shape << "): " << run.r.message;
    EXPECT_TRUE(run.st.finite) << "trial " << i;
    // no blow-up: no tissue point is carried as far as the block is thick
    EXPECT_LT(run.st.max_track_displacement_m, s.scene.tissue_block.size_m.z()) << "trial " << i;
    EXPECT_LT(run.st.max_force_n, 1.0) << "trial " << i;
    // every contact solve settled its active set
    EXPECT_EQ(run.st.unconverged_contact_solves, 0) << "trial " << i;
    // each crossing's material point is a point of the rest surface (a bite
    // is never recorded inside the tissue, whatever the contact did before)
    for (const Crossing& c : run.st.crossings)
      EXPECT_NEAR(c.X_T.y(), run.tissue.wound().TopHeight(c.X_T.x(), c.X_T.z()), kOnSurfaceTol_m)
          << "trial " << i << ": the crossing at t = " << c.time_s << " s, rest " << c.X_T.transpose();
    // the needle lies in tissue only along its own track (or on the patch it indents)
    EXPECT_LT(run.st.max_untracked_penetration_m, kPenetrationTol_m) << "trial " << i << " at t = " << run.st.untracked_time_s;
  }
  EXPECT_GE(one_track, kMinOneTrack);
}

TEST(Insertion, ResidualDeformationStays) {
  Scenario s = octsuture::testing::ExactBench({});
  s.tissue.mesh.fine_spacing_m = 0.35e-3;
  s.tissue.residual_deformation = 0.1;
  const Stitch run(s);
  ASSERT_TRUE(run.r.ok) << run.r.message;
  const double left = run.tissue.displacement().cwiseAbs().maxCoeff();
  EXPECT_GT(left, 0.0);
  EXPECT_LT(left, 0.1 * 3e-3);
}

}  // namespace
}  // namespace octsuture::sim
