// Binary glTF (GLB) scene loading: the input is scene.glb.
#include "fuzz/fuzz_util.h"
#include "scenes/scene_loader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  const std::string path = fuzz::WriteInput("scene.glb", {reinterpret_cast<const char*>(data), size});
  return fuzz::RunAcceptingInputError([&] {
    const scenes::Scene scene = scenes::LoadScene(path);
    (void)scene.TriangleCount();
  });
}
