#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "features/features.h"
#include "geometry/mesh.h"
#include "objectdb/sqlite.h"

namespace defrecon {

inline constexpr int kObjectDbSchemaVersion = 2;

enum class ObjectKind { kDevelopable, kNonDevelopable };
std::string ToString(ObjectKind kind);
// Fails naming `where` for anything but "developable" / "non-developable".
ObjectKind ParseObjectKind(const std::string& text, const std::string& where);

struct SourceFile {
  std::string path;  // as given in the manifest, relative to the object folder
  std::string sha256;
};

// The descriptive row of an object.
struct ObjectRecord {
  int64_t id = 0;
  std::string name;
  ObjectKind kind = ObjectKind::kDevelopable;
  std::string material;
  std::string deformation = "isometric";
  std::optional<double> stiffness;
  std::optional<double> width_mm, height_mm;  // developable
  std::optional<double> extent_mm;            // non-developable
  std::string notes;
  std::string manifest;    // object.json text
  std::string created_at;  // ISO 8601 UTC, set by PutObject when empty
  std::vector<SourceFile> sources;
};

// Features in template terms: keypoint x, y are parameterization (P) coordinates.
struct ObjectFeatures {
  std::vector<Keypoint> keypoints;
  Descriptors descriptors;
  std::vector<Eigen::Vector3f> points;  // on the template T
  std::vector<SurfacePoint> locations;  // face + barycentric on the mesh
  size_t size() const { return keypoints.size(); }
};

struct ObjectTexture {
  std::string format;  // "png" | "jpg"
  int width = 0, height = 0;
  double px_per_mm = 1.0;
  std::vector<unsigned char> data;  // encoded image file
};

// Everything the database holds about one object.
struct ObjectEntry {
  ObjectRecord record;
  ObjectFeatures features;
  TriMesh mesh;                              // T (vertices) and P (uv)
  std::vector<Eigen::Vector3f> face_metric;  // per face g11 g12 g22; empty: G = I
  std::optional<ObjectTexture> texture;
};

struct Migration {
  int from_version;
  std::string sql;  // must set PRAGMA user_version itself
};

// The object database (schemas/objectdb.sql). Every write is one transaction, so a failed
// or killed writer leaves the file as it was; WAL lets readers go on during a write.
class ObjectDatabase {
 public:
  enum class Mode {
    kReadOnly,   // existing database, current schema; never modified
    kReadWrite,  // existing database; older schemas are migrated
    kCreate,     // as kReadWrite, created (and initialised) when missing or empty
  };

  ObjectDatabase(const std::filesystem::path& path, Mode mode);
  // For tests of the migration path: the migrations to apply instead of the built-in ones.
  ObjectDatabase(const std::filesystem::path& path, Mode mode,
                 const std::vector<Migration>& migrations, int target_version);

  const std::filesystem::path& path() const { return path_; }
  int SchemaVersion() const;

  // Inserts the object, replacing any object of the same name, atomically.
  // Returns the new id.
  int64_t PutObject(const ObjectEntry& entry);
  // The same for many objects in one transaction (ingesting a batch costs one commit, not one
  // per object); fails writing nothing when any entry is inconsistent. Ids in entry order.
  std::vector<int64_t> PutObjects(const std::vector<const ObjectEntry*>& entries);
  // False when there is no such object.
  bool RemoveObject(const std::string& name);
  // Removes all of `names` in one transaction; returns how many were there.
  int RemoveObjects(const std::vector<std::string>& names);

  std::vector<ObjectRecord> ListObjects() const;
  std::optional<ObjectRecord> FindObject(const std::string& name) const;
  // Fails naming the database and the object when it is not there.
  ObjectRecord GetObject(const std::string& name) const;
  ObjectFeatures LoadFeatures(int64_t object_id) const;
  // Only the descriptors (what the recognition index needs), without the rest of the features.
  Descriptors LoadDescriptors(int64_t object_id) const;
  TriMesh LoadMesh(int64_t object_id, std::vector<Eigen::Vector3f>* face_metric) const;
  std::optional<ObjectTexture> LoadTexture(int64_t object_id) const;
  ObjectEntry LoadEntry(const std::string& name) const;

  // Runs `body` in one write transaction: committed if it returns, rolled back if it throws.
  void WriteTransaction(const std::function<void()>& body);
  // Runs `body` in one read transaction: all its reads see one state of the database, even
  // while another process writes.
  void ReadTransaction(const std::function<void()>& body) const;

  // Integrity: SQLite's own check, foreign keys, blob sizes against counts, indices in range.
  // Returns the problems found (empty when all is well).
  std::vector<std::string> Check() const;

  // For modules above this one that keep their own tables here (recognition index).
  SqliteConnection& connection() { return *db_; }
  const SqliteConnection& connection() const { return *db_; }

 private:
  void Open(Mode mode, const std::vector<Migration>& migrations, int target_version);
  void LoadSources(ObjectRecord& record) const;
  int64_t InsertObject(const ObjectEntry& entry);  // inside a write transaction

  std::filesystem::path path_;
  std::unique_ptr<SqliteConnection> db_;
};

// The current UTC time as ISO 8601 ("2026-12-14T00:22:32Z").
std::string UtcTimestamp();

}  // namespace defrecon
