#include "geometry/mesh_io.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

TEST(Ply, RoundTrips) {
  testing::TempDir dir;
  const TriMesh mesh = MakeGridMesh(30, 20, 10);
  WritePly(dir / "m.ply", mesh);
  const TriMesh back = ReadPly(dir / "m.ply");
  EXPECT_EQ(back.vertices, mesh.vertices);
  EXPECT_EQ(back.uv, mesh.uv);
  EXPECT_EQ(back.faces, mesh.faces);
  EXPECT_TRUE(back.quality.empty());
}

TEST(Ply, QualityRoundTrips) {
  testing::TempDir dir;
  TriMesh mesh = MakeGridMesh(30, 20, 10);
  for (size_t i = 0; i < mesh.NumVertices(); ++i) mesh.quality.push_back(0.125f * (i % 8));
  WritePly(dir / "m.ply", mesh);
  EXPECT_NE(ReadFile(dir / "m.ply").find("property float quality"), std::string::npos);
  const TriMesh back = ReadPly(dir / "m.ply");
  EXPECT_EQ(back.quality, mesh.quality);
  EXPECT_EQ(back.vertices, mesh.vertices);
}

// fuzz_ply: a list count of -1 (or 1e12) became the size of a std::vector ("cannot create
// std::vector larger than max_size()"), an index of 1e300 an int (undefined behaviour), and an
// element count of -1 a loop of 2^64 items. Refused naming the file and the element.
TEST(Ply, CountsAndIndicesBeyondTheFileAreRefused) {
  testing::TempDir dir;
  const auto ply = [](const std::string& vertices, const std::string& faces,
                      const std::string& body) {
    return "ply\nformat ascii 1.0\nelement vertex " + vertices +
           "\nproperty float x\nproperty float y\nproperty float z\nelement face " + faces +
           "\nproperty list uchar int vertex_indices\nend_header\n" + body;
  };
  const std::string points = "0 0 0\n1 0 0\n0 1 0\n";
  for (const auto& [text, what] : std::vector<std::pair<std::string, std::string>>{
           {ply("3", "1", points + "-1 0 1 2\n"), "face.vertex_indices: list of"},
           {ply("3", "1", points + "1e12 0 1 2\n"), "face.vertex_indices: list of"},
           {ply("3", "1", points + "3 0 1 1e300\n"), "face: vertex index out of range"},
           {ply("3", "1", points + "3 0 1 -2\n"), "face: vertex index out of range"},
           {ply("-1", "0", points), "element vertex: count 18446744073709551615"},
           {ply("3", "1", "0 0 0\n1 1e39 0\n0 1 0\n3 0 1 2\n"), "vertex[1].y: is"},
           {ply("3", "1", "0 0 0\n1 0 0\n0 1 1e300\n3 0 1 2\n"), "vertex[2].z: is"}}) {
    WriteFileAtomic(dir / "bad.ply", text);
    testing::ExpectError([&] { ReadPly(dir / "bad.ply"); }, "bad.ply: " + what);
  }
  WriteFileAtomic(dir / "good.ply", ply("3", "1", points + "3 0 1 2\n"));
  EXPECT_EQ(ReadPly(dir / "good.ply").faces.size(), 1u);
}

}  // namespace
}  // namespace defrecon
