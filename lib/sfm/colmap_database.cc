#include "sfm/colmap_database.h"

#include <cstring>
#include <map>

#include "objectdb/sqlite.h"
#include "util/error.h"

namespace defrecon {
namespace {

// COLMAP 3.8's schema (src/base/database.cc), so its matcher and mapper take the file as
// their own.
constexpr const char* kColmapSchema = R"sql(
CREATE TABLE IF NOT EXISTS cameras (
  camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, model INTEGER NOT NULL,
  width INTEGER NOT NULL, height INTEGER NOT NULL, params BLOB,
  prior_focal_length INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS images (
  image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, name TEXT NOT NULL UNIQUE,
  camera_id INTEGER NOT NULL, prior_qw REAL, prior_qx REAL, prior_qy REAL, prior_qz REAL,
  prior_tx REAL, prior_ty REAL, prior_tz REAL,
  CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647),
  FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));
CREATE TABLE IF NOT EXISTS keypoints (
  image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
  data BLOB, FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS descriptors (
  image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
  data BLOB, FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS matches (
  pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
  data BLOB);
CREATE TABLE IF NOT EXISTS two_view_geometries (
  pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
  data BLOB, config INTEGER NOT NULL, F BLOB, E BLOB, H BLOB, qvec BLOB, tvec BLOB);
CREATE UNIQUE INDEX IF NOT EXISTS index_name ON images(name);
)sql";

struct ModelInfo {
  const char* name;
  int id;
  size_t num_params;
};
constexpr ModelInfo kModels[] = {{"SIMPLE_PINHOLE", 0, 3},
                                 {"PINHOLE", 1, 4},
                                 {"SIMPLE_RADIAL", 2, 4},
                                 {"RADIAL", 3, 5},
                                 {"OPENCV", 4, 8}};

template <typename T>
std::vector<T> BlobAs(const std::vector<unsigned char>& blob, size_t count,
                      const std::string& where) {
  if (blob.size() != count * sizeof(T))
    Fail(where, "",
         "blob of " + std::to_string(blob.size()) + " bytes, expected " +
             std::to_string(count * sizeof(T)));
  std::vector<T> out(count);
  if (count) std::memcpy(out.data(), blob.data(), blob.size());
  return out;
}

}  // namespace

int ColmapModelId(const std::string& model, size_t* num_params, const std::string& where) {
  std::string known;
  for (const ModelInfo& m : kModels) {
    if (model == m.name) {
      if (num_params) *num_params = m.num_params;
      return m.id;
    }
    known += std::string(known.empty() ? "" : ", ") + m.name;
  }
  Fail(where, "camera.model", "\"" + model + "\" is not one of " + known);
}

void WriteColmapDatabase(const std::filesystem::path& path,
                         const std::vector<ColmapCamera>& cameras,
                         const std::vector<ColmapView>& views,
                         const std::vector<ViewPairMatches>& matches) {
  const std::string where = path.string();
  if (std::filesystem::exists(path)) Fail(where, "", "already exists");
  SqliteConnection db(where, false);
  db.Exec(kColmapSchema);
  SqliteTransaction transaction(db);
  SqliteStatement camera_insert(
      db,
      "INSERT INTO cameras(camera_id, model, width, height, params, prior_focal_length) "
      "VALUES (?, ?, ?, ?, ?, ?)");
  for (size_t i = 0; i < cameras.size(); ++i) {
    const ColmapCamera& c = cameras[i];
    size_t num_params = 0;
    const int id = ColmapModelId(c.model, &num_params, where);
    if (c.params.size() != num_params)
      Fail(where, "camera.params",
           c.model + " takes " + std::to_string(num_params) + " parameters, got " +
               std::to_string(c.params.size()));
    camera_insert.Bind(1, static_cast<int64_t>(i + 1))
        .Bind(2, static_cast<int64_t>(id))
        .Bind(3, static_cast<int64_t>(c.width))
        .Bind(4, static_cast<int64_t>(c.height))
        .BindBlob(5, c.params.data(), c.params.size() * sizeof(double))
        .Bind(6, static_cast<int64_t>(c.prior_focal_length ? 1 : 0))
        .Run();
    camera_insert.Reset();
  }
  SqliteStatement image_insert(db,
                               "INSERT INTO images(image_id, name, camera_id) VALUES (?, ?, ?)");
  SqliteStatement keypoint_insert(
      db, "INSERT INTO keypoints(image_id, rows, cols, data) VALUES (?, ?, 4, ?)");
  SqliteStatement descriptor_insert(
      db, "INSERT INTO descriptors(image_id, rows, cols, data) VALUES (?, ?, 128, ?)");
  for (size_t i = 0; i < views.size(); ++i) {
    const ColmapView& v = views[i];
    if (v.camera < 0 || v.camera >= static_cast<int>(cameras.size()))
      Fail(where, v.name, "camera index out of range");
    const auto image_id = static_cast<int64_t>(i + 1);
    image_insert.Bind(1, image_id)
        .Bind(2, v.name)
        .Bind(3, static_cast<int64_t>(v.camera + 1))
        .Run();
    image_insert.Reset();
    std::vector<float> keypoints;
    keypoints.reserve(4 * v.features.size());
    for (const Keypoint& k : v.features.keypoints) {
      keypoints.insert(keypoints.end(), {k.x + 0.5f, k.y + 0.5f, k.scale, k.orientation});
    }
    const auto rows = static_cast<int64_t>(v.features.size());
    keypoint_insert.Bind(1, image_id)
        .Bind(2, rows)
        .BindBlob(3, keypoints.data(), keypoints.size() * sizeof(float));
    keypoint_insert.Run();
    keypoint_insert.Reset();
    descriptor_insert.Bind(1, image_id)
        .Bind(2, rows)
        .BindBlob(3, v.features.descriptors.data(), v.features.descriptors.size());
    descriptor_insert.Run();
    descriptor_insert.Reset();
  }
  // COLMAP's pair id: image_id1 * 2^31 - 1 + image_id2, image_id1 < image_id2.
  SqliteStatement match_insert(
      db, "INSERT INTO matches(pair_id, rows, cols, data) VALUES (?, ?, 2, ?)");
  for (const ViewPairMatches& m : matches) {
    if (m.view1 < 0 || m.view2 <= m.view1 || m.view2 >= static_cast<int>(views.size()))
      Fail(where, "matches", "view pair out of range or not in order");
    std::vector<uint32_t> data;
    data.reserve(2 * m.matches.size());
    for (const auto& [a, b] : m.matches) {
      if (a >= views[m.view1].features.size() || b >= views[m.view2].features.size())
        Fail(where, "matches", "feature index out of range");
      data.insert(data.end(), {a, b});
    }
    const int64_t pair_id = (m.view1 + 1) * int64_t{2147483647} + (m.view2 + 1);
    match_insert.Bind(1, pair_id)
        .Bind(2, static_cast<int64_t>(m.matches.size()))
        .BindBlob(3, data.data(), data.size() * sizeof(uint32_t));
    match_insert.Run();
    match_insert.Reset();
  }
  transaction.Commit();
}

ColmapDatabaseContents ReadColmapDatabase(const std::filesystem::path& path) {
  const std::string where = path.string();
  if (!std::filesystem::exists(path)) Fail(where, "", "no such COLMAP database");
  SqliteConnection db(where, true);
  ColmapDatabaseContents out;
  std::map<int64_t, int> camera_index;
  SqliteStatement cameras(db,
                          "SELECT camera_id, model, width, height, params FROM cameras "
                          "ORDER BY camera_id");
  while (cameras.Step()) {
    ColmapCamera c;
    const int64_t model_id = cameras.Int(1);
    for (const ModelInfo& m : kModels) {
      if (m.id == model_id) {
        c.model = m.name;
        c.params = BlobAs<double>(cameras.Blob(4), m.num_params, where + ": cameras.params");
      }
    }
    if (c.model.empty())
      Fail(where, "cameras.model", "unsupported model id " + std::to_string(model_id));
    c.width = static_cast<int>(cameras.Int(2));
    c.height = static_cast<int>(cameras.Int(3));
    camera_index[cameras.Int(0)] = static_cast<int>(out.cameras.size());
    out.cameras.push_back(std::move(c));
  }
  SqliteStatement images(
      db,
      "SELECT i.image_id, i.name, i.camera_id, k.rows, k.cols, k.data, d.rows, d.data "
      "FROM images i JOIN keypoints k ON k.image_id = i.image_id "
      "JOIN descriptors d ON d.image_id = i.image_id ORDER BY i.image_id");
  while (images.Step()) {
    ColmapView v;
    v.name = images.Text(1);
    const auto camera = camera_index.find(images.Int(2));
    if (camera == camera_index.end()) Fail(where, v.name, "refers to a missing camera");
    v.camera = camera->second;
    v.features.image_width = out.cameras[camera->second].width;
    v.features.image_height = out.cameras[camera->second].height;
    const auto rows = static_cast<size_t>(images.Int(3));
    const auto cols = static_cast<size_t>(images.Int(4));
    if (cols != 2 && cols != 4 && cols != 6)
      Fail(where, v.name, "keypoints with " + std::to_string(cols) + " columns");
    const std::vector<float> k = BlobAs<float>(images.Blob(5), rows * cols, where + ": keypoints");
    for (size_t r = 0; r < rows; ++r) {
      Keypoint p;
      p.x = k[r * cols] - 0.5f;
      p.y = k[r * cols + 1] - 0.5f;
      if (cols == 4) {
        p.scale = k[r * cols + 2];
        p.orientation = k[r * cols + 3];
      }
      v.features.keypoints.push_back(p);
    }
    if (static_cast<size_t>(images.Int(6)) != rows)
      Fail(where, v.name, "keypoint and descriptor counts differ");
    const std::vector<unsigned char> d =
        BlobAs<unsigned char>(images.Blob(7), rows * kDescriptorDim, where + ": descriptors");
    v.features.descriptors.resize(static_cast<Eigen::Index>(rows), kDescriptorDim);
    if (rows) std::memcpy(v.features.descriptors.data(), d.data(), d.size());
    out.views.push_back(std::move(v));
  }
  SqliteStatement pairs(db, "SELECT COUNT(*) FROM two_view_geometries WHERE rows > 0");
  if (pairs.Step()) out.verified_pairs = static_cast<int>(pairs.Int(0));
  return out;
}

}  // namespace defrecon
