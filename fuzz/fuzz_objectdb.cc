// The object database's loading code (objectdb/object_database.h), on the input as the
// database file opened read-only: the queries the tools make of it, its integrity check, and
// the recognition index built from its tables (recognition/recognition_index.h). SQLite's own
// parsing is not what is fuzzed here.
#include <system_error>

#include "fuzz_target.h"
#include "objectdb/object_database.h"
#include "recognition/recognition_index.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = WriteInput("objects.db", data, size);
  std::error_code ignored;  // what a WAL database leaves beside it
  std::filesystem::remove(path.string() + "-wal", ignored);
  std::filesystem::remove(path.string() + "-shm", ignored);
  const ObjectDatabase db(path, ObjectDatabase::Mode::kReadOnly);
  for (const ObjectRecord& listed : db.ListObjects()) {
    const ObjectEntry entry = db.LoadEntry(listed.name);
    db.LoadDescriptors(entry.record.id);
  }
  db.DescriptorCounts();
  db.CountObjectsWithoutWords(kVocabFormatVersion);
  db.ObjectsWithoutWords(kVocabFormatVersion);
  db.CountStaleWords(kVocabFormatVersion);
  for (const auto& [id, name] : db.IndexedObjects(kVocabFormatVersion)) db.LoadObjectWords(id);
  IndexStamp(db);
  if (db.LoadVocabTree()) BuildRecognitionIndex(db);
  db.Check();
}

}  // namespace defrecon::fuzz
