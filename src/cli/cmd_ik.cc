// octsuture ik: inverse kinematics for needle poses in the OCT frame.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <set>
#include <numbers>

#include "common.h"
#include "octsuture/output_file.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/progress.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture::cli {
namespace {

struct Args {
  CommonArgs common;
  std::vector<double> p_ON_m;    // needle origin in O
  std::vector<double> rpy_ON_rad;  // needle orientation in O
  int random = 0;
  double cube_m = 10e-3;
  double max_angle_deg = 30.0;
  bool check_collision = false;
};

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
}

void RunOne(const Args& a, const Scenario& s, const Workcell& w) {
  Pose X_ON = w.NominalX_ON(s);
  if (!a.p_ON_m.empty()) X_ON.translation() = Eigen::Vector3d(a.p_ON_m[0], a.p_ON_m[1], a.p_ON_m[2]);
  if (!a.rpy_ON_rad.empty()) X_ON.linear() = RotationFromRpy({a.rpy_ON_rad[0], a.rpy_ON_rad[1], a.rpy_ON_rad[2]});
  const Pose X_WN = w.X_WO * X_ON;
  JointVector q;
  const IkSummary r = SolveIk(w.robot, w.tool_link, w.X_EN_nominal, X_WN, s.robot.q_home_rad, &q, s.ik);
  std::cout << std::setprecision(9) << "needle pose in O: p_ON = [" << X_ON.translation().transpose()
            << "] m, rpy = [" << RpyFromRotation(X_ON.linear()).transpose() << "] rad\n";
  std::cout << "IK: " << r.message << ", " << r.iterations << " iterations, " << r.restarts << " restarts\n"
            << "  position residual " << r.position_residual_m << " m, rotation residual " << r.rotation_residual_rad
            << " rad\n  q (rad): [" << q.transpose() << "]\n  q (deg): ["
            << (q * 180.0 / std::numbers::pi).transpose() << "]\n";
  const CollisionReport c = w.MakeChecker(w.X_EN_nominal).Check(q);
  std::cout << "collision: " << (c.collision ? "YES" : "no") << ", closest " << c.closest.body_a << " / "
            << c.closest.body_b << " at " << c.closest.clearance_m * 1e3 << " mm\n";
  for (const auto& k : c.contacts)
    std::cout << "  contact " << k.body_a << " / " << k.body_b << " clearance " << k.clearance_m * 1e3 << " mm\n";
  nlohmann::json j = {{"converged", r.converged},
                      {"message", r.message},
                      {"iterations", r.iterations},
                      {"position_residual_m", r.position_residual_m},
                      {"rotation_residual_rad", r.rotation_residual_rad},
                      {"q_rad", std::vector<double>(q.data(), q.data() + 6)},
                      {"collision", c.collision}};
  if (!a.common.out_dir.empty()) {
    const std::string dir = PrepareOutDir(a.common, "ik", s);
    WriteFileAtomically(dir + "/ik.json", j.dump(2) + "\n");
    std::cout << "wrote " << dir << "/ik.json\n";
  }
  if (!r.converged) throw CLI::RuntimeError(1);
}

void RunRandom(const Args& a, const Scenario& s, const Workcell& w) {
  const auto poses = SampleWorkspaceX_ON(s, a.random, a.cube_m, a.max_angle_deg * std::numbers::pi / 180.0, s.seed);
  const std::string dir = PrepareOutDir(a.common, "ik", s);
  OutputFile csv_file(dir + "/ik_random.csv");
  std::ostream& csv = csv_file.stream();
  csv << "i,converged,iterations,restarts,position_residual_m,rotation_residual_rad,time_s,collision,q1,q2,q3,q4,q5,q6\n";
  csv << std::setprecision(12);
  const CollisionChecker checker = w.MakeChecker(w.X_EN_nominal);
  int ok = 0, colliding = 0;
  std::map<std::string, int> pairs;  // "body | other" → solutions with that contact
  double worst_p = 0.0, worst_r = 0.0;
  std::vector<double> times;
  Progress progress("ik", poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    JointVector q;
    const auto t0 = std::chrono::steady_clock::now();
    const IkSummary r = SolveIk(w.robot, w.tool_link, w.X_EN_nominal, w.X_WO * poses[i], s.robot.q_home_rad, &q, s.ik);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    times.push_back(dt);
    bool col = false;
    if (a.check_collision) {
      const CollisionReport c = checker.Check(q);
      col = c.collision;
      std::set<std::string> here;
      auto part = [](const std::string& name) { return name.substr(0, name.find('/')); };
      for (const Contact& k : c.contacts) here.insert(part(k.body_a) + " | " + part(k.body_b));
      for (const auto& p : here) ++pairs[p];
    }
    if (r.converged) {
      ++ok;
      worst_p = std::max(worst_p, r.position_residual_m);
      worst_r = std::max(worst_r, r.rotation_residual_rad);
    }
    colliding += col;
    csv << i << ',' << r.converged << ',' << r.iterations << ',' << r.restarts << ',' << r.position_residual_m << ','
        << r.rotation_residual_rad << ',' << dt << ',' << col;
    for (int k = 0; k < 6; ++k) csv << ',' << q[k];
    csv << '\n';
    progress.Update(i + 1);
  }
  progress.Finish();
  const double rate = static_cast<double>(ok) / static_cast<double>(std::max<size_t>(1, poses.size()));
  nlohmann::json j = {{"poses", poses.size()},
                      {"cube_m", a.cube_m},
                      {"max_angle_deg", a.max_angle_deg},
                      {"converged", ok},
                      {"success_rate", rate},
                      {"worst_position_residual_m", worst_p},
                      {"worst_rotation_residual_rad", worst_r},
                      {"median_time_s", Percentile(times, 0.5)},
                      {"p99_time_s", Percentile(times, 0.99)}};
  if (a.check_collision) {
    j["colliding"] = colliding;
    j["contacts"] = pairs;
  }
  csv_file.Commit();
  WriteFileAtomically(dir + "/ik_random.json", j.dump(2) + "\n");
  std::cout << std::setprecision(6) << "IK on " << poses.size() << " random needle poses (" << a.cube_m * 1e3
            << " mm cube, within " << a.max_angle_deg << " deg): " << ok << " converged (" << 100.0 * rate
            << " %), worst residual " << worst_p << " m / " << worst_r << " rad, median "
            << Percentile(times, 0.5) * 1e6 << " us per solve";
  if (a.check_collision)
  {
    std::cout << "\ncollisions: " << colliding << " solutions (the workspace cube reaches into the tissue and below it):";
    for (const auto& [p, n] : pairs) std::cout << "\n  " << n << " with " << p;
  }
  std::cout << "\nwrote " << dir << "/ik_random.csv and ik_random.json\n";
}

const Register reg{{"ik", "Inverse kinematics of needle poses in the OCT frame (one pose, or --random N)",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      sub->add_option("--p-ON", a->p_ON_m, "needle origin in O, 3 numbers (m); default: volume centre")
                          ->expected(3)->delimiter(',');
                      sub->add_option("--rpy-ON", a->rpy_ON_rad, "needle orientation in O, roll,pitch,yaw (rad); default: nominal")
                          ->expected(3)->delimiter(',');
                      sub->add_option("--random", a->random, "solve N random poses in the OCT workspace instead")
                          ->check(CLI::Range(1, 100000000));
                      sub->add_option("--cube", a->cube_m, "edge of the workspace cube for --random (m)")
                          ->capture_default_str()
                          ->check(CLI::PositiveNumber);
                      sub->add_option("--max-angle", a->max_angle_deg, "largest turn from the nominal orientation for --random (deg)")
                          ->capture_default_str()
                          ->check(CLI::Range(0.0, 180.0));
                      sub->add_flag("--check-collision", a->check_collision, "also collision-check each --random solution");
                      sub->callback([a] {
                        const Scenario s = LoadFromArgs(a->common);
                        const Workcell w = Workcell::FromScenario(s, a->common.scenario_path);
                        if (a->random > 0) RunRandom(*a, s, w);
                        else RunOne(*a, s, w);
                      });
                    }}};

}  // namespace
}  // namespace octsuture::cli
