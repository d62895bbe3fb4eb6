#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "recognition/inverted_index.h"
#include "recognition/vocab_tree.h"
#include "recognition/word_matcher.h"
#include "util/json_io.h"

namespace defrecon {

struct IndexedObject {
  int64_t id = 0;
  std::string name;
};

// What recognize queries: the tree, the indexed objects and their inverted files, and the
// objects' descriptors by leaf for the word matcher.
struct RecognitionIndex {
  VocabTree tree;
  Json params;                         // the tree's training parameters, as index-vocab stored them
  std::vector<IndexedObject> objects;  // in InvertedIndex order
  InvertedIndex index;
  WordMatcher matcher;   // the objects' descriptors by leaf, same order
  size_t unindexed = 0;  // objects of the database without words (run index-vocab --add)
  std::string stamp;     // the database state it was built from (IndexStamp)
};

// The recognition index file, derived from the object database by index-vocab and mapped
// read-only by recognize, so that opening it costs the same whatever the database's size and
// concurrent processes share one copy in the page cache. Little-endian, every section 64-byte
// aligned:
//   header, 4096 bytes: char[8] "DRINDEX\0" | uint32 file version | uint32 vocab format
//     version | char[128] stamp, NUL-padded | uint64 number of objects | uint64 number of
//     sections | per section uint64 offset, uint64 bytes
//   sections, in this order: tree (the VocabTree blob) | params (JSON text) | object ids
//     (int64) | name offsets (uint32, objects + 1) | names (chars) | weights (float64 per
//     node) | list starts (uint32, nodes + 1) | entries ((int32 object, float32 d_i)) | leaf
//     starts (uint32, nodes + 1) | item objects (int32) | item rows (uint32: the descriptor's
//     row in its object's features) | item descriptors (uint8[128])
// A file of another version, a truncated or inconsistent one, fails naming the file.
// Version 2: written only for databases that never reuse an object id (schema version 2), so
// that an object of a file on the current tree still has the descriptors the file holds for
// it (index-vocab --add starts from the file). Version 3: item rows, so that recognize can
// hand its word matches to detect-warp as correspondences.
inline constexpr uint32_t kIndexFileVersion = 3;

// Writes atomically (temporary sibling, then rename): a reader sees the old file or the new.
void WriteIndexFile(const std::filesystem::path& path, const RecognitionIndex& index);
// The same with the word matcher given by its layout instead of index.matcher: index-vocab
// --add writes the previous file's descriptor blocks straight from its mapping.
void WriteIndexFile(const std::filesystem::path& path, const RecognitionIndex& index,
                    const WordMatcher::Layout& matcher);

// Maps the file; the returned index's arrays stay valid while it (or a copy) lives.
RecognitionIndex ReadIndexFile(const std::filesystem::path& path);

// Only the stamp in the header ("" when the file is missing, not an index file or of another
// version: never current).
std::string ReadIndexFileStamp(const std::filesystem::path& path);

}  // namespace defrecon
