#include "campaign_tables.h"

#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "campaign_folder.h"
#include "common.h"
#include "octsuture/output_file.h"

extern char** environ;

namespace octsuture::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// the paper's Tables I (phantom, N = 12) and II (porcine skin, N = 13): RMSE
// in mm per point (right bite, right exit, left bite, left exit, total) and
// axis (B-scan X, A-scan Y, C-scan Z, 3-D)
struct PaperTable {
  int n;
  double rmse_mm[5][4];
};
const std::map<std::string, PaperTable>& PaperTables() {
  static const std::map<std::string, PaperTable> t = {
      {"phantom", {12, {{0.081, 0.059, 0.142, 0.174}, {0.076, 0.116, 0.084, 0.162}, {0.091, 0.132, 0.076, 0.177},
                        {0.151, 0.077, 0.091, 0.192}, {0.104, 0.100, 0.102, 0.177}}}},
      {"porcine_skin", {13, {{0.070, 0.049, 0.111, 0.140}, {0.104, 0.139, 0.076, 0.190}, {0.074, 0.170, 0.092, 0.207},
                             {0.269, 0.097, 0.107, 0.305}, {0.153, 0.123, 0.098, 0.219}}}}};
  return t;
}
const PaperTable* PaperFor(const TrialGroup& g) {
  if (g.cell >= 0) return nullptr;  // (the paper's conditions are a material's, not a grid cell's)
  const auto it = PaperTables().find(g.material);
  return it == PaperTables().end() ? nullptr : &it->second;
}
const char* const kPointNames[4] = {"right_bite", "right_exit", "left_bite", "left_exit"};
const char* const kRowNames[5] = {"right_bite", "right_exit", "left_bite", "left_exit", "total"};
const char* const kRowTitles[5] = {"Right bite", "Right exit", "Left bite", "Left exit", "Total"};
const char* const kAxisNames[4] = {"x", "y", "z", "3d"};
const char* const kAxisTitles[4] = {"X (B-scan)", "Y (A-scan)", "Z (C-scan)", "3-D"};
const char* const kSourceNames[2] = {"oct", "truth"};
const char* const kSourceTitles[2] = {"OCT-graded", "true"};

// RMSE (mm) of row r (a point, or 4: all four) and axis k (3: 3-D) over trials ids
double Rmse(const std::vector<std::array<Eigen::Vector3d, 4>>& e, const std::vector<int>& ids, int r, int k) {
  double sum = 0.0;
  int n = 0;
  for (int id : ids)
    for (int p = (r < 4 ? r : 0); p < (r < 4 ? r + 1 : 4); ++p) {
      const Eigen::Vector3d& v = e[static_cast<size_t>(id)][p];
      sum += k < 3 ? v[k] * v[k] : v.squaredNorm();
      ++n;
    }
  return n ? std::sqrt(sum / n) * 1e3 : NAN;
}

// every row and axis with its bootstrap 95 % interval (percentile, the trials
// resampled 2,000 times with replacement, a fixed seed: the same bytes every run)
RmseTable TableOf(const std::vector<std::array<Eigen::Vector3d, 4>>& e) {
  RmseTable t;
  const int n = static_cast<int>(e.size());
  if (n == 0) return t;
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  constexpr int kResamples = 2000;
  std::vector<std::array<std::array<double, 4>, 5>> boot(kResamples);
  std::mt19937_64 rng(0x626f6f74ULL);
  std::vector<int> ids(n);
  for (auto& b : boot) {
    for (int& id : ids) id = static_cast<int>(rng() % static_cast<std::uint64_t>(n));
    for (int r = 0; r < 5; ++r)
      for (int k = 0; k < 4; ++k) b[r][k] = Rmse(e, ids, r, k);
  }
  for (int r = 0; r < 5; ++r)
    for (int k = 0; k < 4; ++k) {
      std::vector<double> v(kResamples);
      for (int i = 0; i < kResamples; ++i) v[i] = boot[i][r][k];
      std::sort(v.begin(), v.end());
      t[r][k] = {Rmse(e, all, r, k), v[static_cast<size_t>(0.025 * (kResamples - 1))], v[static_cast<size_t>(0.975 * (kResamples - 1))]};
    }
  return t;
}

std::string Mm(double v) {
  if (!std::isfinite(v)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

// "12 trials: 12 complete;" and the causes, one line each
std::string Outcomes(const TrialGroup& g) {
  std::ostringstream s;
  s << g.trials << " trials:";
  for (const auto& [k, n] : g.outcomes) s << ' ' << n << ' ' << k << ';';
  return s.str();
}

// a group's heading: its title, and how many cells a material's pools
std::string Heading(const TrialGroup& g) {
  return g.title + (g.cell < 0 && g.cells > 1 ? " (its " + std::to_string(g.cells) + " cells pooled)" : "");
}

std::string Html(const std::string& s) {
  std::string o;
  for (char ch : s) {
    switch (ch) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += ch;
    }
  }
  return o;
}

// a program run with its arguments (no shell); its exit status, or -1 when it cannot start
int RunProgram(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, args[0], nullptr, nullptr, args.data(), environ) != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

// Debian's python3 (where python3-matplotlib is), unless OCTSUTURE_PYTHON names another
std::string Python() {
  if (const char* p = std::getenv("OCTSUTURE_PYTHON"); p && *p) return p;
  return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

}  // namespace

int TrialGroup::complete() const {
  const auto it = outcomes.find("complete");
  return it == outcomes.end() ? 0 : it->second;
}

CampaignTables CollectTables(const std::string& dir, bool partial) {
  CampaignTables out{FolderCampaign(dir), {}, {}};
  const Campaign& c = out.campaign;
  std::map<std::string, TrialGroup> by_material;
  std::map<std::string, std::vector<int>> material_cells;
  out.cells.resize(static_cast<size_t>(c.cells()));
  std::vector<std::string> missing;
  for (int cell = 0; cell < c.cells(); ++cell) {
    TrialGroup& gc = out.cells[cell];
    gc.title = "cell " + std::to_string(cell) + ": " + c.CellLabel(cell);
    gc.cell = cell;
    gc.cells = 1;
    const std::vector<int> v = c.CellValues(cell);
    for (size_t a = 0; a < c.axes.size(); ++a) gc.values.emplace_back(c.axes[a].key, c.axes[a].values[v[a]]);
    const bool calibrates = c.TrialScenario(cell, 0).calibration.enabled;  // (off: no residual to count)
    for (int i = 0; i < c.TrialsIn(cell); ++i) {
      json rec;
      if (StateOf(dir, cell, i, &rec) != TrialState::kDone) {
        missing.push_back(TrialName(cell, i));
        continue;
      }
      const std::string outcome = rec.value("outcome", std::string("failed"));
      const json& r = rec.contains("record") ? rec["record"] : json::object();
      const std::string material = r.contains("material") ? r["material"].get<std::string>() : c.TrialScenario(cell, i).tissue.material;
      TrialGroup& gm = by_material[material];
      gm.title = material, gm.material = material;
      if (std::vector<int>& mc = material_cells[material]; mc.empty() || mc.back() != cell) mc.push_back(cell);
      gc.material = material;
      for (TrialGroup* g : {&gm, &gc}) {
        ++g->trials;
        ++g->outcomes[outcome];
        if (outcome != "complete") {
          std::string cause = rec.value("stage", std::string()) + ": " + rec.value("message", std::string());
          ++g->causes[cause.substr(0, 120)];
        }
      }
      if (const json& cal = r["estimates"]["calibration"]; calibrates && cal.value("ok", false))
        for (TrialGroup* g : {&gm, &gc}) {
          g->residual_m.push_back(cal.value("residual_m", NAN));
          g->residual_rad.push_back(cal.value("residual_rad", NAN));
        }
      auto points = [&](const json& m, std::array<Eigen::Vector3d, 4>* e) {
        for (int p = 0; p < 4; ++p) {
          if (!m.contains(kPointNames[p])) return false;
          const json& x = m[kPointNames[p]];
          (*e)[p] = {x[0].get<double>(), x[1].get<double>(), x[2].get<double>()};
        }
        return true;
      };
      std::array<Eigen::Vector3d, 4> e;
      if (r["evaluation"].contains("truth_error_vs_plan_O") && points(r["evaluation"]["truth_error_vs_plan_O"], &e))
        gm.stitched_true.push_back(e), gc.stitched_true.push_back(e);
      if (outcome != "complete") continue;
      if (r["estimates"]["grade"].value("ok", false) && points(r["estimates"]["grade"]["error_vs_plan_O"], &e))
        gm.errors[0].push_back(e), gc.errors[0].push_back(e);
      if (r["evaluation"].contains("truth_error_vs_plan_O") && points(r["evaluation"]["truth_error_vs_plan_O"], &e))
        gm.errors[1].push_back(e), gc.errors[1].push_back(e);
    }
  }
  out.unfinished = static_cast<int>(missing.size());
  if (!missing.empty() && !partial)
    throw std::runtime_error(dir + ": " + std::to_string(missing.size()) + " trials have no finished record (first " +
                             missing.front() + "); run the campaign to its end first");
  for (auto& [m, g] : by_material) {
    g.cells = static_cast<int>(material_cells[m].size());
    out.materials.push_back(std::move(g));
  }
  for (std::vector<TrialGroup>* gs : {&out.materials, &out.cells})
    for (TrialGroup& g : *gs)
      for (int src = 0; src < 2; ++src) g.table[src] = TableOf(g.errors[src]);
  return out;
}

namespace {

// a group's true RMSE of all four points over its stitched trials (mm): 3-D, Z
double StitchedRmse(const TrialGroup* g, int k) {
  if (!g) return NAN;
  std::vector<int> ids(g->stitched_true.size());
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  return Rmse(g->stitched_true, ids, 4, k);
}
double True3d(const TrialGroup* g) { return StitchedRmse(g, 3); }
double TrueZ(const TrialGroup* g) { return StitchedRmse(g, 2); }
// √(a² − b²), signed: negative where b exceeds a
double Quadrature(double a, double b) {
  const double d = a * a - b * b;
  return std::isfinite(d) ? std::copysign(std::sqrt(std::abs(d)), d) : NAN;
}
// (all² − without²) / all², as a percentage
std::string Share(double all, double without) {
  if (!(std::isfinite(all) && std::isfinite(without) && all > 0)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.0f %%", 100.0 * (all * all - without * without) / (all * all));
  return b;
}
// stitched / complete / run
std::string Done(const TrialGroup* g) {
  return g ? std::to_string(g->stitched_true.size()) + "/" + std::to_string(g->complete()) + "/" + std::to_string(g->trials)
           : "–";
}
std::string Um(double m) {
  if (!std::isfinite(m)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", m * 1e6);
  return b;
}
std::string Mrad(double r) {
  if (!std::isfinite(r)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", r * 1e3);
  return b;
}

}  // namespace

std::vector<BudgetTable> ErrorBudget(const CampaignTables& t) {
  const Campaign& c = t.campaign;
  int axis = -1;
  for (size_t a = 0; a < c.axes.size(); ++a) {
    const auto& v = c.axes[a].values;
    if (c.axes[a].named() && std::find(v.begin(), v.end(), "all") != v.end() && std::find(v.begin(), v.end(), "none") != v.end())
      axis = static_cast<int>(a);
  }
  std::vector<BudgetTable> out;
  if (axis < 0) return out;
  std::map<std::string, BudgetTable> by_material;
  std::map<std::string, std::map<std::string, BudgetRow>> rows;
  std::map<std::string, std::vector<std::string>> order;  // sources in the axis's order
  for (const TrialGroup& g : t.cells) {
    if (g.material.empty()) continue;
    BudgetTable& b = by_material[g.material];
    b.material = g.material;
    const std::string& variant = g.values[static_cast<size_t>(axis)].second;
    auto row = [&](const std::string& source) -> BudgetRow& {
      auto& m = rows[g.material];
      if (!m.count(source)) order[g.material].push_back(source);
      BudgetRow& r = m[source];
      r.source = source;
      return r;
    };
    if (variant == "none") b.none = &g;
    else if (variant == "all") b.all = &g;
    else if (variant.rfind("only_", 0) == 0) row(variant.substr(5)).only = &g;
    else if (variant.rfind("without_", 0) == 0) row(variant.substr(8)).without = &g;
  }
  for (auto& [m, b] : by_material) {
    for (const std::string& s : order[m]) b.rows.push_back(rows[m][s]);
    out.push_back(b);
  }
  return out;
}

std::string BudgetMarkdown(const std::vector<BudgetTable>& budget) {
  std::ostringstream md;
  md << "# Error budget\n\n"
     << "True RMSE of the four suture points against the plan (mm, 3-D and C-scan Z) with every source off (*none*), "
        "every source on (*all*), each source alone and each taken out of all; a source's contribution in quadrature "
        "alone is √(alone² − none²), and taken out last √(all² − without²), with its share of all² (negative: the "
        "RMSE grew without it). Calibration residual: the RMS over the trials of each calibration's residual over "
        "its views (µm, mrad). The RMSE is over every trial whose stitch was made, complete or not (a trial whose "
        "grade then failed counts: the grader's failing must not select the trials), the residual over every trial "
        "that calibrated; *trials*: stitched / complete / run.\n\n";
  for (const BudgetTable& b : budget) {
    md << "## " << b.material << "\n\n"
       << "none: 3-D " << Mm(True3d(b.none)) << ", Z " << Mm(TrueZ(b.none)) << " (" << Done(b.none) << ", residual "
       << (b.none ? Um(Rms(b.none->residual_m)) + " µm / " + Mrad(Rms(b.none->residual_rad)) + " mrad" : "–") << "); "
       << "all: 3-D " << Mm(True3d(b.all)) << ", Z " << Mm(TrueZ(b.all)) << " (" << Done(b.all) << ", residual "
       << (b.all ? Um(Rms(b.all->residual_m)) + " µm / " + Mrad(Rms(b.all->residual_rad)) + " mrad" : "–") << ")\n\n"
       << "| source | alone 3-D | alone Z | contribution alone | residual alone (µm / mrad) | trials alone | "
          "without 3-D | without Z | contribution last | share of all² | trials without |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    const double all = True3d(b.all);
    for (const BudgetRow& r : b.rows) {
      const double without = True3d(r.without);
      const double last = Quadrature(all, without);
      md << "| " << r.source << " | " << Mm(True3d(r.only)) << " | " << Mm(TrueZ(r.only)) << " | "
         << Mm(Quadrature(True3d(r.only), True3d(b.none))) << " | "
         << (r.only ? Um(Rms(r.only->residual_m)) + " / " + Mrad(Rms(r.only->residual_rad)) : "–") << " | " << Done(r.only)
         << " | " << Mm(without) << " | " << Mm(TrueZ(r.without)) << " | " << Mm(last) << " | " << Share(all, without) << " | "
         << Done(r.without) << " |\n";
    }
    md << "\n";
  }
  return md.str();
}

void WriteTables(const std::string& dir, const CampaignTables& t) {
  const Campaign& c = t.campaign;
  std::ostringstream md, csv, tex;
  const std::string folder = dir + (t.unfinished > 0 ? "/tables_partial" : "/tables");
  const std::string banner = t.unfinished > 0 ? "**Partial**: " + std::to_string(c.trials() - t.unfinished) + " of " +
                                                    std::to_string(c.trials()) + " trials finished; the rest are left out.\n\n"
                                              : "";
  csv << "group,source,point,axis,rmse_mm,ci95_lo_mm,ci95_hi_mm,n,paper_mm\n";
  md << "# Campaign " << c.name << ": suture RMSE against the plan (mm)\n\n"
     << "Each value is the RMSE over the complete trials with its bootstrap 95 % interval (the trials resampled "
        "2,000 times); *OCT-graded*: the points the grader found in the post-suture volume; *true*: the relaxed "
        "tissue's true crossings. The paper's values (Tian et al., ICRA 2020, Tables I and II) beside.\n\n"
     << banner;
  auto emit = [&](const TrialGroup& g) {
    const PaperTable* paper = PaperFor(g);
    md << "## " << Heading(g) << "\n\n" << Outcomes(g) << "\n";
    for (const auto& [cause, n] : g.causes) md << "- " << n << " × " << cause << "\n";
    md << "\n";
    for (int src = 0; src < 2; ++src) {
      const auto& e = g.errors[src];
      const RmseTable& tb = g.table[src];
      md << "**" << kSourceTitles[src] << "**, N = " << e.size()
         << (paper ? " (paper: N = " + std::to_string(paper->n) + ")" : "") << "\n\n| |";
      for (const char* a : kAxisTitles) md << " " << a << " |";
      if (paper) md << " paper X | paper Y | paper Z | paper 3-D |";
      md << "\n|---|";
      for (int k = 0; k < (paper ? 8 : 4); ++k) md << "---|";
      md << "\n";
      for (int r = 0; r < 5; ++r) {
        md << "| " << kRowTitles[r] << " |";
        for (int k = 0; k < 4; ++k) md << " " << Mm(tb[r][k].rmse) << " [" << Mm(tb[r][k].lo) << ", " << Mm(tb[r][k].hi) << "] |";
        if (paper)
          for (int k = 0; k < 4; ++k) md << " " << Mm(paper->rmse_mm[r][k]) << " |";
        md << "\n";
        for (int k = 0; k < 4; ++k)
          csv << CsvField(g.title) << ',' << kSourceNames[src] << ',' << kRowNames[r] << ',' << kAxisNames[k] << ','
              << Mm(tb[r][k].rmse) << ',' << Mm(tb[r][k].lo) << ',' << Mm(tb[r][k].hi) << ',' << e.size() << ','
              << (paper ? Mm(paper->rmse_mm[r][k]) : std::string()) << "\n";
      }
      md << "\n";
      // LaTeX as the paper's tables (booktabs), the interval under each value
      std::string caption = g.title + ", " + kSourceTitles[src] + " suture RMSE (mm, $N=" + std::to_string(e.size()) + "$)";
      for (size_t q; (q = caption.find('_')) != std::string::npos;) caption.replace(q, 1, "\\textunderscore{}");
      tex << "\\begin{table}[t]\n  \\caption{" << caption << "}\n  \\begin{center}\n  \\begin{tabular}{lcccc}\n    \\toprule\n"
          << "    & B-scan ($X$) & A-scan ($Y$) & C-scan ($Z$) & 3D \\\\\n    \\midrule\n";
      for (int r = 0; r < 5; ++r) {
        if (r == 4) tex << "    \\midrule\n";
        tex << "    " << kRowTitles[r];
        for (int k = 0; k < 4; ++k) tex << " & " << Mm(tb[r][k].rmse);
        tex << " \\\\\n   ";
        for (int k = 0; k < 4; ++k) tex << " & {\\scriptsize [" << Mm(tb[r][k].lo) << ", " << Mm(tb[r][k].hi) << "]}";
        tex << " \\\\\n";
      }
      tex << "    \\bottomrule\n  \\end{tabular}\n  \\end{center}\n\\end{table}\n\n";
    }
  };
  for (const TrialGroup& g : t.materials) emit(g);
  if (c.cells() > 1) {
    md << "# Per cell\n\n";
    for (const TrialGroup& g : t.cells) emit(g);
  }
  fs::create_directories(folder);
  WriteFileAtomically(folder + "/tables.md", md.str());
  WriteFileAtomically(folder + "/tables.csv", csv.str());
  WriteFileAtomically(folder + "/tables.tex", tex.str());
  std::cout << "wrote " << folder << "/tables.{md,csv,tex}" << (t.unfinished > 0 ? " (partial: " + std::to_string(t.unfinished) + " trials unfinished)" : "") << "\n";
  if (const std::vector<BudgetTable> budget = ErrorBudget(t); !budget.empty()) {
    std::ostringstream bc;
    bc << "material,variant,source,stitched,complete,trials,true_3d_rmse_mm,true_z_rmse_mm,residual_rms_um,residual_rms_mrad\n";
    auto line = [&](const std::string& m, const std::string& variant, const std::string& source, const TrialGroup* g) {
      if (!g) return;
      bc << m << ',' << variant << ',' << source << ',' << g->stitched_true.size() << ',' << g->complete() << ',' << g->trials << ',' << Mm(True3d(g)) << ','
         << Mm(TrueZ(g)) << ',' << Um(Rms(g->residual_m)) << ',' << Mrad(Rms(g->residual_rad)) << "\n";
    };
    for (const BudgetTable& b : budget) {
      line(b.material, "none", "", b.none);
      line(b.material, "all", "", b.all);
      for (const BudgetRow& r : b.rows) line(b.material, "only", r.source, r.only), line(b.material, "without", r.source, r.without);
    }
    WriteFileAtomically(folder + "/error_budget.md", banner + BudgetMarkdown(budget));
    WriteFileAtomically(folder + "/error_budget.csv", bc.str());
    std::cout << "wrote " << folder << "/error_budget.{md,csv}\n";
  }
}

namespace {

// what the figures script reads: the campaign's axes, and per cell its
// values, completion, tables and every complete trial's errors
json FigureData(const CampaignTables& t, const std::string& calibration_csv) {
  json axes = json::array();
  for (const CampaignAxis& a : t.campaign.axes) axes.push_back({{"key", a.key}, {"values", a.values}});
  auto table = [](const RmseTable& tb) {
    json j;
    for (int r = 0; r < 5; ++r)
      for (int k = 0; k < 4; ++k) j[kRowNames[r]][kAxisNames[k]] = {tb[r][k].rmse, tb[r][k].lo, tb[r][k].hi};
    return j;
  };
  auto errors = [](const std::vector<std::array<Eigen::Vector3d, 4>>& e) {
    json j = json::array();
    for (const auto& trial : e) {
      json pts = json::object();
      for (int p = 0; p < 4; ++p) pts[kPointNames[p]] = {trial[p].x() * 1e3, trial[p].y() * 1e3, trial[p].z() * 1e3};
      j.push_back(pts);
    }
    return j;
  };
  json cells = json::array();
  for (const TrialGroup& g : t.cells) {
    json values = json::object();
    for (const auto& [k, v] : g.values) values[k] = v;
    json cj = {{"cell", g.cell}, {"label", g.title}, {"material", g.material}, {"values", values},
               {"trials", g.trials}, {"complete", g.complete()}, {"outcomes", g.outcomes}};
    for (int src = 0; src < 2; ++src) {
      cj["n"][kSourceNames[src]] = g.errors[src].size();
      cj["rmse_mm"][kSourceNames[src]] = table(g.table[src]);
      cj["errors_mm"][kSourceNames[src]] = errors(g.errors[src]);
    }
    cells.push_back(cj);
  }
  return {{"campaign", t.campaign.name}, {"axes", axes}, {"cells", cells},
          {"calibration_study", calibration_csv.empty() ? json() : json(calibration_csv)}};
}

void HtmlTable(std::ostream& h, const TrialGroup& g, int src) {
  const PaperTable* paper = PaperFor(g);
  const RmseTable& tb = g.table[src];
  h << "<table><caption>" << kSourceTitles[src] << ", N = " << g.errors[src].size()
    << (paper ? " (paper: N = " + std::to_string(paper->n) + ")" : "") << "</caption>\n<tr><th></th>";
  for (const char* a : kAxisTitles) h << "<th>" << a << "</th>";
  if (paper) h << "<th class=paper>paper X</th><th class=paper>paper Y</th><th class=paper>paper Z</th><th class=paper>paper 3-D</th>";
  h << "</tr>\n";
  for (int r = 0; r < 5; ++r) {
    h << "<tr" << (r == 4 ? " class=total" : "") << "><th>" << kRowTitles[r] << "</th>";
    for (int k = 0; k < 4; ++k)
      h << "<td>" << Mm(tb[r][k].rmse) << " <small>[" << Mm(tb[r][k].lo) << ", " << Mm(tb[r][k].hi) << "]</small></td>";
    if (paper)
      for (int k = 0; k < 4; ++k) h << "<td class=paper>" << Mm(paper->rmse_mm[r][k]) << "</td>";
    h << "</tr>\n";
  }
  h << "</table>\n";
}

void HtmlGroup(std::ostream& h, const TrialGroup& g) {
  h << "<p>" << Html(Outcomes(g)) << "</p>\n";
  if (!g.causes.empty()) {
    h << "<ul class=causes>\n";
    for (const auto& [cause, n] : g.causes) h << "<li>" << n << " × " << Html(cause) << "</li>\n";
    h << "</ul>\n";
  }
  h << "<div class=pair>\n";
  for (int src = 0; src < 2; ++src) HtmlTable(h, g, src);
  h << "</div>\n";
}

}  // namespace

std::string CalibrationStudyCsv(const std::string& folder) {
  if (folder.empty()) return "";
  const std::string csv = (fs::path(folder) / "calibration_trials.csv").lexically_normal().string();
  if (!fs::is_regular_file(csv))
    throw std::runtime_error(folder + ": --calibration names no calibration study (no calibration_trials.csv; "
                             "`octsuture calibrate --trials N --out DIR` makes one)");
  return csv;
}

void WriteReport(const ReportArgs& a) {
  const std::string calibration_csv = CalibrationStudyCsv(a.calibration);  // (checked before anything is written)
  const CampaignTables t = CollectTables(a.dir);
  WriteTables(a.dir, t);
  const std::string figures = a.dir + "/figures";
  fs::create_directories(figures);
  const std::string data = figures + "/figure_data.json";
  WriteFileAtomically(data, FigureData(t, calibration_csv).dump(1) + "\n");
  const std::string script = ProjectPath("scripts/campaign_figures.py");
  const std::string python = Python();
  std::cout.flush();
  const int st = RunProgram({python, script, data, figures});
  if (st != 0)
    throw std::runtime_error("the figures (" + python + " " + script + ") " +
                             (st < 0 ? "could not start: " + python + " not found"
                                     : "failed with status " + std::to_string(st)) +
                             "; they need Debian's python3-matplotlib (scripts/setup.sh installs it)");
  const json list = json::parse(ReadBytes(figures + "/figures.json"));

  const Campaign& c = t.campaign;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=en>\n<head>\n<meta charset=utf-8>\n<title>Campaign " << Html(c.name) << "</title>\n"
    << "<style>\nbody{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}\n"
       "table{border-collapse:collapse;margin:0.5em 1.5em 1em 0;font-size:90%}caption{text-align:left;font-weight:bold}\n"
       "th,td{padding:2px 8px;border-bottom:1px solid #ddd;text-align:right}th{text-align:left}\n"
       "td small{color:#777}.paper{color:#666;background:#f6f6f6}tr.total{font-weight:bold}\n"
       ".pair{display:flex;flex-wrap:wrap}figure{margin:1em 0}figure img{max-width:100%;border:1px solid #eee}\n"
       "figcaption{font-size:90%;color:#444}#figure-check{padding:0.5em;background:#fdd;display:none}\n</style>\n</head>\n"
    << "<body data-figures=\"" << list.size() << "\">\n"
    << "<h1>Campaign " << Html(c.name) << "</h1>\n"
    << "<p id=figure-check></p>\n"
    << "<p>" << c.cells() << " cells, " << c.trials() << " trials, seed " << c.seed << ". Suture RMSE against the plan (mm), "
       "each with its bootstrap 95 % interval (the trials resampled 2,000 times); <em>OCT-graded</em>: the points the "
       "grader found in the post-suture volume; <em>true</em>: the relaxed tissue's true crossings. The same tables as "
       "<a href=\"tables/tables.md\">Markdown</a>, <a href=\"tables/tables.csv\">CSV</a> and "
       "<a href=\"tables/tables.tex\">LaTeX</a>; every trial in <a href=\"trials.csv\">trials.csv</a>.</p>\n";
  h << "<h2>Figures</h2>\n";
  for (const json& f : list) {
    const std::string name = f.at("name").get<std::string>();
    h << "<figure><a href=\"figures/" << Html(name) << ".svg\"><img class=figure src=\"figures/" << Html(name)
      << ".png\" alt=\"" << Html(f.at("title").get<std::string>()) << "\"></a><figcaption><b>"
      << Html(f.at("title").get<std::string>()) << ".</b> " << Html(f.at("caption").get<std::string>())
      << " (<a href=\"figures/" << Html(name) << ".svg\">SVG</a>)</figcaption></figure>\n";
  }
  if (const std::vector<BudgetTable> budget = ErrorBudget(t); !budget.empty()) {
    h << "<h2>Error budget</h2>\n<p>True RMSE of all four points against the plan (mm) with every source off, every "
         "source on, each alone and each taken out of all; contributions in quadrature (alone: √(alone² − none²); "
         "taken out last: √(all² − without²) and its share of all²), over every trial whose stitch was made; trials: "
         "stitched / complete / run. As <a href=\"tables/error_budget.md\">Markdown</a> "
         "and <a href=\"tables/error_budget.csv\">CSV</a>.</p>\n";
    for (const BudgetTable& b : budget) {
      h << "<table><caption>" << Html(b.material) << ": none " << Mm(True3d(b.none)) << " (" << Done(b.none) << "), all "
        << Mm(True3d(b.all)) << " (" << Done(b.all) << ")</caption>\n<tr><th>source<th>alone 3-D<th>alone Z"
           "<th>contribution alone<th>trials<th>without 3-D<th>without Z<th>contribution last<th>share<th>trials</tr>\n";
      for (const BudgetRow& r : b.rows) {
        const double all = True3d(b.all), without = True3d(r.without);
        h << "<tr><th>" << Html(r.source) << "<td>" << Mm(True3d(r.only)) << "<td>" << Mm(TrueZ(r.only)) << "<td>"
          << Mm(Quadrature(True3d(r.only), True3d(b.none))) << "<td>" << Done(r.only) << "<td>" << Mm(without) << "<td>"
          << Mm(TrueZ(r.without)) << "<td>" << Mm(Quadrature(all, without)) << "<td>" << Share(all, without) << "<td>" << Done(r.without) << "</tr>\n";
      }
      h << "</table>\n";
    }
  }
  h << "<h2>Per material</h2>\n";
  for (const TrialGroup& g : t.materials) {
    h << "<h3>" << Html(Heading(g)) << "</h3>\n";
    HtmlGroup(h, g);
  }
  if (c.cells() > 1) {
    h << "<h2>Per cell</h2>\n";
    for (const TrialGroup& g : t.cells) {
      h << "<details><summary>" << Html(g.title) << " — " << g.complete() << " of " << g.trials << " complete</summary>\n";
      HtmlGroup(h, g);
      h << "</details>\n";
    }
  }
  // every figure checked once the page has loaded: the count that loaded on
  // the body (data-figures-loaded) and, where one did not, a line saying which
  h << "<script>\nwindow.addEventListener('load', function () {\n"
       "  var imgs = Array.prototype.slice.call(document.querySelectorAll('img.figure'));\n"
       "  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });\n"
       "  document.body.setAttribute('data-figures-loaded', String(imgs.length - bad.length));\n"
       "  if (bad.length) {\n"
       "    var p = document.getElementById('figure-check');\n"
       "    p.textContent = 'Figures that did not load: ' + bad.map(function (i) { return i.getAttribute('src'); }).join(', ');\n"
       "    p.style.display = 'block';\n"
       "  }\n"
       "});\n</script>\n</body>\n</html>\n";
  WriteFileAtomically(a.dir + "/report.html", h.str());
  std::cout << "wrote " << a.dir << "/report.html (" << list.size() << (list.size() == 1 ? " figure" : " figures") << " in " << figures << ")\n";
}

}  // namespace octsuture::cli
