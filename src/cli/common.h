// What every subcommand shares: SCENARIO [--out DIR] [--seed N] [--set key=value ...].
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "octsuture/kinematics/arm.h"
#include "octsuture/output_file.h"
#include "octsuture/scenario.h"

namespace CLI {
class App;
}

namespace octsuture::cli {

struct CommonArgs {
  std::string scenario_path;
  std::string out_dir;                 // empty: results/<subcommand>/<name>-seed<seed>
  std::optional<std::uint64_t> seed;   // overrides the scenario's seed
  std::vector<std::string> sets;       // key=value
  bool force = false;                  // --force: clear the output folder's earlier results first
  bool bench = false;                  // the command runs on the bench too (backend hil)
};

// The command line as typed (set by main), for provenance.
std::string& CommandLine();
// --force (see PrepareOutDir)
void AddForceOption(CLI::App* sub, bool* force);
// --seed N: 0 to 2^63 - 1, refused as typed otherwise (a negative seed would wrap)
void AddSeedOption(CLI::App* sub, std::optional<std::uint64_t>* seed);
// Adds the shared positional and options to a subcommand.
void AddCommonOptions(CLI::App* sub, CommonArgs* args);
// The subcommands that work on a `run --volumes` folder: --from DIR (required)
// and --only N ... (those trials of its record).
struct RunFolderArgs {
  std::string from;
  std::vector<int> only;
  bool Takes(int trial) const;  // no --only, or trial among them
};
void AddRunFolderOptions(CLI::App* sub, RunFolderArgs* args);
// Loads the scenario with --seed and --set applied.
Scenario LoadFromArgs(const CommonArgs& args);
// Creates the output folder and saves the resolved scenario in it
// (scenario.resolved.yaml); returns the folder. A folder that holds anything
// is refused unless --force; --force clears it first, but only an octsuture
// output folder (one holding a scenario.resolved.yaml) that holds neither the
// scenario nor any of `inputs` (what the subcommand reads besides it; empty
// ones are skipped).
std::string PrepareOutDir(const CommonArgs& args, const std::string& subcommand, const Scenario& s,
                          const std::vector<std::string>& inputs = {});

// The study options every study subcommand shares, with one meaning each:
// --trials N, --start I (trial i's seed is seed·1000003 + i, whatever the
// subcommand), --random-wounds (each trial draws its wound: shape, width
// 2.5-5.1 mm, depth 1.2-3.1 mm, tilt ±9°; else the scenario's wound) and,
// where the subcommand images, --reduced (test resolution: 400 × 360 A-scans
// per volume, at most 6 calibration views).
struct StudyArgs {
  int trials = 1;
  int start = 0;
  bool random_wounds = false;
  bool reduced = false;
};
// `what`: what one trial is ("trial", "stitch", "wound"); `default_trials`
// the subcommand's default count; --random-wounds where the wound matters,
// --reduced where the subcommand images
void AddStudyOptions(CLI::App* sub, StudyArgs* args, const std::string& what, int default_trials, bool with_wounds,
                     bool with_reduced);
// trial i's scenario (its seed, and its wound with --random-wounds)
Scenario TrialScenario(const Scenario& base, const StudyArgs& args, int i);
// test resolution (--reduced) applied to the scenario (no change when `reduced` is false)
void ApplyReduced(bool reduced, Scenario* s);

// root mean square of the values; NaN when there are none
double Rms(const std::vector<double>& v);
using ::octsuture::CsvField;  // (octsuture/output_file.h)

// The operator's stop on the bench: while one lives, Ctrl-C (SIGINT) or
// SIGTERM stops the arm's motion (Arm::Stop: the link holds and latches)
// instead of killing the process; the signals' former handling comes back
// when it goes.
class OperatorStop {
 public:
  explicit OperatorStop(Arm* arm);
  ~OperatorStop();
  OperatorStop(const OperatorStop&) = delete;
  OperatorStop& operator=(const OperatorStop&) = delete;
};

// A subcommand registers itself with a name, a one-line help and a setup
// function that adds its options and sets its callback.
struct Subcommand {
  const char* name;
  const char* help;
  std::function<void(CLI::App*)> setup;
};
std::vector<Subcommand>& Registry();
struct Register {
  explicit Register(Subcommand s) { Registry().push_back(std::move(s)); }
};

}  // namespace octsuture::cli
