// A trial's record as the commands write it: its JSON (trials.json) and its
// CSV row (trials.csv), shared by `run` and the campaign's trials.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "sim/trial.h"

namespace octsuture::cli {

nlohmann::json TrialJson(const sim::TrialRecord& r);
// the CSV's columns (no line end) and one trial's row under them (numbers
// to 9 significant digits; NaN where a value does not exist)
std::string TrialCsvHeader();
std::string TrialCsvRow(int trial, const sim::TrialRecord& r);

}  // namespace octsuture::cli
