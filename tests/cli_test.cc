// The command-line tool as a user meets it.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>
#include <chrono>
#include <thread>

#include <unistd.h>

#include <sys/wait.h>

#include <gtest/gtest.h>

#include "hil/egm_arm.h"
#include "octsuture/kinematics/workcell.h"
#include "octsuture/scenario.h"

namespace {

struct Result {
  int status;
  std::string output;  // stdout and stderr
};

// a whole shell command line (its own redirections); status −1 where it did
// not start or did not exit
Result RunShell(const std::string& cmd) {
  FILE* p = popen(cmd.c_str(), "r");
  Result r{-1, ""};
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// (env: variable assignments for the command, e.g. "OPENBLAS_NUM_THREADS=4 ")
Result RunCli(const std::string& args, const std::string& env = "") {
  return RunShell(env + OCTSUTURE_CLI + " " + args + " 2>&1");
}

const std::string kDefault = std::string(OCTSUTURE_SOURCE_DIR) + "/scenarios/default.yaml";
// the exact bench (octsuture::ExactBench) as --set options, for the default scenario
const std::string kExactBench = [] {
  std::string options;
  for (const std::string& name : octsuture::AddedErrorSources()) options += " --set errors." + name + "=false";
  return options;
}();

// the study scripts' exact bench (scripts/exact_bench.sh) is the scenario's
TEST(Cli, TheScriptsExactBenchIsTheScenariosAddedErrorSourcesOff) {
  const Result r = RunShell(std::string(OCTSUTURE_SOURCE_DIR) + "/scripts/exact_bench.sh");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output, kExactBench);
}

// an empty folder of this name under the build tree, for one test's outputs
std::string FreshFolder(const std::string& name) {
  const std::string dir = std::string(OCTSUTURE_BINARY_DIR) + "/" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// one CSV line's fields, a quoted field (a message with a comma in it) read
// whole and unquoted
std::vector<std::string> CsvFields(const std::string& line) {
  std::vector<std::string> f(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"')
      f.back() += '"', ++i;
    else if (c == '"')
      quoted = !quoted;
    else if (c == ',' && !quoted)
      f.emplace_back();
    else
      f.back() += c;
  }
  return f;
}

TEST(Cli, HelpListsTheSubcommands) {
  const Result r = RunCli("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.output.find("check-scenario"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ik"), std::string::npos);
  for (const char* sub : {"check-scenario", "ik", "needle-model", "calibrate", "wound-analysis", "run", "grading"}) {
    const Result h = RunCli(std::string(sub) + " --help");
    EXPECT_EQ(h.status, 0) << sub;
    EXPECT_NE(h.output.find("--set"), std::string::npos) << h.output;
  }
}

TEST(Cli, CommandLineErrorsExitWithStatus1) {
  // an unknown option, a missing scenario, a value out of its range
  for (const std::string& args : {"check-scenario " + kDefault + " --bogus", std::string("check-scenario"),
                                 "run " + kDefault + " --trials 0", std::string("no-such-subcommand")}) {
    const Result r = RunCli(args);
    EXPECT_EQ(r.status, 1) << args << "\n" << r.output;
    EXPECT_FALSE(r.output.empty()) << args;
  }
}

TEST(Cli, AnOutputFolderThatCannotBeMadeIsNamed) {
  // "filesystem error: … File name too long" named neither the option nor what was asked
  const Result r = RunCli("check-scenario " + kDefault + " --out " + testing::TempDir() + "/" + std::string(300, 'x'));
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("cannot make the output folder (--out)"), std::string::npos) << r.output;
}

TEST(Cli, ANegativeSeedIsRefusedNamingTheSeedOption) {
  for (const char* seed : {"-1", "9223372036854775808", "12x"}) {
    const Result r = RunCli("check-scenario " + kDefault + " --seed " + seed);
    EXPECT_EQ(r.status, 1) << seed << "\n" << r.output;
    EXPECT_NE(r.output.find("--seed"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("--set"), std::string::npos) << r.output;  // not blamed on an option never typed
  }
  const Result ok = RunCli("check-scenario " + kDefault + " --seed 9223372036854775807");
  EXPECT_EQ(ok.status, 0) << ok.output;
}

// A volume that the process's memory limit cannot hold is refused with its
// size and pattern, not a bare std::bad_alloc (the limit: ulimit -v, which a
// sanitizer's shadow memory cannot live under)
TEST(Cli, AVolumeThatDoesNotFitInMemoryIsNamed) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer reserves more address space than any ulimit -v the test could set";
#else
  constexpr long kLimitKb = 800000;  // the process's own ~0.5 GB, not the whole volume's 0.77 GB beside it
  const std::string dir = testing::TempDir() + "/volume_out_of_memory";
  std::filesystem::remove_all(dir);
  const std::string cmd = "ulimit -v " + std::to_string(kLimitKb) + "; " + std::string(OCTSUTURE_CLI) + " scan " +
                          kDefault + " --out " + dir + " 2>&1";
  const Result r = RunShell(cmd);
  const std::string& out = r.output;
  ASSERT_NE(r.status, -1) << out;
  EXPECT_EQ(r.status, 1) << out;
  EXPECT_NE(out.find("1327 × 800 × 725 voxels, 0.77 GB) does not fit in the memory"), std::string::npos) << out;
  EXPECT_EQ(out.find("std::bad_alloc"), std::string::npos) << out;
#endif
}

TEST(Cli, AReplayNeverOverwritesItsRecording) {
  const std::string dir = testing::TempDir() + "/replay_into_itself";
  std::filesystem::remove_all(dir);
  const Result rec = RunCli("scan " + kDefault + " --pattern bscan --ascans 40 --raw --out " + dir);
  ASSERT_EQ(rec.status, 0) << rec.output;
  const std::string raw = dir + "/spectra.octraw";
  const auto size = std::filesystem::file_size(raw);
  // --raw into the folder it replays from truncated the recording before
  // reading it: the folder holds results, and with --force it holds the input
  const Result again = RunCli("scan " + kDefault + " --replay " + raw + " --raw --out " + dir);
  EXPECT_EQ(again.status, 1) << again.output;
  EXPECT_NE(again.output.find("holds earlier results"), std::string::npos) << again.output;
  const Result forced = RunCli("scan " + kDefault + " --replay " + raw + " --raw --out " + dir + " --force");
  EXPECT_EQ(forced.status, 1) << forced.output;
  EXPECT_NE(forced.output.find(raw + ", which this command reads"), std::string::npos) << forced.output;
  EXPECT_EQ(std::filesystem::file_size(raw), size);
  const Result replay = RunCli("scan " + kDefault + " --replay " + raw + " --out " + dir + "/replayed");
  EXPECT_EQ(replay.status, 0) << replay.output;
}

TEST(Cli, AnEarlierRunsResultsAreClearedOnlyWithForce) {
  const std::string dir = testing::TempDir() + "/earlier_results";
  std::filesystem::remove_all(dir);
  const std::string check = "check-scenario " + kDefault + " --out " + dir;
  ASSERT_EQ(RunCli(check).status, 0);
  std::ofstream(dir + "/from_the_first_run.csv") << "x\n";
  // a second run beside the first's files left them mixed
  const Result again = RunCli(check);
  EXPECT_EQ(again.status, 1) << again.output;
  EXPECT_NE(again.output.find("--force"), std::string::npos) << again.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/from_the_first_run.csv"));
  const Result forced = RunCli(check + " --force");
  EXPECT_EQ(forced.status, 0) << forced.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/from_the_first_run.csv"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/scenario.resolved.yaml"));
  // a folder that is not an octsuture output is never cleared
  const std::string other = testing::TempDir() + "/not_an_output";
  std::filesystem::remove_all(other);
  std::filesystem::create_directories(other);
  std::ofstream(other + "/notes.txt") << "keep\n";
  const Result refused = RunCli("check-scenario " + kDefault + " --out " + other + " --force");
  EXPECT_EQ(refused.status, 1) << refused.output;
  EXPECT_TRUE(std::filesystem::exists(other + "/notes.txt"));
}

TEST(Cli, ChecksTheDefaultScenario) {
  const Result r = RunCli("check-scenario " + kDefault);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("valid scenario"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("collision-free"), std::string::npos) << r.output;
}

TEST(Cli, ACommandOfTheSimulatedWorldAloneRefusesTheBench) {
  // at once, naming the key, before anything runs
  const Result r = RunCli("calibrate " + kDefault + " --set backend=hil --out " + testing::TempDir() + "/hil_refused");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("key 'backend': 'hil' (the bench): this command runs on the simulated world only"),
            std::string::npos) << r.output;
  const Result check = RunCli("check-scenario " + kDefault + " --set backend=hil");
  EXPECT_EQ(check.status, 0) << check.output;
  EXPECT_NE(check.output.find("backend hil"), std::string::npos) << check.output;
  // a board this build does not have, or a simulated board off the simulated world, is named
  const Result board = RunCli("check-scenario " + kDefault + " --set backend=hil --set hil.digitizer.board=simulated");
  EXPECT_EQ(board.status, 1) << board.output;
  EXPECT_NE(board.output.find("hil.digitizer.board"), std::string::npos) << board.output;
}

// the bench's path (the EGM link to a fake controller moving the simulated
// world's arm) brings the arm to its park pose; bad joints are named
TEST(Cli, MoveTakesTheArmToItsParkPoseOverTheBenchsPath) {
  const std::string dir = FreshFolder("cli_move");
  const Result r = RunCli("move " + kDefault + " --to park --set backend=hil --set hil.world=simulated"
                          " --set hil.safety.watchdog_s=30 --yes --out " + dir + "/park");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("reached"), std::string::npos) << r.output;
  std::ifstream j(dir + "/park/move.json");
  EXPECT_TRUE(j.good());
  const Result log = RunCli("egm-log " + dir + "/park/egm.log");
  EXPECT_NE(log.output.find("done: 1"), std::string::npos) << log.output;
  for (const std::string& to : {std::string("1,2,3"), std::string("0,0,0,0,0,x")}) {
    const Result bad = RunCli("move " + kDefault + " --to " + to);
    EXPECT_EQ(bad.status, 1) << bad.output;
    EXPECT_NE(bad.output.find("--to:"), std::string::npos) << bad.output;
  }
}

TEST(Cli, BadInputGivesAClearErrorAndFailure) {
  const Result missing = RunCli("check-scenario /nonexistent/x.yaml");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.output.find("/nonexistent/x.yaml: scenario file not found"), std::string::npos) << missing.output;
  const Result bad_set = RunCli("check-scenario " + kDefault + " --set robot.speed=3");
  EXPECT_EQ(bad_set.status, 1);
  EXPECT_NE(bad_set.output.find("unknown key 'robot.speed'"), std::string::npos) << bad_set.output;
  const Result no_sub = RunCli("");
  EXPECT_NE(no_sub.status, 0);
  // a calibration needs at least three views: refused before anything runs
  const Result few = RunCli("calibrate " + kDefault + " --views 2");
  EXPECT_NE(few.status, 0);
  EXPECT_NE(few.output.find("--views"), std::string::npos) << few.output;
  const Result few_key = RunCli("check-scenario " + kDefault + " --set calibration.views=2");
  EXPECT_EQ(few_key.status, 1);
  EXPECT_NE(few_key.output.find("calibration.views"), std::string::npos) << few_key.output;
  // the trial and the wound-analysis study refuse bad options before anything runs
  const Result no_trials = RunCli("run " + kDefault + " --trials 0");
  EXPECT_NE(no_trials.status, 0);
  EXPECT_NE(no_trials.output.find("--trials"), std::string::npos) << no_trials.output;
  const Result half_undercut = RunCli("wound-analysis " + kDefault + " --undercut 0.4e-3");
  EXPECT_NE(half_undercut.status, 0);
  EXPECT_NE(half_undercut.output.find("--undercut"), std::string::npos) << half_undercut.output;
  const Result bad_material = RunCli("wound-analysis " + kDefault + " --materials steel");
  EXPECT_NE(bad_material.status, 0);
  EXPECT_NE(bad_material.output.find("--materials"), std::string::npos) << bad_material.output;
}

TEST(Cli, RegradeNamesWhatIsMissing) {
  const std::string dir = std::string(OCTSUTURE_BINARY_DIR) + "/cli_test_regrade";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string out = " --out " + dir + "/out";
  // no record in the folder
  const Result none = RunCli("regrade " + kDefault + " --from " + dir + out);
  EXPECT_EQ(none.status, 1);
  EXPECT_NE(none.output.find(dir + "/trials.json: cannot open"), std::string::npos) << none.output;
  // a record that is not JSON
  std::ofstream(dir + "/trials.json") << "[{\"trial\": 0,";
  const Result bad = RunCli("regrade " + kDefault + " --from " + dir + out);
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.output.find(dir + "/trials.json: not JSON"), std::string::npos) << bad.output;
  // a record whose trials have no saved volumes
  std::ofstream(dir + "/trials.json") << "[{\"trial\": 0, \"material\": \"phantom\"}]";
  const Result empty = RunCli("regrade " + kDefault + " --from " + dir + out);
  EXPECT_EQ(empty.status, 1);
  EXPECT_NE(empty.output.find("no trial with a grading volume"), std::string::npos) << empty.output;
}

TEST(Cli, ReplanPlansASavedWoundAndNamesWhatIsMissing) {
  const std::string dir = std::string(OCTSUTURE_BINARY_DIR) + "/cli_test_replan";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir + "/volumes");
  const std::string out = " --out " + dir + "/out";
  const Result none = RunCli("replan " + kDefault + " --from " + dir + out);
  EXPECT_EQ(none.status, 1);
  EXPECT_NE(none.output.find(dir + "/trials.json: cannot open"), std::string::npos) << none.output;
  std::ofstream(dir + "/trials.json")
      << "[{\"trial\": 0, \"material\": \"phantom\", \"estimates\": {\"outcome\": \"refused\", \"stage\": \"plan\", "
         "\"plan\": {\"ok\": false}}}]";
  const Result empty = RunCli("replan " + kDefault + " --from " + dir + out);
  EXPECT_EQ(empty.status, 1);
  EXPECT_NE(empty.output.find("no trial with a wound volume"), std::string::npos) << empty.output;
  // the default wound's B-scan across the middle of the field, as the procedure takes it
  const Result scan = RunCli("scan " + kDefault + " --pattern bscan --pose home --out " + dir + "/scan");
  ASSERT_EQ(scan.status, 0) << scan.output;
  std::filesystem::copy_file(dir + "/scan/volume.nrrd", dir + "/volumes/wound_0.nrrd");
  const Result r = RunCli("replan " + kDefault + " --from " + dir + out + " --profiles --force");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("trial 0 (phantom): was not planned; now planned at 80 %"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1 of 1 planned now (0 were)"), std::string::npos) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/out/replan.csv"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/out/profile_0.csv"));
}

TEST(Cli, GradingMeasuresTheGraderOnAKnownTrack) {
  const std::string out = std::string(OCTSUTURE_BINARY_DIR) + "/cli_test_grading";
  std::filesystem::remove_all(out);
  // a plan offset needs three components: refused before anything runs
  const Result bad = RunCli("grading " + kDefault + " --plan-offset=80,-56");
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.output.find("--plan-offset"), std::string::npos) << bad.output;
  // on the exact bench the grader finds a known track within 30 um (the
  // scanner's geometry and the tissue's true index, uncorrected, put it
  // farther: the error budget measures them)
  const Result r = RunCli("grading " + kDefault + kExactBench + " --rigid --trials 1 --out " + out);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("1 graded"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("0 above 30.0 um"), std::string::npos) << r.output;
  EXPECT_TRUE(std::filesystem::exists(out + "/grading.csv"));
  EXPECT_TRUE(std::filesystem::exists(out + "/grading.json"));
}

TEST(Cli, AWriteThatFailsIsAnErrorNamingTheFileAndLeavesNoTruncatedResult) {
  // a file-size limit of 64 KiB (dash counts 512-byte blocks) with SIGXFSZ
  // ignored: a write past it fails with EFBIG, as on a full disk
  const std::string out = std::string(OCTSUTURE_BINARY_DIR) + "/cli_test_full";
  std::filesystem::remove_all(out);
  const std::string cmd = "sh -c 'ulimit -f 128; trap \"\" XFSZ; exec " + std::string(OCTSUTURE_CLI) + " ik " + kDefault +
                          " --out " + out + " --seed 3 --random 2000' 2>&1";
  const Result r = RunShell(cmd);
  const std::string& output = r.output;
  ASSERT_NE(r.status, -1) << output;
  EXPECT_EQ(r.status, 1) << output;
  EXPECT_NE(output.find("cannot write " + out + "/ik_random.csv"), std::string::npos) << output;
  EXPECT_EQ(output.find("wrote"), std::string::npos) << output;
  // the scenario (small) was written; the CSV is neither there nor left half-written
  EXPECT_TRUE(std::filesystem::exists(out + "/scenario.resolved.yaml"));
  EXPECT_FALSE(std::filesystem::exists(out + "/ik_random.csv"));
  for (const auto& e : std::filesystem::directory_iterator(out))
    EXPECT_EQ(e.path().string().find(".partial"), std::string::npos) << e.path();
}

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// a run's record without what measures time: trials.json's "timings_s"
// entries and "wall_s", and trials.csv's wall_s column
std::string WithoutTimes(const std::string& text, bool csv) {
  std::istringstream in(text);
  std::string line, out;
  bool in_timings = false;
  int wall_column = -1;
  while (std::getline(in, line)) {
    if (csv) {  // fields split at commas outside quotes
      std::vector<std::string> fields(1);
      bool quoted = false;
      for (char ch : line) {
        if (ch == '"') quoted = !quoted;
        if (ch == ',' && !quoted)
          fields.emplace_back();
        else
          fields.back() += ch;
      }
      if (wall_column < 0) wall_column = static_cast<int>(std::find(fields.begin(), fields.end(), "wall_s") - fields.begin());
      for (int k = 0; k < static_cast<int>(fields.size()); ++k)
        if (k != wall_column) out += fields[static_cast<size_t>(k)] + ",";
      out += "\n";
      continue;
    }
    if (line.find("\"timings_s\"") != std::string::npos) in_timings = true;
    if (in_timings || line.find("\"wall_s\"") != std::string::npos ||
        line.find("\"factorisation_wait_s\"") != std::string::npos) {
      if (in_timings && line.find('}') != std::string::npos) in_timings = false;
      continue;
    }
    out += line + "\n";
  }
  return out;
}

// The same bytes on one and two threads, and whatever OPENBLAS_NUM_THREADS
// says (OpenBLAS, under the tissue's sparse solves, would otherwise set
// itself up for a thread per core, and the last digits of the stitch's
// forces and crossings would follow the machine's core count)
TEST(Cli, ScanAndRunGiveTheSameBytesOnOneAndTwoThreads) {
  const std::string out = std::string(OCTSUTURE_BINARY_DIR) + "/cli_test_threads";
  std::filesystem::remove_all(out);
  for (int n : {1, 2}) {
    const std::string d = out + "/" + std::to_string(n);
    const std::string blas = "OPENBLAS_NUM_THREADS=" + std::to_string(n == 1 ? 1 : 4) + " ";
    const Result scan = RunCli("scan " + kDefault + " --reduced --threads " + std::to_string(n) + " --out " + d + "/scan");
    ASSERT_EQ(scan.status, 0) << scan.output;
    const Result run = RunCli("run " + kDefault + " --reduced --trials 1 --no-pictures --threads " + std::to_string(n) +
                              " --out " + d + "/run", blas);
    ASSERT_EQ(run.status, 0) << run.output;
  }
  for (const char* f : {"scan/volume.nrrd", "scan/mip.png", "scan/bscan.png", "run/summary.json"}) {
    const std::string a = ReadFile(out + "/1/" + f), b = ReadFile(out + "/2/" + f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_TRUE(a == b) << f << " differs between 1 and 2 threads";
  }
  for (const char* f : {"run/trials.json", "run/trials.csv"}) {
    const bool csv = std::string(f).ends_with(".csv");
    const std::string a = WithoutTimes(ReadFile(out + "/1/" + f), csv), b = WithoutTimes(ReadFile(out + "/2/" + f), csv);
    EXPECT_GT(a.size(), 100u) << f;
    EXPECT_TRUE(a == b) << f << " differs between 1 and 2 threads (times aside)";
  }
  const Result bad = RunCli("scan " + kDefault + " --threads 0 --out " + out + "/0");
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("--threads"), std::string::npos) << bad.output;
}

// A campaign's local engine: one process per trial, records written whole;
// a rerun runs only the trials without a record and those whose process
// died, and leaves the others as they were; the merged records are those of
// an uninterrupted run (times aside)
TEST(Cli, ACampaignResumesOnlyWhatIsMissingOrCrashed) {
  const std::string out = FreshFolder("cli_test_campaign");
  const std::string file = out + "/tiny.yaml";
  std::ofstream(file) << "name: tiny\nbase: " << kDefault
                      << "\nseed: 5\ntrials_per_cell: 2\n"
                         "set:\n  oct.samples: [400, 1327, 360]\n  calibration.views: 6\n";
  const std::string dir = out + "/run";
  const Result first = RunCli("campaign run " + file + " --out " + dir + " --jobs 2");
  ASSERT_EQ(first.status, 0) << first.output;
  const Result merged = RunCli("campaign merge " + dir);
  ASSERT_EQ(merged.status, 0) << merged.output;
  const std::string csv = WithoutTimes(ReadFile(dir + "/trials.csv"), true);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3) << csv;  // the header and two trials
  const std::string kept = ReadFile(dir + "/trials/c000_t0000.json");
  ASSERT_FALSE(kept.empty());
  // trial 1's record gone (a killed trial), then marked as a process that died
  for (int pass = 0; pass < 2; ++pass) {
    std::filesystem::remove(dir + "/trials/c000_t0001.json");
    if (pass == 1) std::ofstream(dir + "/trials/c000_t0001.json") << "{\"cell\": 0, \"index\": 1, \"crashed\": true}\n";
    const Result status = RunCli("campaign status " + dir);
    EXPECT_NE(status.output.find(pass == 0 ? "1 not run" : "1 crashed"), std::string::npos) << status.output;
    const Result again = RunCli("campaign run " + file + " --out " + dir);
    ASSERT_EQ(again.status, 0) << again.output;
    EXPECT_NE(again.output.find("1 done before, 1 to run"), std::string::npos) << again.output;
    EXPECT_EQ(ReadFile(dir + "/trials/c000_t0000.json"), kept) << "a finished trial was touched";
    ASSERT_EQ(RunCli("campaign merge " + dir).status, 0);
    EXPECT_EQ(WithoutTimes(ReadFile(dir + "/trials.csv"), true), csv) << "pass " << pass;
  }
  // the tables: the true 3-D RMSE over all four points against one computed
  // here from the merged CSV, inside its own bootstrap interval
  const Result tables = RunCli("campaign tables " + dir);
  ASSERT_EQ(tables.status, 0) << tables.output;
  {
    std::istringstream rows(ReadFile(dir + "/trials.csv"));
    std::string line;
    std::getline(rows, line);
    const std::vector<std::string> head = CsvFields(line);
    double sum = 0.0;
    int n = 0;
    while (std::getline(rows, line)) {
      const std::vector<std::string> f = CsvFields(line);
      if (f[std::find(head.begin(), head.end(), "outcome") - head.begin()] != "complete") continue;
      for (const char* p : {"right_bite", "right_exit", "left_bite", "left_exit"}) {
        const double e = std::stod(f[std::find(head.begin(), head.end(), std::string(p) + "_truth_3d_m") - head.begin()]);
        sum += e * e, ++n;
      }
    }
    ASSERT_GT(n, 0);
    const double expected_mm = std::sqrt(sum / n) * 1e3;
    const std::string t = ReadFile(dir + "/tables/tables.csv");
    const std::string key = "phantom,truth,total,3d,";
    const size_t at = t.find(key);
    ASSERT_NE(at, std::string::npos) << t;
    std::stringstream values(t.substr(at + key.size()));
    double rmse = 0, lo = 0, hi = 0;
    char comma = 0;
    values >> rmse >> comma >> lo >> comma >> hi;
    EXPECT_NEAR(rmse, expected_mm, 0.0005) << t;  // (the table's three decimals)
    EXPECT_LE(lo, rmse);
    EXPECT_GE(hi, rmse);
    EXPECT_TRUE(std::filesystem::exists(dir + "/tables/tables.md") && std::filesystem::exists(dir + "/tables/tables.tex"));
  }
  // a second engine into the folder while one holds it is refused
  {
    const Result held = RunShell("flock " + dir + "/.engine.lock " + OCTSUTURE_CLI + " campaign run " + file + " --out " + dir + " 2>&1");
    EXPECT_EQ(held.status, 1) << held.output;
    EXPECT_NE(held.output.find("another `octsuture campaign run` is running into this folder"), std::string::npos) << held.output;
  }
  // another campaign into the same folder is refused, the folder untouched
  std::ofstream(out + "/other.yaml") << "name: tiny\nbase: " << kDefault << "\nseed: 6\ntrials_per_cell: 2\n";
  const Result other = RunCli("campaign run " + out + "/other.yaml --out " + dir);
  EXPECT_EQ(other.status, 1) << other.output;
  EXPECT_NE(other.output.find("holds another campaign"), std::string::npos) << other.output;
  // a bad campaign file starts nothing
  std::ofstream(out + "/bad.yaml") << "name: tiny\nbase: " << kDefault << "\nseed: 6\ntrials_per_cell: 2\naxes:\n  tissue.material: []\n";
  const Result bad = RunCli("campaign run " + out + "/bad.yaml --out " + out + "/bad");
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("bad.yaml:6"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(out + "/bad"));
}

// The SLURM engine for real: a one-node cluster on this machine
// (tests/slurm_cluster.sh: munged, slurmctld and slurmd on a generated
// slurm.conf, this host as controller and node), a two-trial campaign
// submitted with sbatch as a job array, its records merged: the same as the
// local engine's (times aside)
// The report of a finished campaign opened in headless Chromium: every
// figure it shows loads (the page counts them on its body once loaded), and
// one removed is counted missing and named.  Two cells of one trial over a
// grasp-error axis, uncalibrated (the quick trial) with the scanner where it
// is meant to be, and the committed calibration study: all three figures.
TEST(Cli, ACampaignReportShowsEveryFigureInHeadlessChromium) {
  for (const char* b : {"chromium", "/usr/bin/python3"})
    if (RunShell(std::string("command -v ") + b + " >/dev/null").status != 0)
      GTEST_SKIP() << b << " is not installed (Debian's chromium and python3-matplotlib; scripts/setup.sh installs them)";
  const std::string out = FreshFolder("cli_test_report");
  const std::string file = out + "/tiny.yaml";
  std::ofstream(file) << "name: tiny_report\nbase: " << kDefault
                      << "\nseed: 9\ntrials_per_cell: 1\n"
                         "set:\n  oct.samples: [400, 1327, 360]\n  calibration.enabled: false\n"
                         "  oct.placement_error.position_m: 0\n  oct.placement_error.angle_rad: 0\n"
                         "axes:\n  grasp.error.arc_position_m: [0, 1.0e-3]\n";
  const std::string dir = out + "/run";
  const std::string study = std::string(OCTSUTURE_SOURCE_DIR) + "/results/studies/calibration_25trials_15views";
  const Result report = RunCli("campaign run " + file + " --out " + dir + " --jobs 2 --report --calibration " + study);
  ASSERT_EQ(report.status, 0) << report.output;
  EXPECT_NE(report.output.find("wrote " + dir + "/report.html (3 figures"), std::string::npos) << report.output;
  for (const char* f : {"rmse_vs_grasp_error", "found_vs_planned_xz", "calibration_views"})
    for (const char* ext : {".png", ".svg"})
      EXPECT_TRUE(std::filesystem::exists(dir + "/figures/" + f + ext)) << f << ext;
  auto body = [&] {
    const Result dom = RunShell("chromium --headless --no-sandbox --disable-gpu --virtual-time-budget=5000 --dump-dom file://" +
                                dir + "/report.html 2>/dev/null");
    EXPECT_EQ(dom.status, 0);
    return dom.output;
  };
  const std::string all = body();
  EXPECT_NE(all.find("data-figures=\"3\" data-figures-loaded=\"3\""), std::string::npos) << all.substr(0, 2000);
  std::filesystem::remove(dir + "/figures/found_vs_planned_xz.png");
  const std::string one_gone = body();
  EXPECT_NE(one_gone.find("data-figures=\"3\" data-figures-loaded=\"2\""), std::string::npos) << one_gone.substr(0, 2000);
  EXPECT_NE(one_gone.find("Figures that did not load: figures/found_vs_planned_xz.png"), std::string::npos);
  // a folder that is not a study is refused, naming it
  const Result bad = RunCli("campaign report " + dir + " --calibration " + out);
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("--calibration names no calibration study"), std::string::npos) << bad.output;
}

// A named axis of none / all / only_X / without_X: the error budget's
// RMSE per variant is the trials' true 3-D RMSE over the four points (from
// trials.csv), and a source's contribution alone √(only² − none²).  Two
// sources (the grasp, the repeatability), one uncalibrated quick trial each.
TEST(Cli, AnErrorBudgetIsEachSourcesContributionInQuadrature) {
  const std::string out = FreshFolder("cli_test_budget");
  const std::string file = out + "/budget.yaml";
  std::ofstream(file) << "name: tiny_budget\nbase: " << kDefault
                      << "\nseed: 11\ntrials_per_cell: 1\n"
                         "set:\n  oct.samples: [400, 1327, 360]\n  calibration.enabled: false\n"
                         "  oct.placement_error.position_m: 0\n  oct.placement_error.angle_rad: 0\n"
                         "  grasp.error.tilt_rad: 0\n  grasp.error.arc_position_m: 0.5e-3\n"
                         "axes:\n  sources:\n"
                         "    none: {errors.grasp: false, errors.repeatability: false}\n"
                         "    all: {errors.grasp: true, errors.repeatability: true}\n"
                         "    only_grasp: {errors.grasp: true, errors.repeatability: false}\n"
                         "    without_grasp: {errors.grasp: false, errors.repeatability: true}\n";
  const std::string dir = out + "/run";
  const Result run = RunCli("campaign run " + file + " --out " + dir + " --jobs 2");
  ASSERT_EQ(run.status, 0) << run.output;
  ASSERT_EQ(RunCli("campaign merge " + dir).status, 0);
  const Result tables = RunCli("campaign tables " + dir);
  ASSERT_EQ(tables.status, 0) << tables.output;
  EXPECT_NE(tables.output.find("error_budget.{md,csv}"), std::string::npos) << tables.output;
  // per cell, the true 3-D RMSE over the four points, from trials.csv
  std::istringstream csv(ReadFile(dir + "/trials.csv"));
  std::string line;
  std::getline(csv, line);
  const std::vector<std::string> head = CsvFields(line);
  std::map<int, double> rmse_mm;
  while (std::getline(csv, line)) {
    const std::vector<std::string> f = CsvFields(line);
    double sum = 0.0;
    for (const char* p : {"right_bite", "right_exit", "left_bite", "left_exit"}) {
      const auto k = std::find(head.begin(), head.end(), std::string(p) + "_truth_3d_m") - head.begin();
      ASSERT_LT(static_cast<size_t>(k), f.size());
      const double e = std::stod(f[static_cast<size_t>(k)]);
      sum += e * e;
    }
    rmse_mm[std::stoi(f[0])] = std::sqrt(sum / 4.0) * 1e3;
  }
  ASSERT_EQ(rmse_mm.size(), 4u) << "every trial complete";
  // the budget's CSV: one line per variant, in the cells' order
  std::istringstream bcsv(ReadFile(dir + "/tables/error_budget.csv"));
  std::getline(bcsv, line);
  std::map<std::string, double> budget_mm;
  while (std::getline(bcsv, line)) {
    const std::vector<std::string> f = CsvFields(line);
    ASSERT_GE(f.size(), 7u) << line;
    budget_mm[f[1] + ":" + f[2]] = std::stod(f[6]);
  }
  constexpr double kPrintedTol_mm = 0.0005;  // three decimals
  EXPECT_NEAR(budget_mm["none:"], rmse_mm[0], kPrintedTol_mm);
  EXPECT_NEAR(budget_mm["all:"], rmse_mm[1], kPrintedTol_mm);
  EXPECT_NEAR(budget_mm["only:grasp"], rmse_mm[2], kPrintedTol_mm);
  EXPECT_NEAR(budget_mm["without:grasp"], rmse_mm[3], kPrintedTol_mm);
  // the grasp's contribution alone, in the Markdown's row
  const std::string md = ReadFile(dir + "/tables/error_budget.md");
  const auto row = md.find("| grasp | ");
  ASSERT_NE(row, std::string::npos) << md;
  const std::vector<std::string> cols = [&] {
    std::vector<std::string> c;
    std::stringstream ss(md.substr(row + 1, md.find('\n', row) - row - 1));
    for (std::string x; std::getline(ss, x, '|');) c.push_back(x);
    return c;
  }();
  ASSERT_GE(cols.size(), 4u) << md;
  const double d = rmse_mm[2] * rmse_mm[2] - rmse_mm[0] * rmse_mm[0];
  EXPECT_NEAR(std::stod(cols[3]), std::copysign(std::sqrt(std::abs(d)), d), 2e-3) << md;
  // a trial without its record: the tables refuse, naming it; --partial
  // leaves it out, into tables_partial/, and says so
  std::filesystem::remove(dir + "/trials/c003_t0000.json");
  const Result refused = RunCli("campaign tables " + dir);
  EXPECT_EQ(refused.status, 1) << refused.output;
  EXPECT_NE(refused.output.find("1 trials have no finished record (first c003_t0000)"), std::string::npos) << refused.output;
  const Result partial = RunCli("campaign tables " + dir + " --partial");
  ASSERT_EQ(partial.status, 0) << partial.output;
  EXPECT_NE(partial.output.find("(partial: 1 trials unfinished)"), std::string::npos) << partial.output;
  const std::string pmd = ReadFile(dir + "/tables_partial/error_budget.md");
  EXPECT_EQ(pmd.rfind("**Partial**: 3 of 4 trials finished", 0), 0u) << pmd.substr(0, 200);
  EXPECT_NE(pmd.find("| grasp | "), std::string::npos);
  EXPECT_NE(ReadFile(dir + "/tables_partial/tables.md").find("**Partial**: 3 of 4 trials finished"), std::string::npos);
  EXPECT_EQ(ReadFile(dir + "/tables/error_budget.md"), md);  // the finished tables untouched
}

TEST(Cli, ACampaignRunsAsASlurmJobArrayOnAOneNodeCluster) {
  if (geteuid() != 0) GTEST_SKIP() << "not root: the one-node SLURM cluster needs munged and slurmd run as root";
  for (const char* b : {"sbatch", "slurmctld", "slurmd", "munged"})
    if (RunShell(std::string("command -v ") + b + " >/dev/null").status != 0)
      GTEST_SKIP() << b << " is not installed (Debian's slurm-wlm and munge; scripts/setup.sh installs them)";
  const std::string out = FreshFolder("cli_test_slurm");
  const std::string cluster = out + "/cluster", script = std::string(OCTSUTURE_SOURCE_DIR) + "/tests/slurm_cluster.sh";
  const Result up = RunShell(script + " start " + cluster + " 2>&1");
  ASSERT_EQ(up.status, 0) << up.output;
  const std::string env = "SLURM_CONF=" + cluster + "/slurm.conf ";
  struct Stop {
    std::string cmd;
    ~Stop() { RunShell(cmd); }
  } stop{script + " stop " + cluster + " 2>&1"};
  const std::string file = out + "/tiny.yaml";
  std::ofstream(file) << "name: tiny\nbase: " << kDefault
                      << "\nseed: 11\ntrials_per_cell: 2\n"
                         "set:\n  oct.samples: [400, 1327, 360]\n  calibration.views: 6\n"
                         "resources:\n  cpus: 1\n  memory_gb: 2\n  time_min: 10\n";
  const Result submitted = RunShell(env + OCTSUTURE_CLI + " campaign run " + file + " --out " + out + "/slurm --engine slurm 2>&1");
  ASSERT_EQ(submitted.status, 0) << submitted.output;
  EXPECT_NE(submitted.output.find("submitted SLURM job"), std::string::npos) << submitted.output;
  EXPECT_TRUE(std::filesystem::exists(out + "/slurm/slurm/campaign.sbatch"));
  // the local engine meanwhile, for the records to compare with
  const Result local = RunCli("campaign run " + file + " --out " + out + "/local --jobs 1");
  ASSERT_EQ(local.status, 0) << local.output;
  std::string status;
  for (int i = 0; i < 240; ++i) {  // (up to 2 minutes more)
    status = RunShell(env + OCTSUTURE_CLI + " campaign status " + out + "/slurm 2>&1").output;
    if (status.find("2 of 2 trials done") != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  ASSERT_NE(status.find("2 of 2 trials done"), std::string::npos) << status << ReadFile(cluster + "/log/slurmctld.log");
  ASSERT_EQ(RunCli("campaign merge " + out + "/slurm").status, 0);
  ASSERT_EQ(RunCli("campaign merge " + out + "/local").status, 0);
  const std::string a = WithoutTimes(ReadFile(out + "/slurm/trials.csv"), true);
  EXPECT_GT(a.size(), 200u);
  EXPECT_EQ(a, WithoutTimes(ReadFile(out + "/local/trials.csv"), true)) << "the SLURM engine's records differ from the local one's";
}

// fake-egm in its own process drives the EGM link over the loopback; egm-log
// reads the link's log back
TEST(Cli, FakeEgmInItsOwnProcessDrivesTheLinkAndEgmLogReadsItsLog) {
  using namespace octsuture;
  const std::string dir = FreshFolder("cli_fake_egm");
  const Scenario s = LoadScenario(kDefault);
  const Workcell w = Workcell::FromScenario(s, kDefault);
  hil::EgmLinkOptions l;
  l.local = hil::UdpEndpoint{0x7F000001u, 0};
  l.log_path = dir + "/egm.log";
  l.safety.watchdog_s = 0.2;  // this host stalls for tens of ms under load (egm_link_test)
  auto arm = std::make_unique<hil::EgmArm>(w.robot, l);
  std::thread fake([&] {
    RunCli("fake-egm --link-port " + std::to_string(arm->port()) + " --duration 3 --loss 0.02 > " + dir + "/fake.txt");
  });
  const JointVector q0 = arm->JointPositions();
  EXPECT_LT((q0 - s.robot.q_home_rad).cwiseAbs().maxCoeff(), 1e-9);  // the fake starts at the scenario's home
  JointTrajectory t;
  t.t_s = {0.0, 0.5};
  t.q_rad = {q0, q0};
  t.q_rad[1][5] += 0.1;
  arm->Execute(t);
  EXPECT_NEAR(arm->JointPositions()[5], q0[5] + 0.1, 1e-3);  // at rest there (the fake's servo converges)
  arm.reset();  // the log closed
  fake.join();
  std::ifstream out(dir + "/fake.txt");
  const std::string said((std::istreambuf_iterator<char>(out)), std::istreambuf_iterator<char>());
  EXPECT_NE(said.find("sending EgmRobot every 4 ms"), std::string::npos) << said;
  const Result r = RunCli("egm-log " + dir + "/egm.log --csv " + dir + "/egm.csv");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("done: 1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the motion's end reached"), std::string::npos) << r.output;
  std::ifstream csv(dir + "/egm.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("t_s,event,seqno,tm_ms,count", 0), 0u) << header;
  const Result bad = RunCli("egm-log " + kDefault);
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.output.find("not an EGM log"), std::string::npos) << bad.output;
}

TEST(Cli, IkWritesItsResultsAndTheResolvedScenario) {
  const std::string out = std::string(OCTSUTURE_BINARY_DIR) + "/cli_test_ik";
  std::filesystem::remove_all(out);
  const Result r = RunCli("ik " + kDefault + " --out " + out + " --seed 3 --random 50");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("50 converged"), std::string::npos) << r.output;
  EXPECT_TRUE(std::filesystem::exists(out + "/ik_random.csv"));
  EXPECT_TRUE(std::filesystem::exists(out + "/ik_random.json"));
  EXPECT_TRUE(std::filesystem::exists(out + "/scenario.resolved.yaml"));
  // the resolved scenario is itself a valid scenario with the overridden seed
  const Result again = RunCli("check-scenario " + out + "/scenario.resolved.yaml");
  EXPECT_EQ(again.status, 0) << again.output;
  EXPECT_NE(again.output.find("seed 3"), std::string::npos) << again.output;
}

}  // namespace

TEST(Cli, NeedleModelWritesALabelledPly) {
  const std::string out = std::string(OCTSUTURE_BINARY_DIR) + "/cli_test_needle";
  std::filesystem::remove_all(out);
  const Result r = RunCli("needle-model " + kDefault + " --out " + out);
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream ply(out + "/needle_model.ply");
  std::string line, vertices;
  int tip = -1;
  while (std::getline(ply, line) && line != "end_header") {
    if (line.rfind("element vertex ", 0) == 0) vertices = line.substr(15);
    if (line == "property uchar tip") tip = 1;
  }
  EXPECT_EQ(tip, 1);
  long n = 0, tips = 0;
  double x, y, z, nx, ny, nz;
  int t;
  while (ply >> x >> y >> z >> nx >> ny >> nz >> t) ++n, tips += t;
  EXPECT_EQ(std::to_string(n), vertices);
  EXPECT_GT(tips, 0);
  EXPECT_LT(tips, n);
}
