// Reading a file a user names (core/user_file.h): a regular file whole; a missing file, a
// directory, a FIFO, a device and a file over the bound refused at once with the reason in words
// (issue 14, items 6 and 7: a FIFO blocked forever, /dev/zero read forever, a directory gave
// "basic_filebuf::underflow").
#include "pliant/core/user_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace pliant::core {
namespace {

namespace fs = std::filesystem;

class UserFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("pliant_user_file_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string Error(const std::string& path, std::size_t max_bytes = kMaxUserJsonBytes) {
    // A blocking open (FIFO) or an endless read (/dev/zero) would hang here: ctest's timeout
    // fails the test then.
    std::string text = "stale";
    const Status s = ReadUserFile(path, "scene file", max_bytes, &text);
    EXPECT_TRUE(text.empty()) << path;
    return s.ok() ? "ok" : s.message();
  }
  fs::path dir_;
};

TEST_F(UserFile, ARegularFileIsReadWholeBinarySafe) {
  const std::string path = (dir_ / "a.json").string();
  const std::string bytes = std::string("{\"a\": 1}\n") + std::string(1, '\0') + "\xff tail";
  std::ofstream(path, std::ios::binary) << bytes;
  std::string text;
  ASSERT_TRUE(ReadUserFile(path, "scene file", kMaxUserJsonBytes, &text).ok());
  EXPECT_EQ(text, bytes);
}

TEST_F(UserFile, MissingDirectoryFifoAndDeviceAreRefusedWithTheirKind) {
  const std::string missing = (dir_ / "missing.json").string();
  EXPECT_EQ(Error(missing), missing + ": cannot read the scene file (no such file)");
  EXPECT_EQ(Error(dir_.string()), dir_.string() + ": cannot read the scene file (a directory, not a file)");
  const std::string fifo = (dir_ / "fifo.json").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(Error(fifo), fifo + ": cannot read the scene file (a FIFO (named pipe), not a file)");
  EXPECT_EQ(Error("/dev/zero"), "/dev/zero: cannot read the scene file (a device, not a file)");
  EXPECT_EQ(Error("/dev/null"), "/dev/null: cannot read the scene file (a device, not a file)");
  EXPECT_EQ(Error(""), "cannot read the scene file (no path given)");
}

TEST_F(UserFile, AFileOverTheBoundIsRefused) {
  const std::string path = (dir_ / "big.json").string();
  std::ofstream(path, std::ios::binary) << std::string((1 << 20) + 1, ' ');
  EXPECT_EQ(Error(path, std::size_t{1} << 20), path + ": cannot read the scene file (larger than 1 MiB)");
  std::string text;
  EXPECT_TRUE(ReadUserFile(path, "scene file", std::size_t{2} << 20, &text).ok());
  EXPECT_EQ(text.size(), (std::size_t{1} << 20) + 1);
}

}  // namespace
}  // namespace pliant::core
