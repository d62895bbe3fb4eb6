#include "model/object_export.h"

#include <gtest/gtest.h>

#include "geometry/mesh.h"
#include "testing.h"
#include "util/files.h"

namespace defrecon {
namespace {

ObjectRecord Sheet() {
  ObjectRecord r;
  r.name = "poster";
  r.material = "paper";
  r.width_mm = 200;
  r.height_mm = 100;
  r.created_at = "2026-01-01T00:00:00Z";
  return r;
}

TEST(ObjectExport, ListLinesKeepTheirColumns) {
  const std::string header = ObjectListHeader(), line = ObjectListLine(Sheet(), 1234, 56);
  EXPECT_EQ(header.find("KIND"), line.find("developable"));
  EXPECT_EQ(header.find("SIZE"), line.find("200x100 mm"));
  EXPECT_EQ(header.find("DEFORMATION"), line.find("isometric"));
  ObjectRecord rubber = Sheet();
  rubber.deformation = {DeformationKind::kExtensible, 20.0};
  EXPECT_EQ(header.find("DEFORMATION"), ObjectListLine(rubber, 1, 1).find("extensible k=20"));
  // Counts are right-aligned under their titles.
  EXPECT_EQ(header.find("FEATURES") + 8, line.find("1234") + 4);
  EXPECT_EQ(header.find("VERTICES") + 8, line.find("56") + 2);
  ObjectRecord surface = Sheet();
  surface.width_mm.reset();
  surface.height_mm.reset();
  EXPECT_NE(ObjectListLine(surface, 0, 0).find(" - "), std::string::npos);
  surface.extent_mm = 300;
  EXPECT_NE(ObjectListLine(surface, 0, 0).find("extent 300 mm"), std::string::npos);
  // A long material is not cut.
  surface.material = std::string(600, 'm');
  EXPECT_NE(ObjectListLine(surface, 0, 0).find(surface.material + " "), std::string::npos);
}

TEST(ObjectExport, JsonHasTheRecordAndTheEntrysParts) {
  ObjectEntry e;
  e.record = Sheet();
  e.record.manifest = R"({"name": "poster"})";
  e.mesh = MakeGridMesh(200, 100, 50);
  const Json j = ObjectEntryJson(e);
  EXPECT_EQ(j["size_mm"], Json::array({200.0, 100.0}));
  EXPECT_EQ(j["vertices"], e.mesh.NumVertices());
  EXPECT_EQ(j["manifest"]["name"], "poster");
  EXPECT_EQ(j["face_metric"], "identity");
  EXPECT_FALSE(j.contains("texture"));
  EXPECT_FALSE(j.contains("extent_mm"));
}

TEST(ObjectExport, TexturedObjSpansTheSheetOrTheTexture) {
  testing::TempDir tmp;
  ObjectTexture texture;
  texture.format = "jpg";
  texture.width = 400;
  texture.height = 200;
  texture.px_per_mm = 4;
  texture.data = {'j', 'p', 'g'};
  const TriMesh mesh = MakeGridMesh(200, 100, 50);
  WriteTexturedObj(tmp.path(), "poster", mesh, Sheet(), texture);
  EXPECT_EQ(testing::FileBytes(tmp / "poster_texture.jpg"), "jpg");
  const std::string sheet = testing::FileBytes(tmp / "poster.obj");
  ObjectRecord no_size = Sheet();
  no_size.width_mm.reset();
  no_size.height_mm.reset();
  WriteTexturedObj(tmp.path(), "poster", mesh, no_size, texture);
  const std::string texture_size = testing::FileBytes(tmp / "poster.obj");
  WriteTexturedObj(tmp.path(), "bare", mesh, no_size, std::nullopt);
  EXPECT_FALSE(fs::exists(tmp / "bare_texture.jpg"));
  // The corner P = (200, 100) mm: the sheet's corner; twice the texture's 100 x 50 mm
  // (400 / 4 by 200 / 4 px); P itself without either.
  EXPECT_NE(sheet.find("vt 1 0\n"), std::string::npos);
  EXPECT_NE(texture_size.find("vt 2 -1\n"), std::string::npos);
  EXPECT_NE(testing::FileBytes(tmp / "bare.obj").find("vt 200 -99\n"), std::string::npos);
}

}  // namespace
}  // namespace defrecon
