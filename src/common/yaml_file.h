// Reading YAML input files (scenarios, campaigns): one document, bounded in
// size, and the pieces of the errors that name what and where.
#pragma once

#include <cstdint>
#include <set>
#include <string>

#include <yaml-cpp/yaml.h>

namespace octsuture::yaml_file {

// The one YAML document of a file. Refused, naming the path: a file that is
// missing, not a regular file (a FIFO would block), longer than max_bytes,
// of more than one document, malformed, or reading as no value at all; a
// file of comments only is an empty map. what: "scenario file"; one: "a
// scenario" (as in "a scenario is one document").
YAML::Node ReadOneDocument(const std::string& path, const std::string& what, const std::string& one,
                           std::uintmax_t max_bytes);

// "file:line" (the file alone without a mark)
std::string Where(const std::string& file, const YAML::Mark& m);
// text from a file as an error message shows it: at most 80 characters
std::string Cut(const std::string& text);
// 'text'
std::string Quoted(const std::string& text);
// a node as an error shows it: its text cut, or "a list", "a map", "nothing"
std::string Shown(const YAML::Node& n);
// a number as YAML text that reads back to the same double (the shortest
// such; a float for readers: "2.0", not "2")
std::string FormatNumber(double x);
// " (did you mean 'k'?)" for a near miss among known, else ""
std::string Suggest(const std::string& key, const std::set<std::string>& known);

}  // namespace octsuture::yaml_file
