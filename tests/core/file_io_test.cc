#include "core/file_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <unistd.h>

#include "core/check.h"

namespace wheelsight::core {
namespace {
namespace fs = std::filesystem;

fs::path ScratchDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("ws_file_io_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

TEST(FileIo, WritesCreatesParentsAndReadsBackByteExact) {
  const fs::path dir = ScratchDir("roundtrip");
  const std::string path = (dir / "a" / "b.txt").string();
  const std::string text = std::string("line 1\nline\0 2\n", 15) + std::string(100000, 'x');
  WriteTextFileAtomic(path, text);
  EXPECT_EQ(ReadTextFile(path), text);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  WriteTextFileAtomic(path, "second");
  EXPECT_EQ(ReadTextFile(path), "second");
  fs::remove_all(dir);
}

TEST(FileIo, MissingFileNamesThePath) {
  const std::string path = (ScratchDir("missing") / "nope.json").string();
  try {
    ReadTextFile(path);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(FileIo, FailedRenameKeepsNothingHalfWritten) {
  // The target is a non-empty folder: the rename fails, the error names the
  // path, and no temporary file is left behind.
  const fs::path dir = ScratchDir("rename");
  const fs::path target = dir / "metrics.json";
  fs::create_directories(target / "inside");
  try {
    WriteTextFileAtomic(target.string(), "{}");
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(target.string()), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_directory(target));
  EXPECT_FALSE(fs::exists(target.string() + ".tmp"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wheelsight::core
