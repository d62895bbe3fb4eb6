// The report's small pieces: HTML text, plots, mesh scripts, the evaluation file.
#include "report/svg_plot.h"

#include <gtest/gtest.h>

#include <cstring>

#include "report/html.h"
#include "report/mesh_script.h"
#include "testing.h"
#include "util/files.h"

namespace defrecon {
namespace {

TEST(Html, EscapesTextAndEncodesUrls) {
  EXPECT_EQ(EscapeHtml("a<b & \"c\" 'd'>"), "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
  EXPECT_EQ(UrlPath(fs::path("photos") / "p 1+x.html"), "photos/p%201%2Bx.html");
  EXPECT_EQ(RelativeUrl("/a/out/report/photos", "/a/out/p1/overlay.png"), "../../p1/overlay.png");
  EXPECT_EQ(FormatDuration(850), "850 ms");
  EXPECT_EQ(FormatDuration(12345), "12.3 s");
  EXPECT_EQ(FormatDuration(245000), "4 min 05 s");
  EXPECT_EQ(FormatBytes(930), "930 B");
  EXPECT_EQ(FormatBytes(3100000), "3.1 MB");
}

TEST(SvgPlot, BarsScaleToTheLargestAndEscapeLabels) {
  EXPECT_EQ(SvgBarChart({}, "none"), "");
  const std::string svg = SvgBarChart({{"recognize", 300, "0.3 s"}, {"a<b", 150, "x"}}, "t");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_EQ(testing::CountOccurrences(svg, "<rect class=\"bar\""), 2u);
  EXPECT_NE(svg.find("width=\"300\""), std::string::npos) << svg;
  EXPECT_NE(svg.find("width=\"150\""), std::string::npos) << svg;
  EXPECT_NE(svg.find("a&lt;b"), std::string::npos);
  EXPECT_EQ(svg.find("a<b"), std::string::npos);
}

TEST(SvgPlot, ScatterTakesALogScaleOnlyOverAWideRangeAndMarksFlaggedPoints) {
  EXPECT_EQ(SvgScatterPlot({}, {"x", true}, {"y", false}, "t", "doubtful"), "");
  const std::vector<ScatterPoint> wide = {{12, 0.5, "a", "p.html#a", false},
                                          {1500, 2.5, "b", "", true}};
  const std::string log =
      SvgScatterPlot(wide, {"inliers", true}, {"error", false}, "t", "doubtful");
  EXPECT_NE(log.find("inliers (log scale)"), std::string::npos);
  EXPECT_EQ(testing::CountOccurrences(log, "class=\"point flagged\""),
            2u);  // the point and the legend
  EXPECT_EQ(testing::CountOccurrences(log, "<a href=\"p.html#a\">"), 1u);
  EXPECT_NE(log.find(">doubtful<"), std::string::npos);
  const std::vector<ScatterPoint> narrow = {{100, 1, "a", "", false}, {300, 2, "b", "", false}};
  const std::string linear = SvgScatterPlot(narrow, {"inliers", true}, {"error", false}, "t", "d");
  EXPECT_EQ(linear.find("log scale"), std::string::npos);
  EXPECT_EQ(linear.find("flagged"), std::string::npos);
  EXPECT_NE(linear.find(">300<"), std::string::npos) << linear;  // a round tick at the end
  const std::vector<ScatterPoint> confidences = {{100, 0.2, "a", "", false},
                                                 {300, 0.3, "b", "", false}};
  const std::string unit =
      SvgScatterPlot(confidences, {"inliers"}, {"confidence", false, 1.0}, "t", "d");
  EXPECT_NE(unit.find(">1<"), std::string::npos) << unit;  // [0, 1] whatever the values
  EXPECT_EQ(unit.find(">0.3<"), std::string::npos) << unit;
}

// Decodes what Base64 encodes (for the test only).
std::vector<unsigned char> Unbase64(const std::string& text) {
  const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::vector<unsigned char> out;
  uint32_t bits = 0;
  int count = 0;
  for (const char c : text) {
    if (c == '=') break;
    bits = (bits << 6) | static_cast<uint32_t>(alphabet.find(c));
    count += 6;
    if (count >= 8) {
      count -= 8;
      out.push_back(static_cast<unsigned char>((bits >> count) & 0xff));
    }
  }
  return out;
}

std::string Field(const std::string& script, const std::string& name) {
  const size_t start = script.find(name + ": \"") + name.size() + 3;
  return script.substr(start, script.find('"', start) - start);
}

TEST(MeshScript, EncodesPositionsIndicesAndQuality) {
  EXPECT_EQ(Base64("", 0), "");
  EXPECT_EQ(Base64("f", 1), "Zg==");
  EXPECT_EQ(Base64("fo", 2), "Zm8=");
  EXPECT_EQ(Base64("foobar", 6), "Zm9vYmFy");
  TriMesh mesh = MakeGridMesh(20, 10, 10);
  std::string script = MeshScript("poster", mesh);
  EXPECT_EQ(script.rfind("(window.DEFRECON_MESHES = window.DEFRECON_MESHES || {})[\"poster\"]", 0),
            0u);
  EXPECT_NE(script.find("quality: null"), std::string::npos);
  EXPECT_NE(script.find("index_bytes: 2"), std::string::npos);
  const std::vector<unsigned char> positions = Unbase64(Field(script, "positions"));
  ASSERT_EQ(positions.size(), mesh.NumVertices() * 12);
  float last[3];
  std::memcpy(last, positions.data() + positions.size() - 12, 12);
  EXPECT_EQ(last[0], mesh.vertices.back().x());
  EXPECT_EQ(last[1], mesh.vertices.back().y());
  const std::vector<unsigned char> indices = Unbase64(Field(script, "indices"));
  ASSERT_EQ(indices.size(), mesh.NumFaces() * 6);
  uint16_t first;
  std::memcpy(&first, indices.data() + 2, 2);
  EXPECT_EQ(first, mesh.faces[0][1]);
  for (size_t i = 0; i < mesh.NumVertices(); ++i) mesh.quality.push_back(i == 0 ? 1.0f : 0.5f);
  script = MeshScript("poster", mesh);
  const std::vector<unsigned char> quality = Unbase64(Field(script, "quality"));
  ASSERT_EQ(quality.size(), mesh.NumVertices());
  EXPECT_EQ(quality[0], 255);
  EXPECT_EQ(quality[1], 128);
}

}  // namespace
}  // namespace defrecon
