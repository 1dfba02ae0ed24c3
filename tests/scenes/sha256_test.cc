#include "scenes/sha256.h"

#include <gtest/gtest.h>

#include <string>

#include "core/check.h"
#include "scenes/scene_loader.h"
#include "tests/scenes/gltf_test_util.h"

namespace wheelsight::scenes {
namespace {

std::string HashOf(const std::string& text) { return Sha256Hex(text.data(), text.size()); }

// FIPS 180-4 / NIST CSRC example vectors.
TEST(Sha256, KnownVectors) {
  EXPECT_EQ(HashOf(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(HashOf("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(HashOf("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(HashOf("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqrlmnopqrs"
                   "mnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(HashOf(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, PaddingBoundaries) {
  // 55, 56 and 64 bytes straddle the one/two-block padding boundary.
  EXPECT_EQ(HashOf(std::string(55, 'a')), "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318");
  EXPECT_EQ(HashOf(std::string(56, 'a')), "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a");
  EXPECT_EQ(HashOf(std::string(64, 'a')), "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb");
}

TEST(Sha256, IncrementalEqualsOneShot) {
  std::string text;
  for (int i = 0; i < 1000; ++i) text += char('a' + i * 7 % 26);
  for (size_t split : {0, 1, 63, 64, 65, 127, 500, 999}) {
    Sha256 sha;
    sha.Update(text.data(), split);
    sha.Update(text.data() + split, text.size() - split);
    EXPECT_EQ(sha.FinishHex(), HashOf(text)) << "split " << split;
  }
}

TEST(Sha256, OfFileMatchesBytesAndLoadSceneRecordsIt) {
  testing::TempDir dir;
  const std::string text = testing::MinimalTriangle().Text();
  const std::string path = dir.Write("s.gltf", text);
  EXPECT_EQ(Sha256OfFile(path), HashOf(text));
  const Scene scene = LoadScene(path);
  EXPECT_EQ(scene.sha256, HashOf(text));
  EXPECT_EQ(scene.path, path);
  EXPECT_THROW(Sha256OfFile((dir.path() / "missing").string()), core::InputError);
}

}  // namespace
}  // namespace wheelsight::scenes
