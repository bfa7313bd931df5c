// octsuture: the command-line shell around the core.  It holds no
// algorithm: each subcommand parses its options, calls the core and writes
// what it produced under --out.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <new>

#include <unistd.h>

#include "common.h"
#include "octsuture/oct/oct.h"
#include "sim/insertion.h"
#include "sim/simulated_bench.h"
#include "octsuture_version.h"

namespace octsuture::cli {

std::string& CommandLine() {
  static std::string line;
  return line;
}

std::vector<Subcommand>& Registry() {
  static std::vector<Subcommand> r;
  return r;
}

void AddSeedOption(CLI::App* sub, std::optional<std::uint64_t>* seed) {
  sub->add_option("--seed", *seed, "random seed, overriding the scenario's (0 to 2^63 - 1)")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            // digits only: CLI11 would wrap "-1" into 2^64 - 1
            const bool digits = !text.empty() && text.size() <= 19 &&
                                text.find_first_not_of("0123456789") == std::string::npos;
            if (!digits || std::stoull(text) > 9223372036854775807ULL)
              return "expected an integer in [0, 9223372036854775807], got '" + text.substr(0, 40) + "'";
            return "";
          },
          "UINT63"));
}

void AddForceOption(CLI::App* sub, bool* force) {
  sub->add_flag("--force", *force,
                "clear the output folder's earlier results first (only an octsuture output folder, never one "
                "holding an input); without it a folder that holds anything is refused");
}

void AddCommonOptions(CLI::App* sub, CommonArgs* a) {
  sub->add_option("scenario", a->scenario_path, "scenario YAML file (scenarios/default.yaml to start)")->required();
  sub->add_option("--out", a->out_dir, "output folder (default: results/<subcommand>/<name>-seed<seed>)");
  AddSeedOption(sub, &a->seed);
  AddForceOption(sub, &a->force);
  sub->add_option("--set", a->sets, "override a scenario key, e.g. --set robot.repeatability_m=2e-5 (repeatable)");
  sub->add_option_function<int>("--threads", [](int n) { SetOctThreads(n); },
                                "threads for the OCT's synthesis and processing, the needle's segmentation and registration and the tissue's back substitutions (default: every core; the results do not depend on it)")
      ->check(CLI::Range(1, 256));
}

namespace {
std::atomic<Arm*> g_stoppable{nullptr};
extern "C" void StopTheArm(int) {
  if (Arm* a = g_stoppable.load()) a->Stop();  // (Stop sets a flag: safe in a handler)
}
struct sigaction g_old_int, g_old_term;
}  // namespace

OperatorStop::OperatorStop(Arm* arm) {
  g_stoppable = arm;
  struct sigaction sa {};
  sa.sa_handler = StopTheArm;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
}

OperatorStop::~OperatorStop() {
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
  g_stoppable = nullptr;
}

bool RunFolderArgs::Takes(int trial) const { return only.empty() || std::find(only.begin(), only.end(), trial) != only.end(); }

void AddRunFolderOptions(CLI::App* sub, RunFolderArgs* a) {
  sub->add_option("--from", a->from, "the folder `octsuture run --volumes` wrote")->required()->check(CLI::ExistingDirectory);
  sub->add_option("--only", a->only, "only these trials (their numbers in the record)");
}

Scenario LoadFromArgs(const CommonArgs& a) {
  std::vector<Override> overrides;
  for (const auto& kv : a.sets) overrides.push_back(ParseOverride(kv));
  if (a.seed) overrides.emplace_back("seed", std::to_string(*a.seed));
  Scenario s = LoadScenario(a.scenario_path, overrides);
  if (s.backend == "hil" && !a.bench)
    throw std::runtime_error(a.scenario_path + ": key 'backend': 'hil' (the bench): this command runs on the simulated "
                             "world only; `octsuture run` and `octsuture move` run on the bench");
  return s;
}

double Rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? NAN : std::sqrt(s / static_cast<double>(v.size()));
}

void AddStudyOptions(CLI::App* sub, StudyArgs* a, const std::string& what, int default_trials, bool with_wounds,
                     bool with_reduced) {
  a->trials = default_trials;
  const std::string whats = what + (what.ends_with("ch") ? "es" : "s");
  sub->add_option("--trials", a->trials, "number of " + whats + "; " + what + " i (from --start) has seed seed·1000003 + i")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  sub->add_option("--start", a->start, "index of the first " + what + " (--start i --trials 1 reruns " + what + " i of a study)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  if (with_wounds)
    sub->add_flag("--random-wounds", a->random_wounds,
                  "draw each " + what + "'s wound (shape, width 2.5-5.1 mm, depth 1.2-3.1 mm, tilt ±9°); else the scenario's wound");
  if (with_reduced)
    sub->add_flag("--reduced", a->reduced, "test resolution: 400 × 360 A-scans per volume, at most 6 calibration views");
}

Scenario TrialScenario(const Scenario& base, const StudyArgs& a, int i) {
  return a.random_wounds ? sim::RandomStitchScenario(base, i) : sim::StitchScenario(base, i);
}

void ApplyReduced(bool reduced, Scenario* s) {
  if (!reduced) return;
  s->oct.samples = Eigen::Vector3i(400, s->oct.samples.y(), 360);
  s->calibration.views = std::min(s->calibration.views, 6);
}

std::string PrepareOutDir(const CommonArgs& a, const std::string& subcommand, const Scenario& s,
                          const std::vector<std::string>& inputs) {
  const std::string dir = !a.out_dir.empty()
                              ? a.out_dir
                              : ProjectPath("results/" + subcommand + "/" + s.name + "-seed" + std::to_string(s.seed));
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) throw std::runtime_error(dir + ": --out names a file, not a folder");
  if (fs::is_directory(dir, ec) && !fs::is_empty(dir, ec)) {
    std::string example;
    for (const auto& e : fs::directory_iterator(dir)) {
      example = e.path().filename().string();
      break;
    }
    if (!a.force)
      throw std::runtime_error(dir + ": holds earlier results ('" + example +
                               "' among them); --force clears them first, or choose another --out");
    if (!fs::exists(fs::path(dir) / "scenario.resolved.yaml"))
      throw std::runtime_error(dir + ": --force clears only an octsuture output folder (one holding "
                               "scenario.resolved.yaml); this one holds '" + example + "' and is left as it is");
    // never an input: the scenario, a recording, a run folder read from
    const fs::path root = fs::weakly_canonical(dir, ec);
    std::vector<std::string> read = inputs;
    read.push_back(a.scenario_path);
    for (const std::string& in : read) {
      if (in.empty()) continue;
      const fs::path p = fs::weakly_canonical(in, ec);
      // the input in the folder, or the folder itself (a folder below an input
      // folder, as --from D --out D/out, is cleared: the input is not in it)
      const auto r = std::mismatch(root.begin(), root.end(), p.begin(), p.end()).first;
      if (r == root.end())
        throw std::runtime_error(dir + ": --force would clear " + in + ", which this command reads; choose another --out");
    }
    for (const auto& e : fs::directory_iterator(dir)) fs::remove_all(e.path());
  }
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir + ": cannot make the output folder (--out): " + ec.message());
  const std::string cmd = CommandLine().empty() ? "octsuture " + subcommand + " " + a.scenario_path : CommandLine();
  const std::time_t now = std::time(nullptr);
  char when[64];
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
  WriteScenario(s, dir + "/scenario.resolved.yaml",
                "Resolved scenario: every key, defaults included.\nMade by: " + cmd + "\nFrom commit: " +
                    OCTSUTURE_COMMIT + "\nAt: " + when);
  return dir;
}

}  // namespace octsuture::cli

int main(int argc, char** argv) {
#ifdef __linux__
  // OpenBLAS (the tissue's sparse solves) sets itself up, as it loads, for
  // OPENBLAS_NUM_THREADS threads or one per core, and the last digits of the
  // stitch's forces and crossings depend on that set-up even where it then
  // runs on one thread: the same seed would give other bytes on a machine
  // with another core count. So the program starts again, once, with
  // OPENBLAS_NUM_THREADS=1 (as every campaign's trial always has; where the
  // restart fails it goes on as it is).
  if (const char* blas = std::getenv("OPENBLAS_NUM_THREADS"); !blas || std::strcmp(blas, "1") != 0) {
    if (setenv("OPENBLAS_NUM_THREADS", "1", 1) == 0) execv("/proc/self/exe", argv);
  }
#endif
  using namespace octsuture::cli;
  CLI::App app{
      "octsuture: autonomous robotic micro-suturing under OCT guidance (simulated and real bench).\n"
      "Every subcommand takes SCENARIO.yaml [--out DIR] [--seed N] [--set key=value ...]."};
  app.require_subcommand(1);
  {
    // the full command line, for every result's provenance (quoted where a word needs it)
    std::string& line = CommandLine();
    line = "octsuture";
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      const bool plain = !a.empty() && a.find_first_of(" \t'\"$\\;&|<>()*?") == std::string::npos;
      std::string quoted = "'";
      for (char c : a) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
      line += " " + (plain ? a : quoted + "'");
    }
  }
  {
    // this executable runs the fake controller of a simulated bench (hil.egm.fake process)
    std::error_code ec;
    const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) octsuture::sim::SetFakeEgmProgram(self.string());
  }
  app.set_version_flag("--version", std::string("octsuture 0.1.0 (") + OCTSUTURE_COMMIT + ")");
  auto& reg = Registry();
  std::sort(reg.begin(), reg.end(), [](const Subcommand& a, const Subcommand& b) { return std::string(a.name) < b.name; });
  for (const auto& s : reg) s.setup(app.add_subcommand(s.name, s.help));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version succeed; every command-line error exits 1
    return app.exit(e) == 0 ? 0 : 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "octsuture: error: out of memory (the system refused an allocation) in: " << CommandLine() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "octsuture: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
