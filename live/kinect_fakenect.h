// Export of a sequence's Kinect streams as a libfreenect "fakenect"
// recording, replayable by Debian's `fakenect DIR program`:
//   INDEX.txt                 one file name per line, in time order
//   a-<t>-<ticks>.dump        freenect_raw_tilt_state (accelerometer), optional
//   d-<t>-<ticks>.pgm         "P5 640 480 65535\n" + little-endian uint16 raw 11-bit disparity
//   r-<t>-<ticks>.ppm         "P6 640 480 255\n" + RGB24
// <t> is the frame time in seconds (%f, fakenect paces playback by it),
// <ticks> the device's 60 MHz timestamp (uint32, wraps), as fakenect-record writes them.
#pragma once

#include <string>

namespace wheelsight::live {

struct FakenectExportOptions {
  // Write a-*.dump records from the sequence's gravity direction.
  bool accelerometer = true;
};

struct FakenectExportResult {
  int depth_frames = 0;
  int rgb_frames = 0;
  int accel_records = 0;
};

// Reads the wheelsight sequence at `sequence_dir` (it must have a raw/
// stream of 640x480 11-bit disparity) and writes the recording into
// `out_dir` (created; INDEX.txt written last, via a temporary file, so an
// interrupted export is never mistaken for a complete one). Throws
// core::InputError naming the sequence or file on anything unusable.
FakenectExportResult ExportFakenect(const std::string& sequence_dir, const std::string& out_dir,
                                    const FakenectExportOptions& options = {});

// Counts per g of the Kinect's KXSD9 accelerometer (libfreenect's
// FREENECT_COUNTS_PER_G).
inline constexpr double kFakenectCountsPerG = 819.0;

}  // namespace wheelsight::live
