// glTF 2.0 (.gltf / .glb) scene loading per docs/scene-format.md.
#pragma once

#include <string>

#include "scenes/scene.h"

namespace wheelsight::scenes {

// Loads and validates a scene. Any malformed input throws core::InputError
// with one line "<file>: <element>: <rule broken>" (e.g.
// "s.gltf: accessors[3]: count 900 exceeds buffer view 12 bytes").
// Never crashes or hangs on arbitrary bytes.
Scene LoadScene(const std::string& path);

// sha256 of a file's bytes as lowercase hex; throws InputError if unreadable.
std::string Sha256OfFile(const std::string& path);

}  // namespace wheelsight::scenes
