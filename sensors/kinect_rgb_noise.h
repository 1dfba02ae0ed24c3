// Photon and read noise of the Kinect's RGB image, one BGR row in place:
// value + sigma[value] n, n ~ N(0, 1) from NormalTable::Four(key, v width + u)
// (channel c uses the c-th of the four), clamped to [0, 255] and rounded. A
// scalar reference and an AVX2 path (24 channels at a time, the same IEEE
// operations, no FMA) chosen at run time; tests compare them bit for bit.
#pragma once

#include <cstdint>

#include "sensors/kinect_random.h"

namespace wheelsight::sensors {

// sigma: 256 entries, the noise sigma of each 8-bit value.
void AddRgbNoiseRow(uint8_t* row, int width, int v, uint64_t key, const NormalTable& normals, const float* sigma,
                    bool use_avx2);

}  // namespace wheelsight::sensors
