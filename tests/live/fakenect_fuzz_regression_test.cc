// Regression case found by fuzzing the fakenect recording check
// (fuzz/fuzz_fakenect_index; the input is the seed
// fuzz/corpus/fuzz_fakenect_index/regress_name_too_long).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "live/freenect.h"
#include "tests/tools/cli_runner.h"

namespace wheelsight {
namespace {

// crash-42fbed6a: an INDEX.txt line naming a file longer than NAME_MAX made
// std::filesystem::exists throw filesystem_error (ENAMETOOLONG), which
// escaped as an uncaught exception instead of a LiveFault.
TEST(LiveFakenectFuzzRegression, OverlongFileNameInIndexIsAFault) {
  testing::TempDir dir("live_fakenect_fuzz");
  const std::string name = "d-2.0-2.pg" + std::string(300, 'x');
  std::ofstream(dir / "INDEX.txt") << name << "\n";
  try {
    live::FreenectSource::CheckFakenectRecording(dir.path().string());
    ADD_FAILURE() << "accepted";
  } catch (const live::LiveFault& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("INDEX.txt line 1"), std::string::npos) << what;
    EXPECT_NE(what.find("cannot be read"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace wheelsight
