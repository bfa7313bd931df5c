// octsuture campaign: Monte Carlo campaigns over a grid of scenarios.
//
//   campaign run CAMPAIGN.yaml [--out DIR] [--jobs N]   one process per trial, N at a time; a rerun resumes
//   campaign run CAMPAIGN.yaml --engine slurm [--shards K]  an sbatch job array instead
//   campaign status DIR                                 what is done, per cell
//   campaign merge DIR                                  every trial's record into DIR/trials.{csv,json}, summary.json
//   campaign tables DIR                                 the paper's Tables I and II, per material and per cell
//   campaign report DIR [--calibration STUDY]           merge, the tables, the figures and DIR/report.html
//
// The output folder holds a copy of the campaign file and of its base
// scenario (the trials run from these), trials/cCCC_tIIII.{json,csv} (each
// trial's record, written atomically when the trial ends) and
// logs/cCCC_tIIII.log (what the trial's process printed).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <algorithm>
#include <map>
#include <sstream>
#include <thread>

#include "common.h"
#include "octsuture/campaign.h"
#include "octsuture/output_file.h"
#include "octsuture/oct/oct.h"
#include "octsuture/progress.h"
#include "campaign_folder.h"
#include "campaign_tables.h"
#include "trial_records.h"

extern char** environ;

namespace octsuture::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A trial's CSV row, then its record (a record names a finished trial):
// its place in the campaign, its outcome, and the trial's own record where
// it produced one
void WriteTrial(const std::string& dir, const Campaign& c, int cell, int index, const sim::TrialRecord& r,
                bool crashed, const json* record) {
  const int trial = c.TrialNumber(cell, index);
  json j = {{"cell", cell}, {"index", index}, {"cell_label", c.CellLabel(cell)}, {"seed", r.s.seed},
            {"outcome", sim::TrialOutcomeName(r.outcome)}, {"stage", r.estimates.stage},
            {"message", record ? r.message : r.estimates.message}, {"crashed", crashed}};
  if (record) {
    j["record"] = *record;
    j["record"]["trial"] = trial;
  }
  WriteFileAtomically(RowPath(dir, cell, index),
                      std::to_string(cell) + "," + std::to_string(index) + "," + TrialCsvRow(trial, r) + "\n");
  WriteFileAtomically(RecordPath(dir, cell, index), j.dump(1) + "\n");
}

// the record and CSV row of a trial that produced no TrialRecord (its
// scenario did not load, its process died)
void WriteFailure(const std::string& dir, const Campaign& c, int cell, int index, const std::string& stage,
                  const std::string& message, bool crashed) {
  sim::TrialRecord r;
  try {
    r.s = c.TrialScenario(cell, index);
  } catch (const std::exception&) {
    r.s = LoadScenario(c.base);
    r.s.seed = c.TrialSeed(cell, index);
  }
  r.outcome = sim::TrialOutcome::kFailed;
  r.message = stage + ": " + message;
  r.estimates.stage = stage;
  r.estimates.message = message;
  WriteTrial(dir, c, cell, index, r, crashed, nullptr);
}

// ---- campaign trial (one trial, in its own process)

struct TrialArgs {
  std::string dir;
  int cell = 0, index = 0;
};

void RunOneTrial(const TrialArgs& a) {
  const Campaign c = FolderCampaign(a.dir);
  if (a.cell < 0 || a.cell >= c.cells() || a.index < 0 || a.index >= c.TrialsIn(a.cell))
    throw std::runtime_error(a.dir + ": the campaign has no trial " + std::to_string(a.index) + " in cell " +
                             std::to_string(a.cell) + " (" + std::to_string(c.cells()) + " cells" +
                             (a.cell >= 0 && a.cell < c.cells() ? ", that one of " + std::to_string(c.TrialsIn(a.cell)) + " trials" : std::string()) + ")");
  Scenario s;
  try {
    s = c.TrialScenario(a.cell, a.index);
  } catch (const std::exception& e) {
    WriteFailure(a.dir, c, a.cell, a.index, "setup", e.what(), false);
    return;
  }
  std::cerr << TrialName(a.cell, a.index) << " (" << c.CellLabel(a.cell) << "; seed " << s.seed << ", "
            << s.tissue.material << ", " << s.wound.shape << " wound " << s.wound.width_m * 1e3 << " x "
            << s.wound.depth_m * 1e3 << " mm)\n";
  sim::TrialOptions opt;
  opt.on_stage = [](const std::string& st) { std::cerr << "  " << st << "...\n"; };
  sim::TrialRecord r;
  try {
    r = sim::RunTrial(s, a.dir + "/base.yaml", opt);
  } catch (const std::exception& e) {
    // (a trial that throws fails the same way again: a record, not a crash to rerun)
    std::cerr << "  failed: " << e.what() << "\n";
    WriteFailure(a.dir, c, a.cell, a.index, "trial", e.what(), false);
    return;
  }
  const json record = TrialJson(r);
  WriteTrial(a.dir, c, a.cell, a.index, r, false, &record);
  std::cerr << "  " << (r.complete() ? std::string("complete") : std::string(sim::TrialOutcomeName(r.outcome)) + ": " + r.message)
            << " (" << r.wall_s << " s)\n";
}

// ---- campaign run (the local engine)

struct RunArgs {
  std::string campaign;
  std::string out;
  int jobs = 1;
  std::string engine = "local";
  int shards = 0;  // SLURM array tasks (0: one per trial)
  int threads = 0;  // per trial (0: the cores shared out among the jobs)
  bool report = false;      // then merge and `campaign report`
  std::string calibration;  // the report's calibration study ("": none)
};

// the output folder, made with the campaign's copies or checked to hold this campaign
std::string PrepareCampaignFolder(const Campaign& c, const std::string& out) {
  const std::string dir = out.empty() ? ProjectPath("results/campaigns/" + c.name) : out;
  const std::string campaign_bytes = ReadBytes(c.file), base_bytes = ReadBytes(c.base);
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) throw std::runtime_error(dir + ": --out names a file, not a folder");
  if (fs::exists(dir + "/campaign.yaml")) {
    if (ReadBytes(dir + "/campaign.yaml") != campaign_bytes)
      throw std::runtime_error(dir + " holds another campaign (its campaign.yaml differs from " + c.file +
                               "); resume it with the same file, or choose another --out");
    if (!fs::exists(dir + "/base.yaml") || ReadBytes(dir + "/base.yaml") != base_bytes)
      throw std::runtime_error(dir + ": its base.yaml differs from the campaign's base scenario " + c.base +
                               " (changed since the campaign began); choose another --out");
  } else if (fs::is_directory(dir, ec) && !fs::is_empty(dir, ec)) {
    throw std::runtime_error(dir + ": not a campaign folder and not empty; choose another --out");
  }
  fs::create_directories(dir + "/trials", ec);
  if (ec) throw std::runtime_error(dir + ": cannot make the output folder (--out): " + ec.message());
  fs::create_directories(dir + "/logs", ec);
  if (ec) throw std::runtime_error(dir + "/logs: " + ec.message());
  if (!fs::exists(dir + "/campaign.yaml")) {
    WriteFileAtomically(dir + "/base.yaml", base_bytes);
    WriteFileAtomically(dir + "/campaign.yaml", campaign_bytes);  // (last: it marks the folder a campaign's)
  }
  return dir;
}

std::string SignalName(int sig) {
  const char* d = strsignal(sig);
  return std::to_string(sig) + (d ? std::string(" (") + d + ")" : std::string());
}

// the last lines of a file, for a failure's message
std::string Tail(const std::string& path, int lines) {
  std::ifstream f(path);
  std::vector<std::string> all;
  for (std::string l; std::getline(f, l);) all.push_back(l);
  std::string out;
  for (size_t i = all.size() > static_cast<size_t>(lines) ? all.size() - lines : 0; i < all.size(); ++i)
    out += (out.empty() ? "" : " | ") + all[i].substr(0, 200);
  return out;
}

struct Child {
  int cell, index;
  std::chrono::steady_clock::time_point start;
};

// the trials of the campaign without a finished record, in order
std::vector<std::pair<int, int>> TrialsToRun(const std::string& dir, const Campaign& c, int* done) {
  std::vector<std::pair<int, int>> todo;
  *done = 0;
  for (int cell = 0; cell < c.cells(); ++cell)
    for (int i = 0; i < c.TrialsIn(cell); ++i) {
      if (StateOf(dir, cell, i) == TrialState::kDone) ++*done;
      else todo.emplace_back(cell, i);
    }
  return todo;
}

std::string Self() { return fs::read_symlink("/proc/self/exe").string(); }

// Runs the trials, each as its own process, `jobs` at a time, each on
// `threads` threads; a line per finished trial
void RunTrials(const std::string& dir, const Campaign& c, const std::vector<std::pair<int, int>>& todo, int jobs,
               int threads, int done_before) {
  const std::string self = Self();
  // each trial's process: the same binary, one BLAS thread (the results do
  // not depend on the number of processes), its output into its log
  std::vector<std::string> env_strings;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "OPENBLAS_NUM_THREADS=", 21) != 0) env_strings.emplace_back(*e);
  env_strings.emplace_back("OPENBLAS_NUM_THREADS=1");
  std::vector<char*> envp;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::map<pid_t, Child> running;
  std::map<std::string, int> outcomes;
  size_t next = 0;
  int finished = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto start_one = [&](int cell, int index) {
    const std::string log = LogPath(dir, cell, index);
    std::vector<std::string> args = {self, "campaign", "trial", dir, "--cell", std::to_string(cell),
                                     "--index", std::to_string(index), "--threads", std::to_string(threads)};
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, self.c_str(), &fa, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) throw std::runtime_error("campaign: cannot start a trial's process (" + self + "): " + std::strerror(rc));
    running[pid] = {cell, index, std::chrono::steady_clock::now()};
  };
  while (next < todo.size() || !running.empty()) {
    while (next < todo.size() && static_cast<int>(running.size()) < jobs) {
      start_one(todo[next].first, todo[next].second);
      ++next;
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("campaign: waiting for the trials' processes: ") + std::strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const Child ch = it->second;
    running.erase(it);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - ch.start).count();
    json rec;
    TrialState st = StateOf(dir, ch.cell, ch.index, &rec);
    if (st != TrialState::kDone) {
      const std::string how = WIFSIGNALED(status) ? "killed by signal " + SignalName(WTERMSIG(status))
                                                  : "exited with status " + std::to_string(WEXITSTATUS(status));
      WriteFailure(dir, c, ch.cell, ch.index, "process",
                   how + " without a record; its log (" + LogPath(dir, ch.cell, ch.index) + ") ends: " +
                       Tail(LogPath(dir, ch.cell, ch.index), 3),
                   true);
      StateOf(dir, ch.cell, ch.index, &rec);
    }
    const std::string outcome = rec.value("outcome", std::string("failed"));
    ++outcomes[outcome];
    ++finished;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double eta = elapsed / finished * static_cast<double>(todo.size() - finished);
    std::ostringstream line;
    line << "[" << done_before + finished << "/" << c.trials() << "] " << TrialName(ch.cell, ch.index) << " "
         << outcome;
    if (outcome != "complete") line << " (" << rec.value("stage", std::string()) << ")";
    line << " in " << Progress::FormatSeconds(secs) << ";";
    for (const auto& [k, n] : outcomes) line << " " << n << " " << k << ",";
    line << " " << running.size() << " running";
    if (finished < static_cast<int>(todo.size())) line << ", ETA " << Progress::FormatSeconds(eta);
    std::cerr << line.str() << "\n";
  }
  std::cout << "campaign " << c.name << ": " << finished << " trials run";
  for (const auto& [k, n] : outcomes) std::cout << ", " << n << " " << k;
  std::cout << "; records in " << dir << "/trials (`octsuture campaign merge " << dir << "` gathers them)\n";
}


// ---- the SLURM engine

// a word for a shell, single-quoted
std::string ShellQuoted(const std::string& w) {
  std::string q = "'";
  for (char ch : w) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

// a command's standard output and exit status
std::pair<int, std::string> Capture(const std::string& cmd) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return {-1, "cannot run: " + cmd};
  std::string out;
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

// Writes DIR/slurm/campaign.sbatch, a job array of `shards` tasks (each the
// trials whose number modulo shards is its index, run by `campaign shard`),
// and submits it with sbatch. The nodes must share DIR and see this binary.
void SubmitToSlurm(const std::string& dir_in, const Campaign& c, const std::vector<std::pair<int, int>>& todo,
                   int done_before, int shards_wanted) {
  const std::string dir = fs::absolute(dir_in).lexically_normal().string();
  if (todo.empty()) {
    std::cout << "campaign " << c.name << ": every trial has its record in " << dir << "/trials; nothing to submit\n";
    return;
  }
  const int n = static_cast<int>(todo.size());
  // shards over all the campaign's trials (a shard skips those done), as
  // many as asked, at most one per trial left
  const int shards = std::max(1, std::min(shards_wanted > 0 ? shards_wanted : n, n));
  const int per_shard = (c.trials() + shards - 1) / shards;
  const long long minutes = static_cast<long long>(c.resources.time_min) * per_shard;
  fs::create_directories(dir + "/slurm");
  std::ostringstream job;
  job << "#!/bin/bash\n"
      << "# octsuture campaign " << c.name << ": " << n << " trials to run (" << done_before << " done before) in "
      << shards << " array tasks\n"
      << "#SBATCH --job-name=octsuture-" << c.name << "\n"
      << "#SBATCH --array=0-" << shards - 1 << "\n"
      << "#SBATCH --ntasks=1\n"
      << "#SBATCH --cpus-per-task=" << c.resources.cpus << "\n"
      << "#SBATCH --mem=" << static_cast<long long>(std::ceil(c.resources.memory_gb * 1024.0)) << "M\n"
      << "#SBATCH --time=" << minutes << "\n"
      << "#SBATCH --output=" << dir << "/logs/slurm_%A_%a.log\n"
      << "exec " << ShellQuoted(Self()) << " campaign shard " << ShellQuoted(dir)
      << " --shard \"$SLURM_ARRAY_TASK_ID\" --shards " << shards << " --threads " << c.resources.cpus << "\n";
  const std::string script = dir + "/slurm/campaign.sbatch";
  WriteFileAtomically(script, job.str());
  const auto [status, out] = Capture("sbatch --parsable " + ShellQuoted(script));
  if (status != 0)
    throw std::runtime_error("campaign: sbatch " + script + " failed (status " + std::to_string(status) + "): " +
                             out.substr(0, 400) + (status == 127 ? " (is SLURM installed here?)" : ""));
  std::string id = out.substr(0, out.find_first_of(";\n"));
  {
    std::ofstream jobs(dir + "/slurm/jobs", std::ios::app);
    jobs << id << "\n";
  }
  std::cout << "campaign " << c.name << ": submitted SLURM job " << id << " (" << shards << " array tasks, " << n
            << " trials, " << c.resources.cpus << " CPUs and " << c.resources.memory_gb << " GB each); "
            << "`octsuture campaign status " << dir << "` follows it, `campaign merge " << dir << "` gathers it\n";
}

// An exclusive lock on DIR/.engine.lock for as long as it lives: one engine
// at a time runs or submits a folder's trials (two would run the same ones).
// The lock goes with the process, however it ends.
class EngineLock {
 public:
  explicit EngineLock(const std::string& dir) : path_(dir + "/.engine.lock") {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error(path_ + ": cannot open the engine's lock: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw std::runtime_error(dir + ": another `octsuture campaign run` is running into this folder (" + path_ +
                               " is held); wait for it or stop it first");
    }
  }
  ~EngineLock() { ::close(fd_); }
  EngineLock(const EngineLock&) = delete;
  EngineLock& operator=(const EngineLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

void Merge(const std::string& dir);

// `campaign report`: the study checked first, then merge, the tables, the
// figures and report.html
void MergeAndReport(const ReportArgs& a) {
  CalibrationStudyCsv(a.calibration);
  Merge(a.dir);
  WriteReport(a);
}

void RunCampaign(const RunArgs& a) {
  const bool report = a.report || !a.calibration.empty();
  if (report && a.engine == "slurm")
    throw std::runtime_error("campaign run --report: the SLURM engine submits the trials and returns; run `octsuture "
                             "campaign report DIR` once `campaign status DIR` shows every trial done");
  CalibrationStudyCsv(a.calibration);  // (a bad study refused before any trial runs)
  const Campaign given = LoadCampaign(a.campaign);
  const std::string dir = PrepareCampaignFolder(given, a.out);
  const EngineLock lock(dir);
  const Campaign c = FolderCampaign(dir);
  int done_before = 0;
  const std::vector<std::pair<int, int>> todo = TrialsToRun(dir, c, &done_before);
  if (a.engine == "slurm") {
    SubmitToSlurm(dir, c, todo, done_before, a.shards);
    return;
  }
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = std::max(1, std::min(a.jobs, static_cast<int>(todo.size())));
  const int threads = a.threads > 0 ? a.threads : std::max(1, cores / jobs);
  std::cerr << "campaign " << c.name << ": " << c.cells() << " cells, " << c.trials() << " trials"
            << "; " << done_before << " done before, " << todo.size() << " to run, " << jobs << " at a time ("
            << threads << " thread" << (threads > 1 ? "s" : "") << " each); folder " << dir << "\n";
  if (todo.empty())
    std::cout << "campaign " << c.name << ": every trial has its record in " << dir << "/trials\n";
  else
    RunTrials(dir, c, todo, jobs, threads, done_before);
  if (report) MergeAndReport({dir, a.calibration});
}

// ---- campaign shard (one SLURM array task)

struct ShardArgs {
  std::string dir;
  int shard = 0, shards = 1, threads = 0;
};

void RunShard(const ShardArgs& a) {
  if (a.shards < 1 || a.shard < 0 || a.shard >= a.shards)
    throw std::runtime_error("campaign shard: --shard " + std::to_string(a.shard) + " is not in [0, --shards " +
                             std::to_string(a.shards) + ")");
  const Campaign c = FolderCampaign(a.dir);
  int done = 0;
  std::vector<std::pair<int, int>> mine;
  for (const auto& [cell, i] : TrialsToRun(a.dir, c, &done))
    if (c.TrialNumber(cell, i) % a.shards == a.shard) mine.emplace_back(cell, i);
  const int threads = a.threads > 0 ? a.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::cerr << "campaign " << c.name << ", shard " << a.shard << " of " << a.shards << ": " << mine.size()
            << " trials to run on " << threads << " threads\n";
  if (!mine.empty()) RunTrials(a.dir, c, mine, 1, threads, done);
}

// ---- campaign status

void Status(const std::string& dir) {
  const Campaign c = FolderCampaign(dir);
  int total_done = 0, total_crashed = 0;
  std::cout << "campaign " << c.name << " (" << dir << "): " << c.cells() << " cells, " << c.trials() << " trials\n";
  for (int cell = 0; cell < c.cells(); ++cell) {
    std::map<std::string, int> outcomes;
    int missing = 0, crashed = 0;
    for (int i = 0; i < c.TrialsIn(cell); ++i) {
      json rec;
      switch (StateOf(dir, cell, i, &rec)) {
        case TrialState::kMissing: ++missing; break;
        case TrialState::kCrashed: ++crashed; break;
        case TrialState::kDone: ++outcomes[rec.value("outcome", std::string("failed"))]; break;
      }
    }
    int done = 0;
    for (const auto& [k, n] : outcomes) done += n;
    total_done += done, total_crashed += crashed;
    std::cout << "  cell " << cell << " (" << c.CellLabel(cell) << "): " << done << " of " << c.TrialsIn(cell) << " done";
    for (const auto& [k, n] : outcomes) std::cout << ", " << n << " " << k;
    if (crashed) std::cout << ", " << crashed << " crashed (run again on resume)";
    if (missing) std::cout << ", " << missing << " not run";
    std::cout << "\n";
  }
  std::cout << total_done << " of " << c.trials() << " trials done";
  if (total_crashed) std::cout << ", " << total_crashed << " crashed";
  std::cout << "\n";
  if (std::ifstream jobs(dir + "/slurm/jobs"); jobs) {
    std::string ids, id;
    while (std::getline(jobs, id))
      if (!id.empty()) ids += (ids.empty() ? "" : ",") + id;
    if (!ids.empty()) {
      const auto [st, out] = Capture("squeue -h -j " + ShellQuoted(ids) + " -o '%i %T %R'");
      std::cout << "SLURM jobs " << ids << ": "
                << (st == 0 ? (out.empty() ? std::string("none queued or running\n") : "\n" + out)
                            : "squeue failed: " + out.substr(0, 200) + "\n");
    }
  }
}

// ---- campaign merge

void Merge(const std::string& dir) {
  const Campaign c = FolderCampaign(dir);
  std::vector<std::string> missing;
  json trials = json::array();
  std::string csv = "cell,index," + TrialCsvHeader() + "\n";
  json cells = json::array();
  for (int cell = 0; cell < c.cells(); ++cell) {
    std::map<std::string, int> outcomes;
    for (int i = 0; i < c.TrialsIn(cell); ++i) {
      json rec;
      if (StateOf(dir, cell, i, &rec) == TrialState::kMissing) {
        missing.push_back(TrialName(cell, i));
        continue;
      }
      ++outcomes[rec.value("outcome", std::string("failed"))];
      trials.push_back(rec);
      csv += ReadBytes(RowPath(dir, cell, i));
    }
    json values = json::object();
    const std::vector<int> v = c.CellValues(cell);
    for (size_t a = 0; a < c.axes.size(); ++a) values[c.axes[a].key] = c.axes[a].values[v[a]];
    cells.push_back({{"cell", cell}, {"label", c.CellLabel(cell)}, {"values", values}, {"outcomes", outcomes}});
  }
  if (!missing.empty())
    throw std::runtime_error(dir + ": " + std::to_string(missing.size()) + " trials have no record yet (first " +
                             missing.front() + "); run the campaign to its end first");
  WriteFileAtomically(dir + "/trials.csv", csv);
  WriteFileAtomically(dir + "/trials.json", trials.dump(1) + "\n");
  const json summary = {{"campaign", c.name}, {"cells", cells}, {"trials", c.trials()}};
  WriteFileAtomically(dir + "/summary.json", summary.dump(2) + "\n");
  std::cout << "wrote " << dir << "/trials.csv, trials.json, summary.json (" << c.trials() << " trials)\n";
}

const Register reg{{"campaign",
                    "Monte Carlo campaigns: a grid of scenarios, one process per trial, resumable (run, status, merge)",
                    [](CLI::App* sub) {
                      sub->require_subcommand(1);
                      auto r = std::make_shared<RunArgs>();
                      CLI::App* run = sub->add_subcommand("run", "run a campaign's trials, N at a time; a rerun into the same folder resumes");
                      run->add_option("campaign", r->campaign, "campaign YAML file (campaigns/*.yaml)")->required();
                      run->add_option("--out", r->out, "output folder (default: results/campaigns/<name>)");
                      run->add_option("--jobs", r->jobs, "trials run at once, each in its own process (default 1)")
                          ->check(CLI::Range(1, 256));
                      run->add_option("--engine", r->engine,
                                      "local (the trials on this machine) or slurm (an sbatch job array; the "
                                      "cluster's nodes must share the output folder)")
                          ->check(CLI::IsMember({"local", "slurm"}));
                      run->add_option("--shards", r->shards, "SLURM array tasks (default: one per trial)")
                          ->check(CLI::Range(1, 1000000));
                      run->add_flag("--report", r->report,
                                    "then merge and write the tables, the figures and report.html (`campaign report`)");
                      run->add_option("--calibration", r->calibration,
                                      "with --report: a calibration study's folder for the report's tip-error figure")
                          ->check(CLI::ExistingDirectory);
                      run->add_option("--threads", r->threads,
                                      "threads per trial on the local engine (default: the cores shared out among the jobs)")
                          ->check(CLI::Range(1, 256));
                      run->callback([r] { RunCampaign(*r); });

                      auto sh = std::make_shared<ShardArgs>();
                      CLI::App* shard = sub->add_subcommand("shard", "run one SLURM array task's trials (what the job script starts)");
                      shard->group("");
                      shard->add_option("dir", sh->dir, "the campaign's output folder")->required()->check(CLI::ExistingDirectory);
                      shard->add_option("--shard", sh->shard, "this task's index")->required();
                      shard->add_option("--shards", sh->shards, "the number of tasks")->required();
                      shard->add_option("--threads", sh->threads, "threads per trial (default: every core)")->check(CLI::Range(1, 256));
                      shard->callback([sh] { RunShard(*sh); });

                      auto t = std::make_shared<TrialArgs>();
                      CLI::App* trial = sub->add_subcommand("trial", "run one trial of a campaign folder (what `campaign run` starts)");
                      trial->group("");  // (not listed: the engines call it)
                      trial->add_option("dir", t->dir, "the campaign's output folder")->required()->check(CLI::ExistingDirectory);
                      trial->add_option("--cell", t->cell, "the cell")->required()->check(CLI::NonNegativeNumber);
                      trial->add_option("--index", t->index, "the trial's index in its cell")->required()->check(CLI::NonNegativeNumber);
                      trial->add_option_function<int>("--threads", [](int n) { SetOctThreads(n); }, "threads (default: every core)")
                          ->check(CLI::Range(1, 256));
                      trial->callback([t] { RunOneTrial(*t); });

                      auto sd = std::make_shared<std::string>();
                      CLI::App* status = sub->add_subcommand("status", "what a campaign folder holds, per cell");
                      status->add_option("dir", *sd, "the campaign's output folder")->required()->check(CLI::ExistingDirectory);
                      status->callback([sd] { Status(*sd); });

                      auto td = std::make_shared<std::string>();
                      auto partial = std::make_shared<bool>(false);
                      CLI::App* tables = sub->add_subcommand("tables", "the paper's Tables I and II per material and per cell, with bootstrap 95 % intervals (tables/tables.{md,csv,tex})");
                      tables->add_option("dir", *td, "the campaign's output folder")->required()->check(CLI::ExistingDirectory);
                      tables->add_flag("--partial", *partial,
                                       "a campaign still running: the tables over the trials finished so far, into tables_partial/, "
                                       "saying how many are left out");
                      tables->callback([td, partial] { WriteTables(*td, CollectTables(*td, *partial)); });

                      auto rp = std::make_shared<ReportArgs>();
                      CLI::App* report = sub->add_subcommand(
                          "report", "merge, the tables, the figures (PNG and SVG, matplotlib) and report.html showing them all");
                      report->add_option("dir", rp->dir, "the campaign's output folder")->required()->check(CLI::ExistingDirectory);
                      report->add_option("--calibration", rp->calibration,
                                         "a calibration study's folder (`octsuture calibrate --trials N --out DIR`): "
                                         "its tip error against the number of views as a figure too")
                          ->check(CLI::ExistingDirectory);
                      report->callback([rp] { MergeAndReport(*rp); });

                      auto md = std::make_shared<std::string>();
                      CLI::App* merge = sub->add_subcommand("merge", "every trial's record into trials.csv, trials.json and summary.json");
                      merge->add_option("dir", *md, "the campaign's output folder")->required()->check(CLI::ExistingDirectory);
                      merge->callback([md] { Merge(*md); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
