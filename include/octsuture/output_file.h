// Files the tool writes: each written under a temporary name beside its
// final one ("NAME.partial") and renamed into place only when every write
// and the close have succeeded, so that a full disk, a killed process or an
// exception never leaves a truncated result under the final name.  Every
// failure throws std::runtime_error naming the file and the system's reason.
#pragma once

#include <memory>
#include <ostream>
#include <string>

namespace octsuture {

class OutputFile {
 public:
  explicit OutputFile(std::string path);  // bytes as written (POSIX has no text mode)
  // not committed: the temporary file is removed, unless Flush has pushed
  // rows out to it (those stay there, under NAME.partial)
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  std::ostream& stream() { return out_; }
  template <class T>
  OutputFile& operator<<(const T& v) {
    out_ << v;
    return *this;
  }
  // pushes what is written so far to the temporary file (a long study's rows
  // become visible there as they come) and checks it
  void Flush();
  // flushes, closes, checks and renames into place
  void Commit();
  const std::string& path() const { return path_; }

 private:
  class Buffer;  // a file descriptor's buffer that keeps the failing write's errno
  [[noreturn]] void Fail(const std::string& what, int err);
  std::string path_, temp_;
  std::unique_ptr<Buffer> buf_;
  std::ostream out_;
  bool committed_ = false;
  bool flushed_ = false;  // rows were pushed out: kept under the temporary name if never committed
};

// the whole content at once, through an OutputFile
void WriteFileAtomically(const std::string& path, const std::string& content);

// one CSV field: as it is, or quoted (RFC 4180) when it holds a comma, a quote or a line break
std::string CsvField(const std::string& text);

}  // namespace octsuture
