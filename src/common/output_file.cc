#include "octsuture/output_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <streambuf>
#include <vector>

namespace octsuture {

// A plain buffer over a file descriptor: the standard file streams lose
// the reason a write failed (a full disk, a file-size limit); this keeps it.
class OutputFile::Buffer : public std::streambuf {
 public:
  explicit Buffer(int fd) : fd_(fd), data_(1 << 16) { setp(data_.data(), data_.data() + data_.size()); }
  ~Buffer() override {
    if (fd_ >= 0) ::close(fd_);
  }
  int error() const { return err_; }
  // closes without writing out what is buffered (a row cut short)
  void Abandon() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    setp(data_.data(), data_.data() + data_.size());
  }
  // writes out what is buffered; false (and error() set) when the system refuses
  bool Drain() {
    const char* p = pbase();
    while (p < pptr()) {
      const ssize_t n = ::write(fd_, p, static_cast<size_t>(pptr() - p));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        err_ = n < 0 ? errno : EIO;
        setp(data_.data(), data_.data() + data_.size());
        return false;
      }
      p += n;
    }
    setp(data_.data(), data_.data() + data_.size());
    return true;
  }
  // to disk, and closed; false (and error() set) on failure
  bool Close() {
    bool ok = err_ == 0 && Drain() && ::fsync(fd_) == 0;
    if (!ok && err_ == 0) err_ = errno;
    if (::close(fd_) != 0 && ok) ok = false, err_ = errno;
    fd_ = -1;
    return ok;
  }

 protected:
  int_type overflow(int_type c) override {
    if (err_ != 0 || !Drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return err_ == 0 && Drain() ? 0 : -1; }

 private:
  int fd_;
  std::vector<char> data_;
  int err_ = 0;
};

OutputFile::OutputFile(std::string path)
    : path_(std::move(path)), temp_(path_ + ".partial"), out_(nullptr) {
  const int fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    committed_ = true;  // nothing was made
    throw std::runtime_error("cannot create " + path_ + ": " + std::strerror(errno));
  }
  buf_ = std::make_unique<Buffer>(fd);
  out_.rdbuf(buf_.get());
}

OutputFile::~OutputFile() {
  if (committed_) return;
  // a file whose rows were flushed keeps them under its temporary name (a
  // study stopped by an error loses no finished trial); any other is removed
  buf_->Abandon();
  buf_.reset();
  if (!flushed_) std::remove(temp_.c_str());
}

void OutputFile::Fail(const std::string& what, int err) {
  buf_->Abandon();
  buf_.reset();
  if (!flushed_) std::remove(temp_.c_str());
  committed_ = true;  // nothing left to clean up
  throw std::runtime_error(what + " " + path_ + ": " + (err != 0 ? std::strerror(err) : "the write did not complete") +
                           (flushed_ ? " (what was written before stays in " + temp_ + ")" : ""));
}

void OutputFile::Flush() {
  out_.flush();
  if (!out_ || buf_->error() != 0) Fail("cannot write", buf_->error());
  flushed_ = true;
}

void OutputFile::Commit() {
  if (committed_) return;
  out_.flush();
  if (!out_ || buf_->error() != 0) Fail("cannot write", buf_->error());
  if (!buf_->Close()) Fail("cannot write", buf_->error());
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) Fail("cannot rename into place", errno);
  committed_ = true;
}

void WriteFileAtomically(const std::string& path, const std::string& content) {
  OutputFile f(path);
  f.stream().write(content.data(), static_cast<std::streamsize>(content.size()));
  f.Commit();
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string q = "\"";
  for (char c : text) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace octsuture
