// The suturing procedure: calibrate, park, analyse the wound, plan, execute,
// withdraw, grade — over an Arm and an OctScanner.
#include "octsuture/procedure/procedure.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "octsuture/kinematics/ik.h"

namespace octsuture {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// One run's state: the interfaces, the beliefs, the record being filled.
struct Run {
  Run(Arm& a, OctScanner& sc, const Workcell& wc, const Scenario& sn, const ProcedureOptions& op,
      const ProcedureHooks& h, ProcedureRecord& r)
      : arm(a), scanner(sc), w(wc), s(sn), o(op), hooks(h), rec(r) {}
  Arm& arm;
  OctScanner& scanner;
  Workcell w;  // the bench as believed (a copy: the scanner's head moves to its estimate)
  const Scenario& s;
  const ProcedureOptions& o;
  const ProcedureHooks& hooks;
  ProcedureRecord& rec;
  ProcessorConfig processing = ProcessorConfig::FromScenario(s.oct);
  // the planner's and the path's options: no regrasp without the hooks for it
  SuturePlanOptions plan_o = o.plan;
  SuturePathOptions path_o = o.path;
  Pose X_EN = Pose::Identity(), X_WO = Pose::Identity();  // the calibration's estimates
  Workcell bare_w;                                          // without the tissue block (bare's robot lives here)
  std::optional<CollisionChecker> bare, placed, stitch;    // on the estimated grasp
  JointVector q_park = JointVector::Zero();

  void Stage(const char* name) {
    rec.stage = name;
    if (hooks.on_stage) hooks.on_stage(name);
  }
  bool End(ProcedureOutcome outcome, const std::string& why) {
    rec.outcome = outcome;
    rec.message = why;
    return false;
  }
  // a free move planned and executed; false with the reason
  bool Move(const CollisionChecker& checker, const JointVector& to, const std::string& what, std::string* why) {
    const FreeMove m = PlanFreeMove(w, checker, arm.JointPositions(), to, {s.robot.q_home_rad}, s.ik, o);
    if (!m.ok) {
      *why = what + ": " + m.message;
      return false;
    }
    try {
      arm.Execute(m.trajectory);
    } catch (const std::exception& e) {
      *why = what + ": " + e.what();
      return false;
    }
    return true;
  }
};

// 1. calibration on the bare stage, then park and the tissue goes on
bool Calibrate(Run& r) {
  r.Stage("calibrate");
  const auto t0 = std::chrono::steady_clock::now();
  if (r.o.calibration.enabled) {
    r.rec.calibration = RunCalibration(r.arm, r.scanner, r.w, r.s, r.o.calibration, r.hooks.on_calibration_view);
  } else {  // the beliefs the workcell starts with: no scan, no move
    CalibrationRun& c = r.rec.calibration;
    c.ok = true;
    c.message = "calibration off: the nominal grasp and the scanner's nominal place";
    c.final_result.ok = true;
    c.final_result.message = c.message;
    c.final_result.X_EN = r.w.X_EN_nominal;
    c.final_result.X_WO = r.w.X_WO;
  }
  r.rec.calibrate_s = Since(t0);
  if (!r.rec.calibration.ok) return r.End(ProcedureOutcome::kRefused, r.rec.calibration.message);
  r.X_EN = r.rec.calibration.final_result.X_EN;
  r.X_WO = r.rec.calibration.final_result.X_WO;
  r.w.PlaceScannerHead(r.X_WO);  // the scanner's head where the calibration puts it
  r.bare_w = r.w;
  std::erase_if(r.bare_w.obstacles, [](const Obstacle& ob) { return ob.name == "tissue"; });
  r.bare.emplace(r.bare_w.MakeChecker(r.X_EN));
  r.placed.emplace(r.w.MakeChecker(r.X_EN));
  CollisionOptions in_tissue = r.w.collision;
  in_tissue.allow_needle_in_tissue = true;
  r.stitch.emplace(r.w.MakeChecker(r.X_EN, in_tissue));

  r.Stage("park");
  std::string why;
  CollisionOptions margin = r.w.collision;
  margin.needle_padding_m = r.o.park_needle_clearance_m;
  if (const CollisionReport here = r.bare_w.MakeChecker(r.X_EN, margin).Check(r.arm.JointPositions());
      here.collision && here.min_clearance_m > margin.padding_m)
    margin.needle_padding_m = std::max(0.0, here.min_clearance_m - margin.padding_m - 1e-6);
  const CollisionChecker park = r.bare_w.MakeChecker(r.X_EN, margin);
  if (!r.Move(park, r.q_park, "parking after calibration", &why)) return r.End(ProcedureOutcome::kRefused, why);
  if (r.hooks.place_tissue) r.hooks.place_tissue();
  return true;
}

// 2. the wound: one B-scan across the middle of the field
bool AnalyseWound(Run& r) {
  r.Stage("analyse");
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Vector3d& fov = r.s.oct.field_of_view_m;
  const ScanPattern bscan = ScanPattern::Bscan(0.5 * fov.x(), 0.5 * fov.z(), 0.0, fov.x(), r.s.oct.samples.x());
  // a scan the scanner refuses (a digitizer's timeout or overflow) leaves
  // no volume: the procedure stops before any motion toward the tissue
  try {
    r.rec.wound_bscan = ScanVolume(r.scanner, bscan, r.processing, r.X_WO);
  } catch (const std::exception& e) {
    r.rec.wound_bscan = Volume8{};
    return r.End(ProcedureOutcome::kRefused, std::string("the wound's B-scan: ") + e.what());
  }
  r.rec.wound = AnalyzeWound(r.rec.wound_bscan, 0, r.o.wound);
  r.rec.analyse_s = Since(t0);
  if (!r.rec.wound.ok) return r.End(ProcedureOutcome::kRefused, "wound analysis: " + r.rec.wound.message);
  return true;
}

// 3. the plan and its joint path: deepest first, shallower where the arc is
// too long for the needle or the driver would reach the tissue before the
// tip is out; then the approach from the park pose and the operator's word
bool Plan(Run& r) {
  r.Stage("plan");
  const auto t0 = std::chrono::steady_clock::now();
  // the joint path checks each plan the geometry accepts: where the driver
  // would touch the tissue before the tip is out, shallower may pass
  auto path_ok = [&](const SuturePlan& plan, std::string* why, bool* shallower_may) {
    r.rec.path = PlanSuturePath(plan, r.rec.wound, r.w, r.X_WO, r.X_EN, r.s.robot.q_home_rad, *r.stitch, r.s.ik,
                                r.path_o);
    if (r.rec.path.ok) return true;
    std::ostringstream m;
    m << "joint path at " << std::lround(100.0 * plan.depth_fraction) << " % depth: " << r.rec.path.message;
    *why = m.str();
    *shallower_may = r.rec.path.collides_before_exit;
    return false;
  };
  r.rec.plan = PlanSuture(r.rec.wound, r.s.needle, r.plan_o, path_ok, &r.rec.plan_attempts);
  bool planned = r.rec.plan.ok;
  std::string why = r.rec.plan_attempts.empty() ? r.rec.plan.message : r.rec.plan_attempts.back();
  if (planned) {
    const FreeMove approach =
        PlanFreeMove(r.w, *r.placed, r.q_park, r.rec.path.q.front(), {r.s.robot.q_home_rad}, r.s.ik, r.o);
    if (!approach.ok) {
      planned = false;
      why = "the approach to the first milestone: " + approach.message;
      r.rec.plan_attempts.push_back(why);
    } else {
      r.rec.path.approach = approach.trajectory;
    }
  }
  r.rec.plan_s = Since(t0);
  if (!planned) {
    r.rec.path.ok = false;
    return r.End(ProcedureOutcome::kRefused, why);
  }
  r.Stage("approve");
  if (r.hooks.approve_plan) {
    std::string no = "the plan was not approved";
    if (!r.hooks.approve_plan(r.rec.plan, r.rec.path, &no)) return r.End(ProcedureOutcome::kRefused, no);
  }
  return true;
}

// 4. open loop: the approach, the stitch (with a regrasp: its two legs, the
// jaws opened and closed about the slide); on a refusal or fault, back along
// what was executed.  Then the needle is released and the driver leaves.
bool Execute(Run& r) {
  r.Stage("execute");
  const auto t0 = std::chrono::steady_clock::now();
  const SuturePath& p = r.rec.path;
  const SuturePath::Regrasp& g = p.regrasp;
  // what takes the needle back out, in the order done: each leg reversed
  // from where the arm is, a regrasp's jaws undone
  std::vector<std::function<void()>> undo;
  auto back_along = [&](const JointTrajectory* tr) {
    return [&r, tr] { r.arm.Execute(Reversed(*tr, r.arm.JointPositions())); };
  };
  auto back_out = [&](const std::string& what, const std::string& fault) {
    std::string msg = what + ": " + fault;
    try {
      for (auto u = undo.rbegin(); u != undo.rend(); ++u) (*u)();
      msg += "; the needle left along its track";
    } catch (const std::exception& e) {
      r.rec.execute_s = Since(t0);
      return r.End(ProcedureOutcome::kFailed, msg + "; backing out failed too: " + e.what());
    }
    r.rec.execute_s = Since(t0);
    return r.End(ProcedureOutcome::kStopped, msg);
  };
  // each leg from where the arm is (its first knot taken as reached); on a
  // refusal or fault, back out
  auto leg = [&](const char* what, const JointTrajectory& planned) {
    undo.push_back(back_along(&planned));
    JointTrajectory tr = planned;
    tr.q_rad.front() = r.arm.JointPositions();
    try {
      r.arm.Execute(tr);
    } catch (const std::exception& e) {
      return back_out(what, e.what());
    }
    return true;
  };
  if (!leg("the approach", p.approach) || !leg("the stitch", p.stitch)) return false;
  if (g.planned) {
    r.hooks.open_jaws();
    undo.push_back(r.hooks.close_jaws);
    if (!leg("the regrasp's slide", g.slide)) return false;
    r.hooks.close_jaws();
    undo.push_back(r.hooks.open_jaws);
    if (!leg("the stitch after the regrasp", g.stitch)) return false;
  }
  r.rec.execute_s = Since(t0);
  if (r.hooks.release_needle) r.hooks.release_needle();

  r.Stage("withdraw");
  // the needle is released and the suture through: where leaving along the
  // (last leg of the) stitch is refused, the driver parks by a free move from
  // where it ended; where the park is refused too, it stops there
  std::string refused;
  try {
    r.arm.Execute(Reversed(g.planned ? g.stitch : p.stitch, r.arm.JointPositions()));
  } catch (const std::exception& e) {
    refused = std::string("leaving along the stitch: ") + e.what();
  }
  // (the jaws are empty: the model's needle may pass through the tissue)
  std::string why;
  if (r.Move(*r.stitch, r.q_park, refused.empty() ? "parking after the stitch" : "parking from where the stitch ended", &why))
    return true;
  return r.End(ProcedureOutcome::kStopped, refused.empty() ? why + "; the driver stopped where it had left the stitch"
                                                           : refused + "; " + why +
                                                                 "; the driver stopped where the stitch ended (the needle released)");
}

// 5. the suture's crossings from a region volume
bool Grade(Run& r) {
  r.Stage("grade");
  const auto t0 = std::chrono::steady_clock::now();
  const ScanPattern region = GradingPattern(r.rec.plan, r.rec.wound, r.s.oct, r.o.grading);
  try {
    r.rec.grading_volume = ScanVolume(r.scanner, region, r.processing, r.X_WO);
  } catch (const std::exception& e) {
    r.rec.grading_volume = Volume8{};
    return r.End(ProcedureOutcome::kFailed, std::string("the grading volume: ") + e.what());
  }
  r.rec.grade = GradeSuture(r.rec.grading_volume, r.rec.plan, r.o.grading);
  r.rec.grade_s = Since(t0);
  if (!r.rec.grade.ok) return r.End(ProcedureOutcome::kFailed, "grading: " + r.rec.grade.message);
  return true;
}

}  // namespace

const char* ProcedureOutcomeName(ProcedureOutcome o) {
  switch (o) {
    case ProcedureOutcome::kDone: return "done";
    case ProcedureOutcome::kRefused: return "refused";
    case ProcedureOutcome::kStopped: return "stopped";
    case ProcedureOutcome::kFailed: return "failed";
  }
  return "failed";
}

ProcedureOptions ProcedureOptions::FromScenario(const Scenario& s) {
  ProcedureOptions o;
  o.calibration = CalibrationProcedureOptions::FromScenario(s);
  o.plan = s.planning.plan;
  o.plan.grasp_arc_position_m = s.grasp.nominal.arc_position_m;
  o.path = s.planning.path;
  o.plan.regrasp_arc_m = std::clamp(s.needle.body_length_m() - o.path.regrasp_tail_margin_m -
                                        o.plan.grasp_arc_position_m, 0.0, o.path.regrasp_max_m);
  o.wound = s.wound_analysis;
  o.grading = s.grading.options;
  o.grading.layer = s.wound_analysis;
  o.grading.group_index = s.tissue.material == "porcine_skin" ? s.grading.group_index.porcine_skin
                                                              : s.grading.group_index.phantom;
  return o;
}

bool ProcedureOptions::IsValid(std::string* why) const {
  auto bad = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(move_speed_fraction > 0.0 && move_speed_fraction <= 1.0)) return bad("move_speed_fraction must be in (0, 1]");
  if (!(min_move_time_s > 0.0)) return bad("min_move_time_s must be > 0");
  for (double h : lifts_m)
    if (!(h > 0.0 && h < 0.5)) return bad("lifts_m must each be in (0, 0.5) m");
  if (!(plan.depth_step > 0.0)) return bad("plan.depth_step must be > 0");
  if (!(plan.min_depth_fraction > 0.0 && plan.min_depth_fraction <= plan.depth_fraction && plan.depth_fraction < 1.0))
    return bad("plan: 0 < min_depth_fraction <= depth_fraction < 1");
  if (!(grading.group_index >= 1.0 && grading.group_index <= 2.0)) return bad("grading.group_index must be in [1, 2]");
  return true;
}

std::string ProcedureRecord::BriefReport() const {
  std::ostringstream o;
  o << ProcedureOutcomeName(outcome);
  if (outcome != ProcedureOutcome::kDone) {
    o << " at " << stage << ": " << message;
  } else {
    o.setf(std::ios::fixed);
    o.precision(3);
    o << ": found − planned (mm, 3-D)";
    for (int i = 0; i < 4; ++i) o << ' ' << SuturePointName(i) << ' ' << grade.error_3d_m[i] * 1e3;
  }
  o.precision(1);
  o << " (" << wall_s << " s)";
  return o.str();
}

JointVector ParkPose(const Scenario& s, const ProcedureOptions& o) {
  JointVector q = s.robot.q_home_rad;
  q[0] += o.park_turn_rad;
  return q;
}

JointTrajectory Reversed(const JointTrajectory& tr, const JointVector& q_now) {
  // the knot nearest the arm; back from there to the first
  size_t k = 0;
  double best = INFINITY;
  for (size_t i = 0; i < tr.q_rad.size(); ++i)
    if (const double d = (tr.q_rad[i] - q_now).cwiseAbs().maxCoeff(); d < best) best = d, k = i;
  JointTrajectory back;
  back.t_s.push_back(0.0);
  back.q_rad.push_back(q_now);
  for (size_t i = k; i-- > 0;) {
    back.t_s.push_back(back.t_s.back() + (tr.t_s[i + 1] - tr.t_s[i]));
    back.q_rad.push_back(tr.q_rad[i]);
  }
  if (back.q_rad.size() == 1) {  // already at the start: hold there a moment
    back.t_s.push_back(0.1);
    back.q_rad.push_back(tr.q_rad.front());
  }
  return back;
}

FreeMove PlanFreeMove(const Workcell& w, const CollisionChecker& checker, const JointVector& from,
                      const JointVector& to, const std::vector<JointVector>& via, const IkOptions& ik,
                      const ProcedureOptions& o) {
  FreeMove m;
  auto timed = [&](const std::vector<JointVector>& knots) {
    JointTrajectory tr;
    tr.t_s.push_back(0.0);
    tr.q_rad.push_back(knots.front());
    for (size_t i = 1; i < knots.size(); ++i) {
      double T = o.min_move_time_s;
      for (int j = 0; j < w.robot.num_joints(); ++j)
        T = std::max(T, std::abs(knots[i][j] - knots[i - 1][j]) / (o.move_speed_fraction * w.robot.limits()[j].max_speed_rad_s));
      tr.t_s.push_back(tr.t_s.back() + T);
      tr.q_rad.push_back(knots[i]);
    }
    return tr;
  };
  if (const CollisionReport c = checker.Check(to); c.collision) {
    m.message = "the goal collides (" + c.closest.body_a + " / " + c.closest.body_b + ")";
    return m;
  }
  PathCollisionReport direct = checker.CheckPath({from, to});
  if (!direct.collision) {
    m.ok = true;
    m.trajectory = timed({from, to});
    return m;
  }
  // the flange moved by d (W), from q (IK seeded there)
  auto shifted = [&](const JointVector& q, const Eigen::Vector3d& d, JointVector* out) {
    Pose X_WE = w.robot.FramePose(q, w.tool_link);
    X_WE.translation() += d;
    *out = q;
    return SolveIk(w.robot, w.tool_link, Pose::Identity(), X_WE, q, out, ik).converged;
  };
  auto lifted = [&](const JointVector& q, double h, JointVector* up) { return shifted(q, h * Eigen::Vector3d::UnitZ(), up); };
  // the flange moved level by r away from the scanner head's vertical axis, from q
  Eigen::Vector3d head = Eigen::Vector3d::Constant(NAN);
  for (const Obstacle& ob : w.obstacles)
    if (ob.name == "scanner_head") head = ob.box.X_WB.translation();
  auto retreated = [&](const JointVector& q, double r, JointVector* back) {
    if (!head.allFinite()) return false;
    Eigen::Vector3d d = w.robot.FramePose(q, w.tool_link).translation() - head;
    d.z() = 0.0;
    if (d.norm() < 1e-6) return false;
    return shifted(q, r * d.normalized(), back);
  };
  std::string why = "the straight move collides (" + direct.at_first.closest.body_a + " / " +
                    direct.at_first.closest.body_b + ")";
  // the routes, in order: lifted at both ends by each height; then through
  // each via configuration, straight and lifted
  std::vector<std::vector<JointVector>> routes;
  std::vector<std::string> route_name;
  for (double h : o.lifts_m) {
    JointVector a, b;
    if (!lifted(from, h, &a) || !lifted(to, h, &b)) continue;
    routes.push_back({from, a, b, to});
    route_name.push_back("lifted " + std::to_string(std::lround(h * 1e3)) + " mm");
  }
  // drawn back first, the flange moved level away from the scanner head's axis
  // (where lifting brings the driver up against the scanner head), then
  // lifted or straight
  for (double r : o.retreats_m) {
    JointVector a;
    if (!retreated(from, r, &a)) continue;
    routes.push_back({from, a, to});
    route_name.push_back("drawn back " + std::to_string(std::lround(r * 1e3)) + " mm");
    for (double h : o.lifts_m) {
      JointVector b, c;
      if (!lifted(a, h, &b) || !lifted(to, h, &c)) continue;
      routes.push_back({from, a, b, c, to});
      route_name.push_back("drawn back " + std::to_string(std::lround(r * 1e3)) + " mm and lifted " +
                           std::to_string(std::lround(h * 1e3)) + " mm");
    }
  }
  for (size_t v = 0; v < via.size(); ++v) {
    routes.push_back({from, via[v], to});
    route_name.push_back("through via " + std::to_string(v));
    for (double h : o.lifts_m) {
      JointVector a, b, c;
      if (!lifted(from, h, &a) || !lifted(via[v], h, &b) || !lifted(to, h, &c)) continue;
      routes.push_back({from, a, b, c, to});
      route_name.push_back("through via " + std::to_string(v) + " lifted " + std::to_string(std::lround(h * 1e3)) + " mm");
    }
  }
  for (size_t k = 0; k < routes.size(); ++k) {
    const PathCollisionReport r = checker.CheckPath(routes[k]);
    if (!r.collision) {
      m.ok = true;
      m.trajectory = timed(routes[k]);
      return m;
    }
    why += "; " + route_name[k] + " it collides (" + r.at_first.closest.body_a + " / " + r.at_first.closest.body_b + ")";
  }
  m.message = why;
  return m;
}

ProcedureRecord RunProcedure(Arm& arm, OctScanner& scanner, const Workcell& w, const Scenario& s,
                             const ProcedureOptions& o, const ProcedureHooks& hooks) {
  const auto t0 = std::chrono::steady_clock::now();
  ProcedureRecord rec;
  Run r{arm, scanner, w, s, o, hooks, rec};
  if (!hooks.open_jaws || !hooks.close_jaws) r.plan_o.regrasp_arc_m = 0.0, r.path_o.regrasp_max_m = 0.0;
  r.q_park = ParkPose(s, o);
  std::string why;
  if (!o.IsValid(&why)) {
    rec.outcome = ProcedureOutcome::kRefused;
    rec.message = "procedure options: " + why;
  } else if (Calibrate(r) && AnalyseWound(r) && Plan(r) && Execute(r) && Grade(r)) {
    rec.outcome = ProcedureOutcome::kDone;
    r.Stage("done");
  }
  rec.wall_s = Since(t0);
  return rec;
}

}  // namespace octsuture
