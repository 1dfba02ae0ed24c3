// Optional interface of a sensor whose capture already renders the ground
// truth's exact view (its DepthCamera() at world_from_rig, glass seen, the
// truth's max_distance_m), so sensors::Simulate computes the truth from that
// render instead of ray-casting the same view a second time.
#pragma once

#include "core/frame.h"
#include "sensors/sensor.h"
#include "sim/raycaster.h"

namespace wheelsight::sensors {

class TruthViewSensor {
 public:
  virtual ~TruthViewSensor() = default;
  // Captures exactly what Sensor::Capture(context) returns (same bytes) into
  // *frame. Returns true when it also left in *view a render of
  // DepthCamera() at context.world_from_rig (bit-identical pose) made with
  // options for which sim::RenderServesGroundTruth holds; false (view
  // unspecified) when this frame's render is not the truth's view (lens
  // distortion, motion blur, glass see-through, another range).
  // Const and stateless like Capture: safe to call concurrently.
  virtual bool CaptureWithTruthView(const CaptureContext& context, core::Frame* frame,
                                    sim::RenderBuffers* view) const = 0;
};

}  // namespace wheelsight::sensors
