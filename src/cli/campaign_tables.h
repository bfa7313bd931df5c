// A finished campaign's tables and report (`octsuture campaign tables`,
// `octsuture campaign report`).
//
// Tables: per material (every cell of it pooled) and per cell, the paper's
// Tables I and II — RMSE of the four suture points against the plan and of
// all four together, per axis and in 3-D — for the OCT-graded and the true
// points, each with its bootstrap 95 % interval, beside the paper's values;
// completion and the causes of failure.  DIR/tables/tables.{md,csv,tex}.
//
// Report: the tables, the figures (scripts/campaign_figures.py, matplotlib:
// RMSE against a grasp-error axis with and without calibration, the found
// points against the plan in the X–Z plane, and, given a calibration study,
// its tip error against the number of views) as PNG and SVG under
// DIR/figures/, and DIR/report.html showing them all.
#pragma once

#include <array>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "octsuture/campaign.h"

namespace octsuture::cli {

struct Rmse95 {
  double rmse = NAN, lo = NAN, hi = NAN;  // mm
};
// rows: right bite, right exit, left bite, left exit, all four; columns: X, Y, Z, 3-D
using RmseTable = std::array<std::array<Rmse95, 4>, 5>;

// the trials of a material (its cells pooled) or of one cell
struct TrialGroup {
  std::string title;
  std::string material;
  int cell = -1;    // -1: a material's group
  int cells = 0;    // the cells pooled in it
  std::vector<std::pair<std::string, std::string>> values;  // a cell's axis values (key, YAML text)
  // per complete trial, the four points' errors against the plan (m, O):
  // [0] as graded from OCT, [1] the true crossings
  std::vector<std::array<Eigen::Vector3d, 4>> errors[2];
  RmseTable table[2];
  // per trial whose stitch was made (the true crossings against the plan),
  // complete or not (a trial the grader then failed included): the error
  // budget's, which a grader's failure must not select
  std::vector<std::array<Eigen::Vector3d, 4>> stitched_true;
  // per trial that calibrated (whatever came after): the calibration's residual RMSE over its views (m, rad)
  std::vector<double> residual_m, residual_rad;
  std::map<std::string, int> outcomes;
  std::map<std::string, int> causes;  // "stage: message" of the trials not complete
  int trials = 0;
  int complete() const;
};

struct CampaignTables {
  Campaign campaign;
  std::vector<TrialGroup> materials;  // by name
  std::vector<TrialGroup> cells;      // in cell order
  int unfinished = 0;                 // trials without a finished record (partial tables only)
};

// An error budget, where a campaign has a named axis with the variants
// `none`, `all` and, per error source X, `only_X` and/or `without_X`: per
// material, the true 3-D and Z RMSE of all four points over every trial
// whose stitch was made (TrialGroup::stitched_true) and the calibration's
// residual in each, and each source's contribution in quadrature, alone
// (√(only² − none²)) and as the last one taken out (√(all² − without²), and
// its share of all²).
struct BudgetRow {
  std::string source;
  const TrialGroup* only = nullptr;     // null: no such variant
  const TrialGroup* without = nullptr;
};
struct BudgetTable {
  std::string material;
  const TrialGroup* none = nullptr;
  const TrialGroup* all = nullptr;
  std::vector<BudgetRow> rows;
};
// the named axis's budget per material (empty: the campaign has none)
std::vector<BudgetTable> ErrorBudget(const CampaignTables& t);
// its Markdown and CSV (DIR/tables/error_budget.{md,csv}, written by WriteTables)
std::string BudgetMarkdown(const std::vector<BudgetTable>& b);

// Every trial's record read; throws when a trial has no finished record,
// unless `partial` (a look at a campaign still running: those are left out
// and counted).
CampaignTables CollectTables(const std::string& dir, bool partial = false);
// DIR/tables/tables.{md,csv,tex} (partial tables: DIR/tables_partial/, each
// file saying how many trials it leaves out)
void WriteTables(const std::string& dir, const CampaignTables& t);

struct ReportArgs {
  std::string dir;
  std::string calibration;  // a `calibrate --trials` study's folder ("" : none)
};
// the tables, DIR/figures/ and DIR/report.html
void WriteReport(const ReportArgs& a);
// a calibration study folder's CSV ("" for ""); throws naming the folder
// where it holds none
std::string CalibrationStudyCsv(const std::string& folder);

}  // namespace octsuture::cli
