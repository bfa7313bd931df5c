#include "octsuture/campaign.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "yaml_file.h"

namespace octsuture {
namespace {

using yaml_file::Cut;
using yaml_file::FormatNumber;
using yaml_file::Shown;
using yaml_file::Suggest;
using yaml_file::Where;

constexpr std::uintmax_t kMaxCampaignBytes = 1u << 20;
constexpr int kMaxTrialsPerCell = 100000;
// cells: every one's scenario is loaded before the campaign starts (about
// 2 ms each); a larger grid is better split into campaigns
constexpr long long kMaxCells = 256;
constexpr long long kMaxTrials = 10000000;  // cells × trials per cell

// a node's value as YAML text, lists and maps in flow style ("[1, 2]")
std::string YamlText(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

struct Parser {
  std::string file;
  [[noreturn]] void Fail(const YAML::Node& at, const std::string& key, const std::string& what) const {
    throw std::runtime_error(Where(file, at.Mark()) + ": " + (key.empty() ? "" : "key '" + key + "': ") + what);
  }
  // a map's keys: plain names, each once, each known
  void CheckMap(const YAML::Node& n, const std::string& key, const std::set<std::string>& known) const {
    if (!n.IsMap()) Fail(n, key, "expected a map of keys, got " + Shown(n));
    std::map<std::string, int> seen;
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) Fail(kv.first, key, "a key must be a plain name, got " + Shown(kv.first));
      const std::string name = kv.first.Scalar();
      const std::string full = key.empty() ? name : key + "." + name;
      const auto [first, fresh] = seen.emplace(name, kv.first.Mark().line + 1);
      if (!fresh) Fail(kv.first, full, "appears twice (first at line " + std::to_string(first->second) + ")");
      if (!known.count(name)) Fail(kv.first, "", "unknown key '" + Cut(full) + "'" + Suggest(name, known));
    }
  }
  std::string Text(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar() || n.Scalar().empty()) Fail(n, key, "expected a non-empty string, got " + Shown(n));
    return n.Scalar();
  }
  long long Integer(const YAML::Node& n, const std::string& key, long long lo, long long hi) const {
    if (!n.IsScalar()) Fail(n, key, "expected an integer, got " + Shown(n));
    const std::string& t = n.Scalar();
    size_t used = 0;
    long long v = 0;
    bool ok = !t.empty() && t.find_first_not_of("0123456789") == std::string::npos && t.size() <= 19;
    if (ok) {
      try {
        v = std::stoll(t, &used);
      } catch (const std::exception&) {
        ok = false;
      }
    }
    if (!ok || used != t.size() || v < lo || v > hi)
      Fail(n, key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + Shown(n));
    return v;
  }
  double Real(const YAML::Node& n, const std::string& key, double lo, double hi, bool lo_open = false) const {
    if (!n.IsScalar()) Fail(n, key, "expected a number, got " + Shown(n));
    const std::string& t = n.Scalar();
    size_t used = 0;
    double v = NAN;
    try {
      v = std::stod(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    const bool in = lo_open ? v > lo : v >= lo;
    if (used == 0 || used != t.size() || !std::isfinite(v) || !in || v > hi) {
      std::ostringstream r;
      r << "expected a number in " << (lo_open ? "(" : "[") << lo << ", " << hi << "], got " << Shown(n);
      Fail(n, key, r.str());
    }
    return v;
  }
  bool Flag(const YAML::Node& n, const std::string& key) const {
    if (n.IsScalar() && (n.Scalar() == "true" || n.Scalar() == "false")) return n.Scalar() == "true";
    Fail(n, key, "expected true or false, got " + Shown(n));
  }
  // [lo, hi] with 0 < lo ≤ hi ≤ max
  std::pair<double, double> Span(const YAML::Node& n, const std::string& key, double max) const {
    if (!n.IsSequence() || n.size() != 2) Fail(n, key, "expected [low, high], got " + Shown(n));
    const double lo = Real(n[0], key + "[0]", 0.0, max, true), hi = Real(n[1], key + "[1]", 0.0, max, true);
    if (lo > hi) Fail(n, key, "the low end exceeds the high end");
    return {lo, hi};
  }
};

bool ValidName(const std::string& n) {
  if (n.empty() || n.size() > 64 || n[0] == '.') return false;
  for (char c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) return false;
  return true;
}

}  // namespace

std::uint64_t CampaignMix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

int Campaign::cells() const {
  int n = 1;
  for (const auto& a : axes) n *= static_cast<int>(a.values.size());
  return n;
}

int Campaign::TrialsIn(int cell) const {
  if (cell < 0 || cell >= cells()) throw std::out_of_range("campaign: no cell " + std::to_string(cell));
  return cell_trials.size() == 1 ? cell_trials[0] : cell_trials[static_cast<size_t>(cell)];
}

int Campaign::trials() const {
  int n = 0;
  for (int cell = 0; cell < cells(); ++cell) n += TrialsIn(cell);
  return n;
}

int Campaign::MaxTrialsPerCell() const { return *std::max_element(cell_trials.begin(), cell_trials.end()); }

int Campaign::TrialNumber(int cell, int index) const {
  int n = 0;
  for (int c = 0; c < cell; ++c) n += TrialsIn(c);
  return n + index;
}

std::vector<int> Campaign::CellValues(int cell) const {
  if (cell < 0 || cell >= cells()) throw std::out_of_range("campaign: no cell " + std::to_string(cell));
  std::vector<int> v(axes.size());
  for (size_t a = axes.size(); a-- > 0;) {
    const int n = static_cast<int>(axes[a].values.size());
    v[a] = cell % n;
    cell /= n;
  }
  return v;
}

std::string Campaign::CellLabel(int cell) const {
  if (axes.empty()) return "(the base)";
  const std::vector<int> v = CellValues(cell);
  std::string out;
  for (size_t a = 0; a < axes.size(); ++a) out += (a ? ", " : "") + axes[a].key + "=" + axes[a].values[v[a]];
  return out;
}

std::uint64_t Campaign::TrialSeed(int cell, int index) const {
  if (!common_seeds.empty()) {  // the cell with those axes at their first value
    const std::vector<int> v = CellValues(cell);
    int seeded = 0;
    for (size_t a = 0; a < axes.size(); ++a) {
      const bool common = std::find(common_seeds.begin(), common_seeds.end(), axes[a].key) != common_seeds.end();
      seeded = seeded * static_cast<int>(axes[a].values.size()) + (common ? 0 : v[a]);
    }
    cell = seeded;
  }
  std::uint64_t h = CampaignMix(seed);
  h = CampaignMix(h ^ static_cast<std::uint64_t>(cell));
  h = CampaignMix(h ^ (static_cast<std::uint64_t>(index) << 32));
  return h & 0x7fffffffffffffffULL;
}

Scenario Campaign::TrialScenario(int cell, int index) const {
  if (index < 0 || index >= TrialsIn(cell))
    throw std::out_of_range("campaign: trial " + std::to_string(index) + " of " + std::to_string(TrialsIn(cell)));
  std::vector<Override> ov = set;
  std::vector<std::string> where = set_origins;
  const std::vector<int> v = CellValues(cell);
  for (size_t a = 0; a < axes.size(); ++a) {
    if (axes[a].named()) {
      const auto& keys = axes[a].variants[static_cast<size_t>(v[a])];
      ov.insert(ov.end(), keys.begin(), keys.end());
      const auto& at = axes[a].variant_origins[static_cast<size_t>(v[a])];
      where.insert(where.end(), at.begin(), at.end());
      continue;
    }
    ov.emplace_back(axes[a].key, axes[a].values[v[a]]);
    where.push_back(axes[a].origins[v[a]]);
  }
  const std::uint64_t s = TrialSeed(cell, index);
  ov.emplace_back("seed", std::to_string(s));
  where.push_back(file + ": the trial's seed " + std::to_string(s));
  if (wounds.random) {
    // the wound from the trial's seed alone (its own stream)
    std::mt19937_64 rng(CampaignMix(s ^ 0x776f756e64ULL));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const std::string& shape = wounds.shapes[static_cast<size_t>(u(rng) * static_cast<double>(wounds.shapes.size())) %
                                             wounds.shapes.size()];
    const double width = wounds.width_lo_m + u(rng) * (wounds.width_hi_m - wounds.width_lo_m);
    const double depth = wounds.depth_lo_m + u(rng) * (wounds.depth_hi_m - wounds.depth_lo_m);
    const double roll = wounds.tilt_rad * (2.0 * u(rng) - 1.0), pitch = wounds.tilt_rad * (2.0 * u(rng) - 1.0);
    Scenario probe = LoadScenario(base, ov, where);  // (the block's yaw as the cell has it)
    const std::string drawn = file + ": wounds (trial " + std::to_string(index) + " of cell " + std::to_string(cell) + ")";
    for (const auto& [k, val] : std::vector<Override>{
             {"wound.shape", shape},
             {"wound.width_m", FormatNumber(width)},
             {"wound.depth_m", FormatNumber(depth)},
             {"scene.tissue_block.rpy_rad", "[" + FormatNumber(roll) + ", " + FormatNumber(pitch) + ", " +
                                                FormatNumber(probe.scene.tissue_block.rpy_rad.z()) + "]"}}) {
      ov.emplace_back(k, val);
      where.push_back(drawn + " " + k + "=" + val);
    }
  }
  return LoadScenario(base, ov, where);
}

Campaign LoadCampaign(const std::string& path, const std::string& base_override) {
  const YAML::Node root = yaml_file::ReadOneDocument(path, "campaign file", "a campaign", kMaxCampaignBytes);
  const Parser p{path};
  if (!root.IsMap()) p.Fail(root, "", "a campaign must be a map of keys, got " + Shown(root));
  p.CheckMap(root, "", {"name", "base", "seed", "trials_per_cell", "set", "axes", "common_seeds", "wounds", "resources"});
  for (const char* required : {"name", "base", "seed", "trials_per_cell"})
    if (!root[required]) p.Fail(root, "", std::string("the key '") + required + "' is missing");
  Campaign c;
  c.file = path;
  c.name = p.Text(root["name"], "name");
  if (!ValidName(c.name)) p.Fail(root["name"], "name", "1 to 64 letters, digits, '.', '_' or '-', not starting with '.'");
  {
    const std::string b = p.Text(root["base"], "base");
    const std::filesystem::path bp(b);
    c.base = bp.is_absolute() ? b : (std::filesystem::path(path).parent_path() / bp).lexically_normal().string();
    if (c.base.empty()) c.base = b;
    if (!base_override.empty()) c.base = base_override;
    try {
      (void)LoadScenario(c.base);
    } catch (const std::exception& e) {
      p.Fail(root["base"], "base", std::string("the base scenario does not load: ") + e.what());
    }
  }
  c.seed = static_cast<std::uint64_t>(p.Integer(root["seed"], "seed", 0, std::numeric_limits<long long>::max()));

  const std::vector<std::pair<std::string, std::string>> keys = ScenarioKeys();
  std::set<std::string> known;
  for (const auto& [k, d] : keys) known.insert(k);
  auto scenario_key = [&](const YAML::Node& at, const std::string& section, const std::string& key) {
    if (key == "seed") p.Fail(at, section + "." + key, "the campaign draws each trial's seed (set the campaign's seed)");
    if (!known.count(key)) p.Fail(at, "", section + ": no scenario has the key '" + Cut(key) + "'" + Suggest(key, known));
  };
  std::set<std::string> set_keys;
  if (const YAML::Node set = root["set"]) {
    if (!set.IsMap()) p.Fail(set, "set", "expected a map of scenario keys to values, got " + Shown(set));
    for (const auto& kv : set) {
      if (!kv.first.IsScalar()) p.Fail(kv.first, "set", "a key must be a scenario key, got " + Shown(kv.first));
      const std::string k = kv.first.Scalar();
      scenario_key(kv.first, "set", k);
      if (!set_keys.insert(k).second) p.Fail(kv.first, "set." + k, "appears twice");
      if (!kv.second.IsDefined() || kv.second.IsNull()) p.Fail(kv.first, "set." + k, "has no value");
      c.set.emplace_back(k, YamlText(kv.second));
      c.set_origins.push_back(Where(path, kv.first.Mark()) + ": set." + k);
    }
  }
  if (const YAML::Node axes = root["axes"]) {
    if (!axes.IsMap()) p.Fail(axes, "axes", "expected a map of scenario keys to lists of values, got " + Shown(axes));
    std::map<std::string, std::string> axis_keys;  // every key an axis sets, and which axis
    for (const auto& kv : axes) {
      if (!kv.first.IsScalar()) p.Fail(kv.first, "axes", "a key must be a scenario key, got " + Shown(kv.first));
      CampaignAxis a;
      a.key = kv.first.Scalar();
      const std::string where_key = "axes." + a.key;
      for (const auto& other : c.axes)
        if (other.key == a.key) p.Fail(kv.first, where_key, "appears twice");
      if (kv.second.IsMap()) {  // a named axis: its variants, each a map of scenario keys to values
        if (known.count(a.key) || a.key.find('.') != std::string::npos || !ValidName(a.key))
          p.Fail(kv.first, where_key,
                 "a named axis (a map of variants) needs a name of letters, digits, '_' or '-' that is no scenario key");
        if (kv.second.size() == 0) p.Fail(kv.second, where_key, "a named axis needs at least one variant");
        for (const auto& var : kv.second) {
          const std::string name = var.first.IsScalar() ? var.first.Scalar() : "";
          const std::string where_var = where_key + "." + name;
          if (!ValidName(name) || name.find('.') != std::string::npos)
            p.Fail(var.first, where_key, "a variant's name is letters, digits, '_' or '-', got " + Shown(var.first));
          if (std::find(a.values.begin(), a.values.end(), name) != a.values.end()) p.Fail(var.first, where_var, "appears twice");
          if (!var.second.IsMap() && !(var.second.IsDefined() && var.second.IsNull()))
            p.Fail(var.second, where_var, "expected a map of scenario keys to values ({} for none), got " + Shown(var.second));
          std::vector<Override> sets;
          std::vector<std::string> origins;
          if (var.second.IsMap())
            for (const auto& kv2 : var.second) {
              if (!kv2.first.IsScalar()) p.Fail(kv2.first, where_var, "a key must be a scenario key, got " + Shown(kv2.first));
              const std::string k = kv2.first.Scalar();
              scenario_key(kv2.first, where_var, k);
              for (const auto& [k0, v0] : sets)
                if (k0 == k) p.Fail(kv2.first, where_var + "." + k, "appears twice");
              if (!kv2.second.IsDefined() || kv2.second.IsNull()) p.Fail(kv2.first, where_var + "." + k, "has no value");
              sets.emplace_back(k, YamlText(kv2.second));
              origins.push_back(Where(path, kv2.first.Mark()) + ": " + where_var + "." + k);
            }
          a.values.push_back(name);
          a.origins.push_back(Where(path, var.first.Mark()) + ": " + where_var);
          a.variants.push_back(std::move(sets));
          a.variant_origins.push_back(std::move(origins));
        }
        // a key the variants set belongs to this axis alone (its variants may share it)
        std::set<std::string> own;
        for (const auto& variant : a.variants)
          for (const auto& [k, val] : variant) own.insert(k);
        for (const std::string& k : own)
          if (const auto at = axis_keys.find(k); at != axis_keys.end())
            p.Fail(kv.first, where_key, "a variant sets " + k + ", which " + at->second + " also sets");
        for (const std::string& k : own) axis_keys.emplace(k, "the named axis axes." + a.key);
      } else {
        scenario_key(kv.first, "axes", a.key);
        if (set_keys.count(a.key)) p.Fail(kv.first, where_key, "is also under 'set': a key is either fixed or an axis");
        if (const auto at = axis_keys.find(a.key); at != axis_keys.end())
          p.Fail(kv.first, where_key, "is also set by a variant of " + at->second);
        axis_keys.emplace(a.key, "the axis axes." + a.key);
        if (!kv.second.IsSequence()) p.Fail(kv.second, where_key, "expected a list of values, got " + Shown(kv.second));
        if (kv.second.size() == 0) p.Fail(kv.second, where_key, "an axis needs at least one value");
        std::set<std::string> distinct;
        for (size_t i = 0; i < kv.second.size(); ++i) {
          const YAML::Node v = kv.second[i];
          if (!v.IsDefined() || v.IsNull()) p.Fail(v, where_key + "[" + std::to_string(i) + "]", "has no value");
          const std::string text = YamlText(v);
          if (!distinct.insert(text).second) p.Fail(v, where_key + "[" + std::to_string(i) + "]", "repeats the value " + Cut(text));
          a.values.push_back(text);
          a.origins.push_back(Where(path, v.Mark()) + ": " + where_key + "[" + std::to_string(i) + "]");
        }
      }
      c.axes.push_back(std::move(a));
      const int cells = c.cells();  // (≤ kMaxCells × this axis's values: no overflow)
      if (cells > kMaxCells)
        p.Fail(kv.first, where_key, "the axes so far cross into " + std::to_string(cells) + " cells; a campaign has at most " +
                                        std::to_string(kMaxCells) + " (split it into campaigns)");
    }
  }
  {
    const YAML::Node t = root["trials_per_cell"];
    c.cell_trials.clear();
    if (t.IsSequence()) {
      if (static_cast<int>(t.size()) != c.cells())
        p.Fail(t, "trials_per_cell", "a list of " + std::to_string(t.size()) + " counts for " + std::to_string(c.cells()) +
                                         " cells; give one count per cell, or one number for all");
      for (size_t i = 0; i < t.size(); ++i)
        c.cell_trials.push_back(
            static_cast<int>(p.Integer(t[i], "trials_per_cell[" + std::to_string(i) + "]", 1, kMaxTrialsPerCell)));
    } else {
      c.cell_trials.push_back(static_cast<int>(p.Integer(t, "trials_per_cell", 1, kMaxTrialsPerCell)));
    }
  }
  if (static_cast<long long>(c.cells()) * c.MaxTrialsPerCell() > kMaxTrials)
    p.Fail(root, "", "the campaign has up to " + std::to_string(static_cast<long long>(c.cells()) * c.MaxTrialsPerCell()) +
                         " trials; at most " + std::to_string(kMaxTrials));
  if (const YAML::Node w = root["wounds"]) {
    p.CheckMap(w, "wounds", {"random", "shapes", "width_m", "depth_m", "tilt_rad"});
    if (w["random"]) c.wounds.random = p.Flag(w["random"], "wounds.random");
    if (const YAML::Node sh = w["shapes"]) {
      if (!sh.IsSequence() || sh.size() == 0) p.Fail(sh, "wounds.shapes", "expected a list of wound shapes, got " + Shown(sh));
      c.wounds.shapes.clear();
      for (size_t i = 0; i < sh.size(); ++i) {
        const std::string s = p.Text(sh[i], "wounds.shapes[" + std::to_string(i) + "]");
        if (s != "v" && s != "u" && s != "notch" && s != "random")
          p.Fail(sh[i], "wounds.shapes[" + std::to_string(i) + "]", "expected v, u, notch or random, got " + Shown(sh[i]));
        c.wounds.shapes.push_back(s);
      }
    }
    if (w["width_m"]) std::tie(c.wounds.width_lo_m, c.wounds.width_hi_m) = p.Span(w["width_m"], "wounds.width_m", 20e-3);
    if (w["depth_m"]) std::tie(c.wounds.depth_lo_m, c.wounds.depth_hi_m) = p.Span(w["depth_m"], "wounds.depth_m", 10e-3);
    if (w["tilt_rad"]) c.wounds.tilt_rad = p.Real(w["tilt_rad"], "wounds.tilt_rad", 0.0, 0.5);
    if (!c.wounds.random && (w["shapes"] || w["width_m"] || w["depth_m"] || w["tilt_rad"]))
      p.Fail(w, "wounds", "ranges are given but wounds.random is not true: they would be ignored");
    if (c.wounds.random)
      for (const char* k : {"wound.shape", "wound.width_m", "wound.depth_m", "scene.tissue_block.rpy_rad"})
        for (const auto& a : c.axes) {
          if (a.key == k) p.Fail(w, "wounds.random", std::string("draws ") + k + ", which is also an axis");
          for (size_t i = 0; i < a.variants.size(); ++i)
            for (const auto& [vk, vv] : a.variants[i])
              if (vk == k)
                p.Fail(w, "wounds.random", std::string("draws ") + k + ", which the variant axes." + a.key + "." + a.values[i] + " sets");
        }
  }
  if (const YAML::Node cs = root["common_seeds"]) {
    if (!cs.IsSequence()) p.Fail(cs, "common_seeds", "expected a list of axes, got " + Shown(cs));
    for (size_t i = 0; i < cs.size(); ++i) {
      const std::string k = p.Text(cs[i], "common_seeds[" + std::to_string(i) + "]");
      if (std::none_of(c.axes.begin(), c.axes.end(), [&](const CampaignAxis& a) { return a.key == k; }))
        p.Fail(cs[i], "common_seeds[" + std::to_string(i) + "]", "names no axis of this campaign: '" + Cut(k) + "'");
      if (std::find(c.common_seeds.begin(), c.common_seeds.end(), k) != c.common_seeds.end())
        p.Fail(cs[i], "common_seeds[" + std::to_string(i) + "]", "appears twice");
      c.common_seeds.push_back(k);
    }
  }
  if (const YAML::Node r = root["resources"]) {
    p.CheckMap(r, "resources", {"cpus", "memory_gb", "time_min"});
    if (r["cpus"]) c.resources.cpus = static_cast<int>(p.Integer(r["cpus"], "resources.cpus", 1, 256));
    if (r["memory_gb"]) c.resources.memory_gb = p.Real(r["memory_gb"], "resources.memory_gb", 0.0, 4096.0, true);
    if (r["time_min"]) c.resources.time_min = static_cast<int>(p.Integer(r["time_min"], "resources.time_min", 1, 100000));
  }
  // every cell's scenario, before any trial starts (the first trial's; the
  // others differ in the seed and the drawn wound only, and the drawn
  // wound's extremes are loaded too)
  for (int cell = 0; cell < c.cells(); ++cell) {
    try {
      (void)c.TrialScenario(cell, 0);
      if (c.wounds.random) {
        Campaign extreme = c;
        extreme.wounds.random = false;
        const std::string tilt = "[" + FormatNumber(c.wounds.tilt_rad) + ", " + FormatNumber(-c.wounds.tilt_rad) + ", 0.0]";
        for (const auto& [k, v] : std::vector<Override>{{"wound.width_m", FormatNumber(c.wounds.width_hi_m)},
                                                        {"wound.depth_m", FormatNumber(c.wounds.depth_hi_m)},
                                                        {"scene.tissue_block.rpy_rad", tilt}}) {
          extreme.set.emplace_back(k, v);
          extreme.set_origins.push_back(Where(path, root["wounds"].Mark()) + ": wounds (the widest and deepest wound drawn) " + k + "=" + v);
        }
        (void)extreme.TrialScenario(cell, 0);
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string(e.what()) + " (cell " + std::to_string(cell) + ": " + c.CellLabel(cell) +
                               "; base " + c.base + ")");
    }
  }
  return c;
}

}  // namespace octsuture
