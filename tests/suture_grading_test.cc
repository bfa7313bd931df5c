// Grading from OCT on stitches whose track is known (sim::GradeScriptedStitch:
// a scripted stitch, its path made from the truth, not the planner; the
// suture pulled through and the tissue relaxed): the crossings the grader
// finds in the region volume against the true crossing points.
//
// - Known circular track: the tissue does not deform, so the suture lies on
//   the tip's circle and the true crossings are where that circle meets the
//   surface.  The grader is told a plan ~100 µm off the true track (as an
//   executed stitch is off its plan), so it has to find the thread itself.
//   All OCT artefacts are on.  Target: within 30 µm (the issue's).
// - Relaxed track: the tissue deforms under the needle and relaxes back; the
//   relaxed track bends away from the circle near the walls and the surface,
//   where the grader continues the thread's own last stretch to the surface.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/trial.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

constexpr double kCircularTrack_m = 30e-6;
// the relaxed track of the default scenario: measured 14 µm at most (the
// issue's target for relaxed tracks is 30 µm; over random wounds the grader
// is measured by the grading studies)
constexpr double kRelaxedTrack_m = 30e-6;

void ExpectWithin(const ScriptedGrade& r, double tolerance_m) {
  ASSERT_TRUE(r.ok) << r.message;
  for (int i = 0; i < 4; ++i)
    EXPECT_LT(r.error_m[i], tolerance_m) << SuturePointName(i) << ": found " << r.grade.points_O[i].transpose() * 1e3
                                         << " mm, true " << r.stitch.account.p_O_relaxed[i].transpose() * 1e3 << " mm";
  EXPECT_GT(r.grade.thread_points[0], 50);
  EXPECT_GT(r.grade.thread_points[1], 50);
}

const Eigen::Vector3d kPlanOffset_O(80e-6, -56e-6, 24e-6);

TEST(SutureGrading, FindsTheCrossingsOfAKnownCircularTrackInPhantom) {
  Scenario s = octsuture::testing::ExactBench({});
  s.errors.tissue_deformation = false;
  ExpectWithin(GradeScriptedStitch(s, kPlanOffset_O), kCircularTrack_m);
}

TEST(SutureGrading, FindsTheCrossingsOfAKnownCircularTrackInPorcineSkin) {
  Scenario s = octsuture::testing::ExactBench({});
  s.tissue.material = "porcine_skin";
  s.errors.tissue_deformation = false;
  ExpectWithin(GradeScriptedStitch(s, -kPlanOffset_O), kCircularTrack_m);
}

// The thread across the wound's gap, seen in air, runs straight from the
// right exit's hole to the left bite's: on a known circular track the line
// the grader fits to it passes within this of both true wall crossings (in
// the B-scan plane; 5.4 µm depth pixels, 12.5 µm A-scans)
constexpr double kGapLine_m = 10e-6;

TEST(SutureGrading, FitsTheThreadAcrossTheGapThroughBothWallCrossings) {
  for (const char* material : {"phantom", "porcine_skin"}) {
    Scenario s = octsuture::testing::ExactBench({});
    s.tissue.material = material;
    s.errors.tissue_deformation = false;
    const ScriptedGrade r = GradeScriptedStitch(s, kPlanOffset_O);
    ASSERT_TRUE(r.ok) << material << ": " << r.message;
    ASSERT_TRUE(r.grade.gap_line_ok) << material;
    const Eigen::Vector2d c = r.grade.gap_line;
    for (int i : {kRightExit, kLeftBite}) {
      const Eigen::Vector3d& p = r.stitch.account.p_O_relaxed[i];
      const double off = std::abs(p.y() - (c[0] + c[1] * p.x())) / std::sqrt(1.0 + c[1] * c[1]);
      EXPECT_LT(off, kGapLine_m) << material << ", " << SuturePointName(i) << ": " << off * 1e6 << " µm from the line";
    }
  }
}

TEST(SutureGrading, FollowsARelaxedTrack) {
  ExpectWithin(GradeScriptedStitch(octsuture::testing::ExactBench({}), Eigen::Vector3d::Zero()), kRelaxedTrack_m);
}

}  // namespace
}  // namespace octsuture::sim
