#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "model/object_model.h"

namespace defrecon {

class SqliteConnection;  // objectdb/sqlite.h: SQLite stays inside this module

inline constexpr int kObjectDbSchemaVersion = 3;

// The recognition index's tables (vocab_tree, object_words), whose blobs this module stores
// and lib/recognition gives their meaning.
struct StoredVocabTree {
  int format_version = 0;
  std::string params;  // JSON
  std::vector<unsigned char> data;
};
struct StoredObjectWords {
  int64_t object_id = 0;
  std::vector<unsigned char> data;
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
  ~ObjectDatabase();
  ObjectDatabase(ObjectDatabase&&) noexcept;
  ObjectDatabase& operator=(ObjectDatabase&&) noexcept;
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

  // The recognition index's tables. Words are of one format version: rows of another, or of
  // objects no longer there, are stale.
  std::optional<StoredVocabTree> LoadVocabTree() const;
  // The same without the tree itself (tens of MB at 10 000 objects): version and params.
  std::optional<StoredVocabTree> LoadVocabTreeParams() const;
  // (object id, descriptor count) of every object, by id.
  std::vector<std::pair<int64_t, size_t>> DescriptorCounts() const;
  // Objects with no current words, by id.
  std::vector<int64_t> ObjectsWithoutWords(int format_version) const;
  size_t CountObjectsWithoutWords(int format_version) const;
  size_t CountStaleWords(int format_version) const;
  // The objects with current words, by id.
  std::vector<std::pair<int64_t, std::string>> IndexedObjects(int format_version) const;
  // Fails naming the object when it has no words.
  std::vector<unsigned char> LoadObjectWords(int64_t object_id) const;
  // One transaction: with `tree`, replaces the tree and every object's words; without,
  // deletes the stale words. Then stores `words` (replacing an object's earlier row).
  void PutRecognitionIndex(const StoredVocabTree* tree, int format_version,
                           const std::vector<StoredObjectWords>& words);

  // Raw access for tests that damage a database on purpose.
  SqliteConnection& connection_for_tests() { return *db_; }

 private:
  void Open(Mode mode, const std::vector<Migration>& migrations, int target_version);
  void LoadSources(ObjectRecord& record) const;
  int64_t InsertObject(const ObjectEntry& entry);  // inside a write transaction

  std::filesystem::path path_;
  std::unique_ptr<SqliteConnection> db_;
};

}  // namespace defrecon
