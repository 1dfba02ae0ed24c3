// libfreenect/fakenect PGM depth dumps: the input is frame.pgm.
#include "core/image_io.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  const std::string path = fuzz::WriteInput("depth.pgm", {reinterpret_cast<const char*>(data), size});
  return fuzz::RunAcceptingInputError([&] {
    const cv::Mat raw = core::ReadFakenectPgm(path);
    if (raw.type() != CV_16UC1) std::abort();
  });
}
