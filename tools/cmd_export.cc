// wheelsight export: a sequence's Kinect streams as a libfreenect fakenect
// recording (replay with Debian's `fakenect DIR program`).
#include <cstdio>
#include <memory>

#include "core/check.h"
#include "live/kinect_fakenect.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct ExportFlags {
  std::string sequence, format, out;
  bool no_accelerometer = false;
};

std::function<int()> Setup(CLI::App* app, const GlobalFlags* global) {
  auto flags = std::make_shared<ExportFlags>();
  app->add_option("--sequence", flags->sequence, "Sequence folder (with a raw/ stream)")->required();
  app->add_option("--format", flags->format, "Output format: fakenect")->required();
  app->add_option("--out", flags->out, "Output folder")->required();
  app->add_flag("--no-accelerometer", flags->no_accelerometer, "Do not write a-*.dump accelerometer records");
  return [flags, global]() {
    if (flags->format != "fakenect") core::ThrowInputError("--format", "unknown format '" + flags->format + "' (known: fakenect)");
    live::FakenectExportOptions options;
    options.accelerometer = !flags->no_accelerometer;
    const live::FakenectExportResult r = live::ExportFakenect(flags->sequence, flags->out, options);
    std::printf("fakenect recording %s: %d depth, %d rgb, %d accelerometer records\n", flags->out.c_str(),
                r.depth_frames, r.rgb_frames, r.accel_records);
    (void)global;
    return 0;
  };
}

const CommandRegistrar kRegistrar(Command{"export", "Export a sequence (fakenect recording for libfreenect)", Setup});

}  // namespace
}  // namespace wheelsight::tools
