// glTF (JSON) scene loading: part 0 is scene.gltf, optional part 1 the
// external buffer "buffer.bin", optional part 2 the image "texture.png"
// (so external URIs are exercised, confined to the scene's folder).
#include "fuzz/fuzz_util.h"
#include "scenes/scene_loader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  const auto parts = fuzz::SplitParts(data, size, 3);
  fuzz::WriteParts(parts, {"scene.gltf", "buffer.bin", "texture.png"});
  return fuzz::RunAcceptingInputError([&] {
    const scenes::Scene scene = scenes::LoadScene((fuzz::WorkDir() / "scene.gltf").string());
    (void)scene.TriangleCount();
  });
}
