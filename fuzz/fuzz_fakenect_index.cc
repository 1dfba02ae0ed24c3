// fakenect recordings (FAKENECT_PATH): part 0 is INDEX.txt, parts 1..3 the
// dumps d-1.0-1.pgm (depth), r-1.0-1.ppm (colour) and a-1.0-1.dump
// (accelerometer), so the index can list fuzzed dumps; the folder also holds
// valid dumps d-2.0-2.pgm, r-2.0-2.ppm and a-2.0-2.dump. The check throws
// live::LiveFault (one line naming the file) for a bad recording: that
// and InputError are the normal outcomes.
#include <libfreenect.h>

#include <string>

#include "fuzz/fuzz_util.h"
#include "live/freenect.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  static const bool dumps_written = [] {
    fuzz::WriteInput("rec/d-2.0-2.pgm", "P5 640 480 65535\n" + std::string(640 * 480 * 2, '\x01'));
    fuzz::WriteInput("rec/r-2.0-2.ppm", "P6 640 480 255\n" + std::string(640 * 480 * 3, '\x80'));
    fuzz::WriteInput("rec/a-2.0-2.dump", std::string(sizeof(freenect_raw_tilt_state), '\0'));
    return true;
  }();
  (void)dumps_written;
  const auto parts = fuzz::SplitParts(data, size, 4);
  fuzz::WriteParts(parts, {"rec/INDEX.txt", "rec/d-1.0-1.pgm", "rec/r-1.0-1.ppm", "rec/a-1.0-1.dump"});
  return fuzz::RunAcceptingInputError([&] {
    try {
      live::FreenectSource::CheckFakenectRecording((fuzz::WorkDir() / "rec").string());
    } catch (const live::LiveFault& e) {
      const std::string message = e.what();
      if (message.empty() || message.find('\n') != std::string::npos) {
        std::fprintf(stderr, "LiveFault message is not one line: '%s'\n", e.what());
        std::abort();
      }
    }
  });
}
