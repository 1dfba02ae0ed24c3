// Determinism (docs/hardening.md "Determinism rules"): the same
// scene, trajectory, sensor and seed give byte-identical sequences and
// metrics whatever the thread count. `wheelsight run` (simulate + detect +
// evaluate) runs with --threads 1 and --threads 2, each in its own working
// folder with the same relative --out, so even paths recorded in the
// outputs are the same. Every file must be byte-identical, except that the
// per-stage timings (timing_ms in frames.jsonl and metrics.json) are
// measurements of this run and are removed before comparing those two.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "tests/tools/cli_runner.h"

namespace wheelsight {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using testing::ReadFile;
using testing::TempDir;

// Runs the binary in `cwd`; returns the exit status, stderr in *err.
int RunIn(const fs::path& cwd, const std::string& args, std::string* err) {
  const fs::path err_path = cwd / "stderr.txt";
  const std::string command = "cd '" + cwd.string() + "' && " + std::string(WS_WHEELSIGHT_BIN) + " " + args +
                              " >/dev/null 2>'" + err_path.string() + "' </dev/null";
  const int status = std::system(command.c_str());
  *err = ReadFile(err_path);
  fs::remove(err_path);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Removes every "timing_ms" member, at any depth.
json WithoutTimings(json j) {
  if (j.is_object()) {
    j.erase("timing_ms");
    for (auto& [key, value] : j.items()) value = WithoutTimings(value);
  } else if (j.is_array()) {
    for (auto& value : j) value = WithoutTimings(value);
  }
  return j;
}

std::string JsonLinesWithoutTimings(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  while (std::getline(in, line)) {
    if (!line.empty()) out += WithoutTimings(json::parse(line)).dump() + "\n";
  }
  return out;
}

class Determinism : public ::testing::TestWithParam<const char*> {};

TEST_P(Determinism, OneAndTwoThreadsGiveByteIdenticalSequencesAndMetrics) {
  const std::string sensor = GetParam();
  TempDir dir("determinism_" + sensor);
  fs::create_directories(dir.path() / "t1");
  fs::create_directories(dir.path() / "t2");
  // The built-in drop-off corridor (built by `run` itself, deterministically), 2 frames.
  const std::string args = "run --sensor " + sensor + " --seed 7 --frames 2 --no-report --out out";
  std::string err;
  ASSERT_EQ(RunIn(dir.path() / "t1", "--threads 1 " + args, &err), 0) << err;
  ASSERT_EQ(RunIn(dir.path() / "t2", "--threads 2 " + args, &err), 0) << err;

  const fs::path a = dir.path() / "t1" / "out", b = dir.path() / "t2" / "out";
  std::set<std::string> files_a, files_b;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (e.is_regular_file()) files_a.insert(fs::relative(e.path(), a).string());
  }
  for (const auto& e : fs::recursive_directory_iterator(b)) {
    if (e.is_regular_file()) files_b.insert(fs::relative(e.path(), b).string());
  }
  ASSERT_EQ(files_a, files_b);
  // What a sequence and its scoring must contain, so the comparison covers them.
  for (const char* must : {"sequence/sequence.json", "sequence/depth.txt", "sequence/groundtruth.txt",
                           "detections/frames.jsonl", "detections/detections.json", "metrics.json"}) {
    EXPECT_TRUE(files_a.count(must)) << must;
  }
  int images = 0;
  for (const std::string& name : files_a) {
    const std::string bytes_a = ReadFile(a / name), bytes_b = ReadFile(b / name);
    ASSERT_FALSE(bytes_a.empty() && name != "detections/frames.jsonl") << name << " is empty";
    if (name == "metrics.json") {
      const json ma = json::parse(bytes_a), mb = json::parse(bytes_b);
      EXPECT_EQ(WithoutTimings(ma).dump(), WithoutTimings(mb).dump()) << name;
      EXPECT_NE(WithoutTimings(ma).dump(), ma.dump()) << "metrics.json has no timing_ms to remove: check the rule";
    } else if (name == "detections/frames.jsonl") {
      EXPECT_EQ(JsonLinesWithoutTimings(bytes_a), JsonLinesWithoutTimings(bytes_b)) << name;
    } else {
      EXPECT_TRUE(bytes_a == bytes_b) << name << " differs between --threads 1 and --threads 2";
    }
    images += fs::path(name).extension() == ".png";
  }
  EXPECT_GT(images, 4);
}

INSTANTIATE_TEST_SUITE_P(Sensors, Determinism, ::testing::Values("ideal", "kinect_v1", "bumblebee2"));

}  // namespace
}  // namespace wheelsight
