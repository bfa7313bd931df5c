// Files written under a temporary name and renamed into place.
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "octsuture/output_file.h"

namespace octsuture {
namespace {

struct OutputFiles : ::testing::Test {
  std::filesystem::path dir = std::filesystem::temp_directory_path() / ("octsuture_output_test_" + std::to_string(::getpid()));
  void SetUp() override { std::filesystem::create_directories(dir); }
  void TearDown() override { std::filesystem::remove_all(dir); }
  std::string Read(const std::filesystem::path& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
};

TEST_F(OutputFiles, AppearOnlyWhenCommitted) {
  const std::string path = (dir / "a.csv").string();
  {
    OutputFile f(path);
    f << "x,y\n1,2\n";
    EXPECT_FALSE(std::filesystem::exists(path));
    f.Commit();
  }
  EXPECT_EQ(Read(path), "x,y\n1,2\n");
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
}

TEST_F(OutputFiles, AnAbandonedFileLeavesNothingOrItsFlushedRows) {
  const std::string whole = (dir / "whole.json").string(), rows = (dir / "rows.csv").string();
  {
    OutputFile f(whole);
    f << "{\"half\": ";
  }  // an exception on the way: no file of either name
  EXPECT_FALSE(std::filesystem::exists(whole));
  EXPECT_FALSE(std::filesystem::exists(whole + ".partial"));
  {
    OutputFile f(rows);
    f << "trial,ok\n0,1\n";
    f.Flush();
    f << "1,";  // a row cut short by the error
  }  // the finished rows are kept under the temporary name, never under the final one
  EXPECT_FALSE(std::filesystem::exists(rows));
  EXPECT_EQ(Read(rows + ".partial"), "trial,ok\n0,1\n");
}

TEST_F(OutputFiles, AFailedWriteNamesTheFileAndTheReason) {
  // a file-size limit (with SIGXFSZ ignored: the write fails with EFBIG, as on a full disk)
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  auto* previous = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const std::string path = (dir / "big.csv").string();
  std::string message;
  try {
    WriteFileAtomically(path, std::string(1 << 20, 'x'));
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, previous);
  EXPECT_NE(message.find("cannot write " + path), std::string::npos) << message;
  EXPECT_NE(message.find("File too large"), std::string::npos) << message;
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  // and a folder that does not exist is named
  try {
    OutputFile f((dir / "no" / "such.csv").string());
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot create " + (dir / "no" / "such.csv").string()), std::string::npos) << e.what();
  }
}

// RFC 4180: a field with a comma, a quote or a line break is quoted, its
// quotes doubled; any other is written as it is.
TEST(CsvField, QuotesOnlyWhatNeedsQuoting) {
  EXPECT_EQ(CsvField("plain text; 1.5 mm"), "plain text; 1.5 mm");
  EXPECT_EQ(CsvField(""), "");
  EXPECT_EQ(CsvField("a,b"), "\"a,b\"");
  EXPECT_EQ(CsvField("say \"stop\""), "\"say \"\"stop\"\"\"");
  EXPECT_EQ(CsvField("two\nlines"), "\"two\nlines\"");
  EXPECT_EQ(CsvField("cr\r"), "\"cr\r\"");
}

}  // namespace
}  // namespace octsuture
