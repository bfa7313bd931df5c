// octsuture move: the arm to home, the park pose or given joints through
// the scenario's backend (the simulated world, or the bench over EGM), on a
// collision-free route planned against the workcell — for bringing a bench
// up and for trying a scenario's poses.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <iomanip>
#include <iostream>
#include <numbers>
#include <sstream>

#include "common.h"
#include "hil/bench.h"
#include "octsuture/output_file.h"
#include "octsuture/procedure/procedure.h"
#include "sim/simulated_bench.h"
#include "sim/world.h"

namespace octsuture::cli {
namespace {

struct Args {
  CommonArgs common;
  std::string to;
  bool degrees = false;
  bool yes = false;
};

JointVector Target(const Args& a, const Scenario& s) {
  if (a.to == "home") return s.robot.q_home_rad;
  if (a.to == "park") return ParkPose(s, ProcedureOptions::FromScenario(s));
  std::vector<double> v;
  std::stringstream in(a.to);
  std::string item;
  while (std::getline(in, item, ',')) {
    size_t used = 0;
    double x = 0.0;
    try {
      x = std::stod(item, &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(x))
      throw std::runtime_error("--to: '" + item.substr(0, 40) + "' is not a number (home, park, or six joints q1,…,q6)");
    v.push_back(a.degrees ? x * std::numbers::pi / 180.0 : x);
  }
  if (v.size() != 6)
    throw std::runtime_error("--to: " + std::to_string(v.size()) + " values; home, park, or six joints q1,…,q6 (" +
                             (a.degrees ? "degrees" : "radians; --degrees for degrees") + ")");
  return Eigen::Map<const JointVector>(v.data());
}

void Run(const Args& a) {
  const Scenario s = LoadFromArgs(a.common);
  const JointVector to = Target(a, s);
  const std::string dir = a.common.out_dir.empty() ? std::string() : PrepareOutDir(a.common, "move", s);
  const bool bench = s.backend == "hil";
  std::unique_ptr<sim::World> world;
  std::unique_ptr<sim::SimulatedBench> simulated;
  std::unique_ptr<Workcell> believed;
  std::unique_ptr<hil::EgmArm> link;
  Arm* arm = nullptr;
  if (!bench || s.hil.world == "simulated") {
    sim::WorldOptions wo;
    wo.tissue_placed = false;
    world = std::make_unique<sim::World>(s, a.common.scenario_path, wo);
    if (bench) {
      sim::SimulatedBenchOptions bo;
      bo.log_path = dir.empty() ? "" : dir + "/egm.log";
      simulated = std::make_unique<sim::SimulatedBench>(*world, s, bo);
      arm = &simulated->arm();
    } else {
      arm = &world->arm();
    }
  } else {
    believed = std::make_unique<Workcell>(Workcell::FromScenario(s, a.common.scenario_path));
    const hil::EgmLinkOptions options = hil::LinkOptionsFromScenario(s, dir.empty() ? "" : dir + "/egm.log");
    link = std::make_unique<hil::EgmArm>(believed->robot, options, hil::NominalTip(*believed));
    std::cout << "EGM link on " << options.local.ToString() << "; waiting for the controller\n";
    arm = link.get();
  }
  const Workcell& w = world ? world->workcell() : *believed;
  const JointVector from = arm->JointPositions();
  const ProcedureOptions po = ProcedureOptions::FromScenario(s);
  const CollisionChecker checker = w.MakeChecker(w.X_EN_nominal);
  const FreeMove m = PlanFreeMove(w, checker, from, to, {s.robot.q_home_rad}, s.ik, po);
  std::cout << std::setprecision(5) << "from [" << from.transpose() << "] rad\n  to [" << to.transpose() << "] rad\n";
  if (!m.ok) throw std::runtime_error("no collision-free route: " + m.message);
  std::cout << "route: " << m.trajectory.t_s.size() << " knots over " << m.trajectory.t_s.back() << " s\n";
  if (bench && s.hil.world == "none" && !(a.yes || s.hil.yes)) {
    std::cout << "Move the arm? [y/N] " << std::flush;
    std::string line;
    if (!std::getline(std::cin, line) || (line != "y" && line != "Y" && line != "yes"))
      throw std::runtime_error("the operator did not confirm: nothing moved");
  }
  const OperatorStop stop(arm);  // Ctrl-C stops the motion
  arm->Execute(m.trajectory);
  const JointVector end = arm->JointPositions();
  std::cout << "reached [" << end.transpose() << "] rad (off by " << (end - to).cwiseAbs().maxCoeff() << " rad at most)\n";
  if (!dir.empty()) {
    nlohmann::json j = {{"from_rad", std::vector<double>(from.data(), from.data() + 6)},
                        {"to_rad", std::vector<double>(to.data(), to.data() + 6)},
                        {"reached_rad", std::vector<double>(end.data(), end.data() + 6)},
                        {"backend", s.backend},
                        {"hil_world", s.hil.world},
                        {"knots", m.trajectory.t_s.size()},
                        {"duration_s", m.trajectory.t_s.back()}};
    WriteFileAtomically(dir + "/move.json", j.dump(2) + "\n");
    std::cout << "wrote " << dir << "/move.json" << (bench ? ", egm.log" : "") << "\n";
  }
}

const Register reg{{"move", "Move the arm to home, the park pose or given joints through the scenario's backend (simulated, or the bench over EGM)",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      a->common.bench = true;
                      sub->add_option("scenario", a->common.scenario_path, "scenario YAML file")->required();
                      sub->add_option("--to", a->to, "home, park, or six joints q1,…,q6 (radians)")->required();
                      sub->add_flag("--degrees", a->degrees, "--to's joints in degrees");
                      sub->add_flag("--yes", a->yes, "on the bench: move without asking");
                      sub->add_option("--out", a->common.out_dir, "write move.json (and the bench's egm.log) here");
                      AddForceOption(sub, &a->common.force);
                      sub->add_option("--set", a->common.sets, "override a scenario key (repeatable)");
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
