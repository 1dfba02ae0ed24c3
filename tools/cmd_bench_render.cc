// wheelsight bench render: throughput of the full renderer (all buffers and
// shading) against a bare rtcIntersect1 loop over the same primary rays, on
// the same threads (TBB default arena), in the same run.
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "core/check.h"
#include "scenes/scene_loader.h"
#include "sim/ground_truth.h"
#include "sim/raycaster.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct BenchRenderFlags {
  std::string scene;
  int frames = 20;
  bool json = false;
};

// 1 m above the floor at the centre of the scene's bounds, looking along its
// longest horizontal axis (towards -Z or +X), pitched down 20 degrees.
core::Rigid3d BenchPose(const sim::RayCaster& caster) {
  const Eigen::Vector3f lo = caster.scene().BoundsMin(), hi = caster.scene().BoundsMax();
  const Eigen::Vector3f mid = 0.5f * (lo + hi);
  double floor_y = sim::FloorHeightAt(caster, mid.x(), mid.z(), hi.y() + 1.0);
  if (floor_y == 0.0) floor_y = std::max(0.0f, lo.y());
  const double yaw_deg = (hi.x() - lo.x()) > (hi.z() - lo.z()) ? -90.0 : 0.0;  // -90: towards +X
  const double yaw = yaw_deg * M_PI / 180.0, pitch = -20.0 * M_PI / 180.0;
  core::Rigid3d pose = core::Rigid3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                  core::GltfFromOpenCvRotation() *
                  Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(mid.x(), floor_y + 1.0, mid.z());
  return pose;
}

int Run(const BenchRenderFlags& flags, const GlobalFlags& global) {
  if (flags.frames < 1) core::ThrowInputError("--frames", "must be at least 1");
  const scenes::Scene scene = scenes::LoadScene(flags.scene);
  const sim::RayCaster caster(scene);
  const core::PinholeCamera camera;  // 640x480, fx = fy = 525, principal point at the centre
  const core::Rigid3d pose = BenchPose(caster);
  const sim::RenderOptions options;  // full render: every buffer plus Lambert shading

  using Clock = std::chrono::steady_clock;
  // Warm up both (ray grid cache, page faults), then alternate frames so
  // load from other processes hits both measurements alike.
  // The renderer runs as a sequence loop does, reusing its buffers; the
  // figure with freshly allocated buffers every frame is reported too.
  sim::RenderBuffers buffers;
  caster.Render(camera, pose, options, &buffers);
  const int64_t hits = caster.BareIntersectLoop(camera, pose);
  double render_s = 0.0, fresh_s = 0.0, bare_s = 0.0;
  for (int frame = 0; frame < flags.frames; ++frame) {
    const auto t0 = Clock::now();
    caster.Render(camera, pose, options, &buffers);
    const auto t1 = Clock::now();
    const int64_t frame_hits = caster.BareIntersectLoop(camera, pose);
    const auto t2 = Clock::now();
    const sim::RenderBuffers fresh = caster.Render(camera, pose, options);
    const auto t3 = Clock::now();
    if (frame_hits != hits) throw std::runtime_error("bench render: the bare loop's hit count changed between frames");
    render_s += std::chrono::duration<double>(t1 - t0).count();
    bare_s += std::chrono::duration<double>(t2 - t1).count();
    fresh_s += std::chrono::duration<double>(t3 - t2).count();
  }
  const double rays = static_cast<double>(camera.width) * camera.height * flags.frames;
  const double render_mrays = rays / render_s / 1e6;
  const double bare_mrays = rays / bare_s / 1e6;
  const double fresh_mrays = rays / fresh_s / 1e6;
  const int threads = tbb::this_task_arena::max_concurrency();
  if (flags.json) {
    nlohmann::json j = {{"mrays_per_s", render_mrays},
                        {"raw_embree_mrays_per_s", bare_mrays},
                        {"mrays_per_s_fresh_buffers", fresh_mrays},
                        {"ratio", render_mrays / bare_mrays},
                        {"width", camera.width},
                        {"height", camera.height},
                        {"frames", flags.frames},
                        {"threads", threads},
                        {"hit_fraction", static_cast<double>(hits) / (camera.width * camera.height)},
                        {"triangles", scene.TriangleCount()}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    if (!global.quiet) {
      std::printf("scene %s: %zu triangles, %dx%d, %d frames, %d threads, %.1f%% of rays hit\n", flags.scene.c_str(),
                  scene.TriangleCount(), camera.width, camera.height, flags.frames, threads,
                  100.0 * hits / (camera.width * camera.height));
    }
    std::printf("render %.2f Mrays/s (%.2f with fresh buffers), bare rtcIntersect1 %.2f Mrays/s, ratio %.2f\n",
                render_mrays, fresh_mrays, bare_mrays, render_mrays / bare_mrays);
  }
  return 0;
}

CommandRegistrar bench_render_registrar(Command{
    "bench render", "Ray-caster throughput: full render vs a bare rtcIntersect1 loop (Mrays/s)",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<BenchRenderFlags>();
      app->add_option("--scene", flags->scene, "Scene (.gltf/.glb)")->required();
      app->add_option("--frames", flags->frames, "Frames of each (default 20)");
      app->add_flag("--json", flags->json, "Print JSON");
      return [flags, global] { return Run(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
