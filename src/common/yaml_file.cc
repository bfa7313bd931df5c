#include "yaml_file.h"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <yaml-cpp/eventhandler.h>

namespace octsuture::yaml_file {
namespace {

// The documents of a YAML text, counted to 2 at most.  yaml-cpp 0.7's own
// LoadAll never returns on some malformed texts (a leading ','): the parser
// hands back an empty document at the same place forever; here that is an
// error at that place.
int CountDocuments(const std::string& text, const std::string& path) {
  struct Starts : YAML::EventHandler {
    std::vector<YAML::Mark> at;
    void OnDocumentStart(const YAML::Mark& m) override { at.push_back(m); }
    void OnDocumentEnd() override {}
    void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
    void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
    void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
    void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
    void OnSequenceEnd() override {}
    void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
    void OnMapEnd() override {}
  } starts;
  std::istringstream in(text);
  YAML::Parser parser(in);
  int docs = 0;
  while (docs < 2 && parser.HandleNextDocument(starts)) {
    ++docs;
    const size_t n = starts.at.size();
    if (n >= 2 && starts.at[n - 1].pos == starts.at[n - 2].pos)
      throw std::runtime_error(path + ":" + std::to_string(starts.at[n - 1].line + 1) + ":" +
                               std::to_string(starts.at[n - 1].column + 1) + ": malformed YAML (nothing can be read there)");
  }
  return docs;
}

// text with something in it besides blanks, comments and document markers
bool HasContent(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const size_t a = line.find_first_not_of(" \t\r");
    if (a == std::string::npos || line[a] == '#') continue;
    const std::string t = line.substr(a, line.find_last_not_of(" \t\r") + 1 - a);
    if (t != "---" && t != "...") return true;
  }
  return false;
}

}  // namespace

std::string Where(const std::string& file, const YAML::Mark& m) {
  if (m.is_null()) return file;
  return file + ":" + std::to_string(m.line + 1);
}

std::string Cut(const std::string& text) { return text.size() <= 80 ? text : text.substr(0, 77) + "..."; }

// (built by appending: GCC 12 warns falsely of overlapping copies in "'" + text)
std::string Quoted(const std::string& text) {
  std::string q = "'";
  q += text;
  q += '\'';
  return q;
}

std::string FormatNumber(double x) {
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);  // shortest text that reads back exactly
  std::string t(buf, ptr);
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";  // keep it a float for readers
  return t;
}

std::string Shown(const YAML::Node& n) {
  if (n.IsScalar()) return Quoted(Cut(n.Scalar()));
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  return "nothing";
}

namespace {
// Levenshtein distance, for "did you mean"
size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}
}  // namespace

std::string Suggest(const std::string& key, const std::set<std::string>& known) {
  std::string best;
  size_t best_d = 4;  // suggest only near misses
  for (const auto& k : known) {
    // the distance is at least the lengths' difference: a long key costs nothing
    if ((key.size() > k.size() ? key.size() - k.size() : k.size() - key.size()) >= best_d) continue;
    const size_t d = EditDistance(key, k);
    if (d < best_d) best_d = d, best = k;
  }
  return best.empty() ? "" : " (did you mean '" + best + "'?)";
}

YAML::Node ReadOneDocument(const std::string& path, const std::string& what, const std::string& one,
                           std::uintmax_t max_bytes) {
  std::error_code status_ec;
  const std::filesystem::file_status st = std::filesystem::status(path, status_ec);
  if (status_ec && status_ec != std::errc::no_such_file_or_directory)
    throw std::runtime_error(path + ": cannot read " + what + " (" + status_ec.message() + ")");
  if (!std::filesystem::exists(st)) throw std::runtime_error(path + ": " + what + " not found");
  // a FIFO or a device would block or never end
  if (!std::filesystem::is_regular_file(st)) throw std::runtime_error(path + ": not a regular file");
  std::error_code ec;
  const std::uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (ec) throw std::runtime_error(path + ": cannot read " + what + " (" + ec.message() + ")");
  if (bytes > max_bytes)
    throw std::runtime_error(path + ": " + std::to_string(bytes) + " bytes; a " + what + " is at most " +
                             std::to_string(max_bytes) + " bytes");
  std::ifstream f(path, std::ios::binary);
  std::stringstream text;
  if (!f || !(text << f.rdbuf())) {
    if (bytes > 0) throw std::runtime_error(path + ": cannot read " + what);
  }
  YAML::Node root;
  try {
    // a second document would be ignored: refused
    if (const int docs = CountDocuments(text.str(), path); docs > 1)
      throw std::runtime_error(path + ": more than one YAML document ('---'); " + one + " is one document");
    root = YAML::Load(text.str());
  } catch (const YAML::ParserException& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg);
  }
  if (root.IsNull()) {
    // an empty file (or comments only): an empty map; anything else that reads as nothing is refused
    if (HasContent(text.str())) throw std::runtime_error(path + ": malformed YAML (it reads as no value at all)");
    root = YAML::Node(YAML::NodeType::Map);
  }
  return root;
}

}  // namespace octsuture::yaml_file
