#include "objectdb/object_database.h"

#include <sqlite3.h>

#include <chrono>
#include <cstring>
#include <ctime>
#include <thread>

#include "objectdb/schema_sql.h"
#include "objectdb/sqlite.h"
#include "util/error.h"

namespace defrecon {
namespace {

// Blob <-> array of trivially copyable elements, checked against the expected count.
template <typename T>
std::vector<T> FromBlob(const std::vector<unsigned char>& blob, size_t count,
                        const std::string& where, const std::string& field) {
  if (blob.size() != count * sizeof(T))
    Fail(where, field,
         "blob of " + std::to_string(blob.size()) + " bytes, expected " +
             std::to_string(count * sizeof(T)) + " for " + std::to_string(count) + " items");
  std::vector<T> out(count);
  if (count) std::memcpy(static_cast<void*>(out.data()), blob.data(), blob.size());
  return out;
}

template <typename T>
void BindVector(SqliteStatement& s, int index, const std::vector<T>& v) {
  s.BindBlob(index, v.data(), v.size() * sizeof(T));
}

void BindOptional(SqliteStatement& s, int index, const std::optional<double>& v) {
  if (v) {
    s.Bind(index, *v);
  } else {
    s.BindNull(index);
  }
}

std::optional<double> OptionalDouble(const SqliteStatement& s, int column) {
  if (s.IsNull(column)) return std::nullopt;
  return s.Double(column);
}

int QueryInt(const SqliteConnection& db, const std::string& sql) {
  SqliteStatement s(db, sql);
  return s.Step() ? static_cast<int>(s.Int(0)) : 0;
}

constexpr const char* kRecordColumns =
    "id, name, kind, material, deformation, deformation_params, width_mm, height_mm, extent_mm, "
    "notes, "
    "manifest, created_at";

// The columns deformation and deformation_params (JSON) as the manifest fields they came from.
Deformation DeformationFromRow(const std::string& model, const std::string& params,
                               const std::string& where) {
  Json j = ParseJson(params, where + " deformation_params");
  if (!j.is_object()) Fail(where, "deformation_params", "expected a JSON object");
  j["deformation"] = model;
  return ReadDeformation(j, where);
}

Json DeformationParams(const Deformation& d) {
  Json j = Json::object();
  WriteDeformation(d, j);
  j.erase("deformation");
  return j;
}

ObjectRecord RecordFromRow(const SqliteStatement& s, const std::string& where) {
  ObjectRecord r;
  r.id = s.Int(0);
  r.name = s.Text(1);
  r.kind = ParseObjectKind(s.Text(2), where + ": object " + r.name);
  r.material = s.Text(3);
  r.deformation = DeformationFromRow(s.Text(4), s.Text(5), where + ": object " + r.name);
  r.width_mm = OptionalDouble(s, 6);
  r.height_mm = OptionalDouble(s, 7);
  r.extent_mm = OptionalDouble(s, 8);
  r.notes = s.Text(9);
  r.manifest = s.Text(10);
  r.created_at = s.Text(11);
  return r;
}

}  // namespace

ObjectDatabase::ObjectDatabase(const std::filesystem::path& path, Mode mode) : path_(path) {
  std::vector<Migration> migrations;
  for (const EmbeddedMigration& m : kObjectDbMigrations)
    migrations.push_back({m.from_version, m.sql});
  Open(mode, migrations, kObjectDbSchemaVersion);
}

ObjectDatabase::~ObjectDatabase() = default;
ObjectDatabase::ObjectDatabase(ObjectDatabase&&) noexcept = default;
ObjectDatabase& ObjectDatabase::operator=(ObjectDatabase&&) noexcept = default;

ObjectDatabase::ObjectDatabase(const std::filesystem::path& path, Mode mode,
                               const std::vector<Migration>& migrations, int target_version)
    : path_(path) {
  Open(mode, migrations, target_version);
}

namespace {

struct SchemaState {
  int version = 0;  // PRAGMA user_version
  int tables = 0;
};

// The first read of the header tells a SQLite file from anything else, without writing. Both
// reads in one read transaction: they must not straddle another process's creation.
SchemaState ReadSchemaState(SqliteConnection& db) {
  SchemaState state;
  db.Exec("BEGIN");
  state.version = QueryInt(db, "PRAGMA user_version");
  state.tables = QueryInt(db, "SELECT count(*) FROM sqlite_master");
  db.Exec("COMMIT");
  return state;
}

// make -j starts several writers on a database none has created yet: the first to take the
// write lock creates the schema, the others find it there.
void CreateSchemaIfEmpty(SqliteConnection& db) {
  SqliteTransaction t(db);
  if (QueryInt(db, "SELECT count(*) FROM sqlite_master") == 0) db.Exec(kObjectDbSchemaSql);
  t.Commit();
}

// Takes the database from `version` to `target`, one transaction per migration, so a failed
// one leaves the version before it.
void Migrate(SqliteConnection& db, const std::string& where, int version, int target,
             const std::vector<Migration>& migrations) {
  for (int v = version; v < target; ++v) {
    const Migration* step = nullptr;
    for (const Migration& m : migrations)
      if (m.from_version == v) step = &m;
    if (!step)
      Fail(where, "schema version",
           "no migration from version " + std::to_string(v) + " to " + std::to_string(v + 1));
    SqliteTransaction t(db);
    db.Exec(step->sql);
    if (QueryInt(db, "PRAGMA user_version") != v + 1)
      Fail(where, "schema version",
           "migration from " + std::to_string(v) + " did not set " + std::to_string(v + 1));
    t.Commit();
  }
}

// Another connection reading or switching at the same moment makes SQLite refuse at once (no
// busy wait for this pragma): try again for as long as the busy timeout would.
void SwitchToWal(SqliteConnection& db, const std::string& where) {
  std::string journal;
  {
    SqliteStatement s(db, "PRAGMA journal_mode");
    if (s.Step()) journal = s.Text(0);
  }
  for (int attempt = 0; journal != "wal" && !db.ExecUnlessBusy("PRAGMA journal_mode=WAL");
       ++attempt) {
    if (attempt == 3000) Fail(where, "", "database is locked (switching to WAL)");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace

void ObjectDatabase::Open(Mode mode, const std::vector<Migration>& migrations, int target_version) {
  const std::string where = path_.string();
  const bool exists = std::filesystem::exists(path_);
  if (!exists && mode != Mode::kCreate)
    Fail(where, "", "no such database (create it with 'objectdb init')");
  if (exists && std::filesystem::is_directory(path_))
    Fail(where, "", "is a directory, expected a database file");
  db_ = std::make_unique<SqliteConnection>(where, mode == Mode::kReadOnly);
  SchemaState state = ReadSchemaState(*db_);
  if (state.version == 0 && state.tables == 0 && mode == Mode::kCreate) {
    CreateSchemaIfEmpty(*db_);
    state = ReadSchemaState(*db_);
  }
  if (state.version == 0) {
    if (state.tables == 0) Fail(where, "", "empty database (initialise it with 'objectdb init')");
    Fail(where, "schema version", "0: not a defrecon object database");
  }
  if (state.version > target_version)
    Fail(where, "schema version",
         std::to_string(state.version) + " is newer than this defrecon reads (" +
             std::to_string(target_version) + "); upgrade defrecon");
  if (state.version < target_version) {
    if (mode == Mode::kReadOnly)
      Fail(where, "schema version",
           std::to_string(state.version) + " is older than " + std::to_string(target_version) +
               "; run 'objectdb upgrade' to migrate it");
    Migrate(*db_, where, state.version, target_version, migrations);
  }
  if (mode != Mode::kReadOnly) SwitchToWal(*db_, where);
  db_->Exec("PRAGMA foreign_keys=ON");
}

std::optional<StoredVocabTree> ObjectDatabase::LoadVocabTree() const {
  SqliteStatement s(*db_, "SELECT format_version, params, data FROM vocab_tree WHERE id = 1");
  if (!s.Step()) return std::nullopt;
  return StoredVocabTree{static_cast<int>(s.Int(0)), s.Text(1), s.Blob(2)};
}

std::optional<StoredVocabTree> ObjectDatabase::LoadVocabTreeParams() const {
  SqliteStatement s(*db_, "SELECT format_version, params FROM vocab_tree WHERE id = 1");
  if (!s.Step()) return std::nullopt;
  return StoredVocabTree{static_cast<int>(s.Int(0)), s.Text(1), {}};
}

std::vector<std::pair<int64_t, size_t>> ObjectDatabase::DescriptorCounts() const {
  std::vector<std::pair<int64_t, size_t>> out;
  SqliteStatement s(*db_,
                    "SELECT o.id, coalesce(f.count, 0) FROM objects o LEFT JOIN features f ON "
                    "f.object_id = o.id ORDER BY o.id");
  while (s.Step()) out.emplace_back(s.Int(0), static_cast<size_t>(s.Int(1)));
  return out;
}

namespace {

constexpr const char* kWithoutWords =
    "FROM objects o LEFT JOIN object_words w ON w.object_id = o.id AND w.format_version = ? "
    "WHERE w.object_id IS NULL";
constexpr const char* kStaleWords =
    "FROM object_words WHERE object_id NOT IN (SELECT id FROM objects) OR format_version != ?";

}  // namespace

std::vector<int64_t> ObjectDatabase::ObjectsWithoutWords(int format_version) const {
  std::vector<int64_t> out;
  SqliteStatement s(*db_, std::string("SELECT o.id ") + kWithoutWords + " ORDER BY o.id");
  s.Bind(1, static_cast<int64_t>(format_version));
  while (s.Step()) out.push_back(s.Int(0));
  return out;
}

size_t ObjectDatabase::CountObjectsWithoutWords(int format_version) const {
  SqliteStatement s(*db_, std::string("SELECT count(*) ") + kWithoutWords);
  s.Bind(1, static_cast<int64_t>(format_version));
  return s.Step() ? static_cast<size_t>(s.Int(0)) : 0;
}

size_t ObjectDatabase::CountStaleWords(int format_version) const {
  SqliteStatement s(*db_, std::string("SELECT count(*) ") + kStaleWords);
  s.Bind(1, static_cast<int64_t>(format_version));
  return s.Step() ? static_cast<size_t>(s.Int(0)) : 0;
}

std::vector<std::pair<int64_t, std::string>> ObjectDatabase::IndexedObjects(
    int format_version) const {
  std::vector<std::pair<int64_t, std::string>> out;
  SqliteStatement s(*db_,
                    "SELECT o.id, o.name FROM objects o JOIN object_words w ON w.object_id = o.id "
                    "WHERE w.format_version = ? ORDER BY o.id");
  s.Bind(1, static_cast<int64_t>(format_version));
  while (s.Step()) out.emplace_back(s.Int(0), s.Text(1));
  return out;
}

std::vector<unsigned char> ObjectDatabase::LoadObjectWords(int64_t object_id) const {
  SqliteStatement s(*db_, "SELECT data FROM object_words WHERE object_id = ?");
  s.Bind(1, object_id);
  if (!s.Step())
    Fail(path_.string(), "object_words", "no words for object " + std::to_string(object_id));
  return s.Blob(0);
}

void ObjectDatabase::PutRecognitionIndex(const StoredVocabTree* tree, int format_version,
                                         const std::vector<StoredObjectWords>& words) {
  WriteTransaction([&] {
    if (tree) {
      db_->Exec("DELETE FROM object_words");
      db_->Exec("DELETE FROM vocab_tree");
      SqliteStatement s(*db_,
                        "INSERT INTO vocab_tree (id, format_version, params, created_at, data) "
                        "VALUES (1, ?, ?, ?, ?)");
      s.Bind(1, static_cast<int64_t>(tree->format_version)).Bind(2, tree->params);
      s.Bind(3, UtcTimestamp()).BindBlob(4, tree->data.data(), tree->data.size()).Run();
    } else {
      SqliteStatement del(*db_, std::string("DELETE ") + kStaleWords);
      del.Bind(1, static_cast<int64_t>(format_version)).Run();
    }
    SqliteStatement ins(*db_,
                        "INSERT OR REPLACE INTO object_words (object_id, format_version, data) "
                        "VALUES (?, ?, ?)");
    for (const StoredObjectWords& w : words) {
      ins.Reset();
      ins.Bind(1, w.object_id).Bind(2, static_cast<int64_t>(format_version));
      ins.BindBlob(3, w.data.data(), w.data.size()).Run();
    }
  });
}

int ObjectDatabase::SchemaVersion() const { return QueryInt(*db_, "PRAGMA user_version"); }

void ObjectDatabase::WriteTransaction(const std::function<void()>& body) {
  SqliteTransaction t(*db_);
  body();
  t.Commit();
}

void ObjectDatabase::ReadTransaction(const std::function<void()>& body) const {
  db_->Exec("BEGIN");  // deferred: a snapshot from the first read on
  try {
    body();
  } catch (...) {
    sqlite3_exec(db_->handle(), "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  db_->Exec("COMMIT");
}

int64_t ObjectDatabase::PutObject(const ObjectEntry& entry) { return PutObjects({&entry})[0]; }

std::vector<int64_t> ObjectDatabase::PutObjects(const std::vector<const ObjectEntry*>& entries) {
  const std::string where = path_.string();
  for (const ObjectEntry* e : entries) {
    const std::string object = "object " + e->record.name;
    const size_t n = e->features.keypoints.size();
    if (static_cast<size_t>(e->features.descriptors.rows()) != n ||
        e->features.points.size() != n || e->features.locations.size() != n)
      Fail(where, object, "features: keypoints, descriptors, points and locations differ in count");
    if (e->mesh.uv.size() != e->mesh.vertices.size())
      Fail(where, object, "mesh: uv and vertices differ in count");
    if (!e->face_metric.empty() && e->face_metric.size() != e->mesh.faces.size())
      Fail(where, object, "mesh: face_metric and faces differ in count");
  }
  std::vector<int64_t> ids;
  WriteTransaction([&] {
    for (const ObjectEntry* e : entries) ids.push_back(InsertObject(*e));
  });
  return ids;
}

int64_t ObjectDatabase::InsertObject(const ObjectEntry& e) {
  const ObjectRecord& r = e.record;
  const ObjectFeatures& f = e.features;
  const size_t n = f.keypoints.size();
  int64_t id = 0;
  {
    SqliteStatement del(*db_, "DELETE FROM objects WHERE name = ?");
    del.Bind(1, r.name).Run();
    // A fresh id, never one a removed or replaced object had (object_id_sequence).
    db_->Exec(
        "UPDATE object_id_sequence SET last_id = max(last_id, (SELECT coalesce(max(id), 0) FROM "
        "objects)) + 1 WHERE id = 1");
    SqliteStatement ins(
        *db_,
        "INSERT INTO objects (id, name, kind, material, deformation, deformation_params, "
        "width_mm, height_mm, extent_mm, notes, manifest, created_at) "
        "VALUES ((SELECT last_id FROM object_id_sequence WHERE id = 1),"
        "?,?,?,?,?,?,?,?,?,?,?)");
    ins.Bind(1, r.name).Bind(2, ToString(r.kind)).Bind(3, r.material);
    ins.Bind(4, ToString(r.deformation.kind)).Bind(5, DeformationParams(r.deformation).dump());
    BindOptional(ins, 6, r.width_mm);
    BindOptional(ins, 7, r.height_mm);
    BindOptional(ins, 8, r.extent_mm);
    ins.Bind(9, r.notes).Bind(10, r.manifest);
    ins.Bind(11, r.created_at.empty() ? UtcTimestamp() : r.created_at);
    ins.Run();
    id = sqlite3_last_insert_rowid(db_->handle());

    SqliteStatement src(*db_, "INSERT INTO source_files (object_id, path, sha256) VALUES (?,?,?)");
    for (const SourceFile& s : r.sources) {
      src.Reset();
      src.Bind(1, id).Bind(2, s.path).Bind(3, s.sha256).Run();
    }

    std::vector<int32_t> faces(n);
    std::vector<Eigen::Vector3f> bary(n);
    for (size_t i = 0; i < n; ++i) {
      faces[i] = f.locations[i].face;
      bary[i] = f.locations[i].barycentric;
    }
    SqliteStatement feat(*db_,
                         "INSERT INTO features (object_id, count, keypoints, descriptors, points, "
                         "faces, barycentric) VALUES (?,?,?,?,?,?,?)");
    feat.Bind(1, id).Bind(2, static_cast<int64_t>(n));
    BindVector(feat, 3, f.keypoints);
    feat.BindBlob(4, f.descriptors.data(), static_cast<size_t>(f.descriptors.size()));
    BindVector(feat, 5, f.points);
    BindVector(feat, 6, faces);
    BindVector(feat, 7, bary);
    feat.Run();

    SqliteStatement mesh(*db_,
                         "INSERT INTO meshes (object_id, num_vertices, num_faces, vertices, uv, "
                         "faces, face_metric) VALUES (?,?,?,?,?,?,?)");
    mesh.Bind(1, id)
        .Bind(2, static_cast<int64_t>(e.mesh.vertices.size()))
        .Bind(3, static_cast<int64_t>(e.mesh.faces.size()));
    BindVector(mesh, 4, e.mesh.vertices);
    BindVector(mesh, 5, e.mesh.uv);
    BindVector(mesh, 6, e.mesh.faces);
    if (e.face_metric.empty()) {
      mesh.BindNull(7);
    } else {
      BindVector(mesh, 7, e.face_metric);
    }
    mesh.Run();

    if (e.texture) {
      const ObjectTexture& t = *e.texture;
      SqliteStatement tex(*db_,
                          "INSERT INTO textures (object_id, format, width, height, px_per_mm, "
                          "data) VALUES (?,?,?,?,?,?)");
      tex.Bind(1, id).Bind(2, t.format).Bind(3, int64_t{t.width}).Bind(4, int64_t{t.height});
      tex.Bind(5, t.px_per_mm);
      BindVector(tex, 6, t.data);
      tex.Run();
    }
  }
  return id;
}

bool ObjectDatabase::RemoveObject(const std::string& name) { return RemoveObjects({name}) > 0; }

int ObjectDatabase::RemoveObjects(const std::vector<std::string>& names) {
  int removed = 0;
  WriteTransaction([&] {
    for (const std::string& name : names) {
      SqliteStatement del(*db_, "DELETE FROM objects WHERE name = ?");
      del.Bind(1, name).Run();
      removed += sqlite3_changes(db_->handle());
    }
  });
  return removed;
}

void ObjectDatabase::LoadSources(ObjectRecord& record) const {
  SqliteStatement s(*db_,
                    "SELECT path, sha256 FROM source_files WHERE object_id = ? ORDER BY path");
  s.Bind(1, record.id);
  while (s.Step()) record.sources.push_back({s.Text(0), s.Text(1)});
}

std::vector<ObjectRecord> ObjectDatabase::ListObjects() const {
  SqliteStatement s(*db_, std::string("SELECT ") + kRecordColumns + " FROM objects ORDER BY name");
  std::vector<ObjectRecord> out;
  while (s.Step()) out.push_back(RecordFromRow(s, path_.string()));
  for (ObjectRecord& r : out) LoadSources(r);
  return out;
}

std::optional<ObjectRecord> ObjectDatabase::FindObject(const std::string& name) const {
  SqliteStatement s(*db_, std::string("SELECT ") + kRecordColumns + " FROM objects WHERE name = ?");
  s.Bind(1, name);
  if (!s.Step()) return std::nullopt;
  ObjectRecord r = RecordFromRow(s, path_.string());
  LoadSources(r);
  return r;
}

ObjectRecord ObjectDatabase::GetObject(const std::string& name) const {
  auto r = FindObject(name);
  if (!r) Fail(path_.string(), "object " + name, "no such object ('objectdb list' shows them)");
  return *r;
}

Descriptors ObjectDatabase::LoadDescriptors(int64_t object_id) const {
  SqliteStatement s(*db_, "SELECT count, descriptors FROM features WHERE object_id = ?");
  s.Bind(1, object_id);
  Descriptors d(0, kDescriptorDim);
  if (!s.Step()) return d;
  const size_t n = static_cast<size_t>(s.Int(0));
  const auto bytes =
      FromBlob<uint8_t>(s.Blob(1), n * kDescriptorDim, path_.string(), "features.descriptors");
  d.resize(static_cast<Eigen::Index>(n), kDescriptorDim);
  if (n) std::memcpy(d.data(), bytes.data(), bytes.size());
  return d;
}

ObjectFeatures ObjectDatabase::LoadFeatures(int64_t object_id) const {
  const std::string where = path_.string();
  SqliteStatement s(*db_,
                    "SELECT count, keypoints, descriptors, points, faces, barycentric FROM "
                    "features WHERE object_id = ?");
  s.Bind(1, object_id);
  ObjectFeatures f;
  if (!s.Step()) return f;
  const size_t n = static_cast<size_t>(s.Int(0));
  f.keypoints = FromBlob<Keypoint>(s.Blob(1), n, where, "features.keypoints");
  const auto desc = FromBlob<uint8_t>(s.Blob(2), n * kDescriptorDim, where, "features.descriptors");
  f.descriptors.resize(static_cast<Eigen::Index>(n), kDescriptorDim);
  if (n) std::memcpy(f.descriptors.data(), desc.data(), desc.size());
  f.points = FromBlob<Eigen::Vector3f>(s.Blob(3), n, where, "features.points");
  const auto faces = FromBlob<int32_t>(s.Blob(4), n, where, "features.faces");
  const auto bary = FromBlob<Eigen::Vector3f>(s.Blob(5), n, where, "features.barycentric");
  f.locations.resize(n);
  for (size_t i = 0; i < n; ++i) f.locations[i] = {faces[i], bary[i]};
  return f;
}

TriMesh ObjectDatabase::LoadMesh(int64_t object_id,
                                 std::vector<Eigen::Vector3f>* face_metric) const {
  const std::string where = path_.string();
  SqliteStatement s(*db_,
                    "SELECT num_vertices, num_faces, vertices, uv, faces, face_metric FROM meshes "
                    "WHERE object_id = ?");
  s.Bind(1, object_id);
  TriMesh m;
  if (face_metric) face_metric->clear();
  if (!s.Step()) return m;
  const size_t nv = static_cast<size_t>(s.Int(0)), nf = static_cast<size_t>(s.Int(1));
  m.vertices = FromBlob<Eigen::Vector3f>(s.Blob(2), nv, where, "meshes.vertices");
  m.uv = FromBlob<Eigen::Vector2f>(s.Blob(3), nv, where, "meshes.uv");
  m.faces = FromBlob<Eigen::Vector3i>(s.Blob(4), nf, where, "meshes.faces");
  if (face_metric && !s.IsNull(5))
    *face_metric = FromBlob<Eigen::Vector3f>(s.Blob(5), nf, where, "meshes.face_metric");
  return m;
}

std::optional<ObjectTexture> ObjectDatabase::LoadTexture(int64_t object_id) const {
  SqliteStatement s(*db_,
                    "SELECT format, width, height, px_per_mm, data FROM textures WHERE "
                    "object_id = ?");
  s.Bind(1, object_id);
  if (!s.Step()) return std::nullopt;
  ObjectTexture t;
  t.format = s.Text(0);
  t.width = static_cast<int>(s.Int(1));
  t.height = static_cast<int>(s.Int(2));
  t.px_per_mm = s.Double(3);
  t.data = s.Blob(4);
  return t;
}

ObjectEntry ObjectDatabase::LoadEntry(const std::string& name) const {
  ObjectEntry e;
  e.record = GetObject(name);
  e.features = LoadFeatures(e.record.id);
  e.mesh = LoadMesh(e.record.id, &e.face_metric);
  e.texture = LoadTexture(e.record.id);
  return e;
}

std::vector<std::string> ObjectDatabase::Check() const {
  std::vector<std::string> problems;
  {
    SqliteStatement s(*db_, "PRAGMA integrity_check");
    while (s.Step())
      if (s.Text(0) != "ok") problems.push_back("integrity: " + s.Text(0));
  }
  {
    SqliteStatement s(*db_, "PRAGMA foreign_key_check");
    while (s.Step()) problems.push_back("foreign key: table " + s.Text(0) + " row " + s.Text(1));
  }
  const int version = SchemaVersion();
  if (version != kObjectDbSchemaVersion)
    problems.push_back("schema version " + std::to_string(version) + ", expected " +
                       std::to_string(kObjectDbSchemaVersion));
  for (const ObjectRecord& r : ListObjects()) {
    try {
      std::vector<Eigen::Vector3f> metric;
      const TriMesh m = LoadMesh(r.id, &metric);
      const ObjectFeatures f = LoadFeatures(r.id);
      if (m.vertices.empty()) problems.push_back("object " + r.name + ": no mesh");
      if (f.size() == 0) problems.push_back("object " + r.name + ": no features");
      const int nv = static_cast<int>(m.vertices.size());
      for (const auto& face : m.faces) {
        if (face.minCoeff() < 0 || face.maxCoeff() >= nv) {
          problems.push_back("object " + r.name + ": mesh face index out of range");
          break;
        }
      }
      for (const SurfacePoint& p : f.locations) {
        if (p.face < 0 || p.face >= static_cast<int>(m.faces.size())) {
          problems.push_back("object " + r.name + ": feature face index out of range");
          break;
        }
      }
    } catch (const Error& e) {
      problems.push_back("object " + r.name + ": " + e.what());
    }
  }
  return problems;
}

}  // namespace defrecon
