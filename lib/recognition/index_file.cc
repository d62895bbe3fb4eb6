#include "recognition/index_file.h"

#include <cstring>
#include <fstream>

#include "util/error.h"
#include "util/files.h"
#include "util/mapped_file.h"

namespace defrecon {
namespace {

constexpr char kMagic[8] = "DRINDEX";
constexpr size_t kHeaderBytes = 4096;
constexpr size_t kStampBytes = 128;
constexpr size_t kAlignment = 64;
constexpr size_t kStampOffset = 16;
constexpr size_t kCountsOffset = kStampOffset + kStampBytes;  // num_objects, num_sections
constexpr size_t kSectionsOffset = kCountsOffset + 16;

enum Section {
  kTree,
  kParams,
  kObjectIds,
  kNameOffsets,
  kNames,
  kWeights,
  kListStart,
  kEntries,
  kLeafStart,
  kItemObjects,
  kItemRows,
  kItemData,
  kNumSections
};
static_assert(kSectionsOffset + kNumSections * 16 <= kHeaderBytes, "header too small");

// A section's bytes, in the file or about to be written to it.
struct Span {
  const unsigned char* data;
  size_t bytes;
};

// Any contiguous array (std::vector, std::string, SharedArray) as a section.
template <typename Array>
Span SpanOf(const Array& a) {
  return {reinterpret_cast<const unsigned char*>(a.data()), a.size() * sizeof(*a.data())};
}

size_t Aligned(size_t n) { return (n + kAlignment - 1) / kAlignment * kAlignment; }

template <typename T>
void Put(unsigned char* at, const T& value) {
  std::memcpy(at, &value, sizeof(T));
}
template <typename T>
T Get(const unsigned char* at) {
  T value;
  std::memcpy(&value, at, sizeof(T));
  return value;
}

std::string StampOf(const unsigned char* header) {
  const char* s = reinterpret_cast<const char*>(header + kStampOffset);
  return std::string(s, strnlen(s, kStampBytes));
}

}  // namespace

namespace {

// Writes the sections, each the concatenation of its pieces.
void WriteSections(const std::filesystem::path& path, const RecognitionIndex& index,
                   const std::vector<Span> (&sections)[kNumSections], uint64_t num_objects) {
  if (index.stamp.size() >= kStampBytes)
    Fail(path.string(), "stamp", "longer than " + std::to_string(kStampBytes - 1) + " bytes");
  std::vector<unsigned char> header(kHeaderBytes, 0);
  std::memcpy(header.data(), kMagic, sizeof(kMagic));
  Put(header.data() + 8, kIndexFileVersion);
  Put(header.data() + 12, static_cast<uint32_t>(kVocabFormatVersion));
  std::memcpy(header.data() + kStampOffset, index.stamp.data(), index.stamp.size());
  Put(header.data() + kCountsOffset, num_objects);
  Put(header.data() + kCountsOffset + 8, static_cast<uint64_t>(kNumSections));
  size_t offset = kHeaderBytes;
  for (int s = 0; s < kNumSections; ++s) {
    size_t bytes = 0;
    for (const Span& piece : sections[s]) bytes += piece.bytes;
    Put(header.data() + kSectionsOffset + 16 * s, static_cast<uint64_t>(offset));
    Put(header.data() + kSectionsOffset + 16 * s + 8, static_cast<uint64_t>(bytes));
    offset = Aligned(offset + bytes);
  }
  WriteAtomicUnsynced(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) Fail(tmp.string(), "", "cannot open for writing");
    out.write(reinterpret_cast<const char*>(header.data()), kHeaderBytes);
    const char zeros[kAlignment] = {};
    size_t at = kHeaderBytes;
    for (const std::vector<Span>& section : sections) {
      for (const Span& piece : section) {
        if (piece.bytes)
          out.write(reinterpret_cast<const char*>(piece.data),
                    static_cast<std::streamsize>(piece.bytes));
        at += piece.bytes;
      }
      out.write(zeros, static_cast<std::streamsize>(Aligned(at) - at));
      at = Aligned(at);
    }
    out.close();
    if (!out) Fail(tmp.string(), "", "write error (disk full?)");
  });
}

void WriteIndexFile(const std::filesystem::path& path, const RecognitionIndex& index,
                    const Span& leaf_start, const Span& item_objects, const Span& item_rows,
                    std::vector<Span> item_data, uint64_t matcher_objects) {
  const std::vector<unsigned char> tree = index.tree.Serialize();
  const std::string params = index.params.dump();
  std::vector<int64_t> ids;
  std::vector<uint32_t> name_offsets = {0};
  std::string names;
  for (const IndexedObject& o : index.objects) {
    ids.push_back(o.id);
    names += o.name;
    name_offsets.push_back(static_cast<uint32_t>(names.size()));
  }
  const InvertedIndex::Arrays& inv = index.index.arrays();
  if (inv.num_objects != ids.size() || matcher_objects != ids.size())
    Fail(path.string(), "objects", "the inverted index and word matcher disagree on the objects");
  const std::vector<Span> sections[kNumSections] = {
      {SpanOf(tree)},           {SpanOf(params)},      {SpanOf(ids)},
      {SpanOf(name_offsets)},   {SpanOf(names)},       {SpanOf(inv.weights)},
      {SpanOf(inv.list_start)}, {SpanOf(inv.entries)}, {leaf_start},
      {item_objects},           {item_rows},           std::move(item_data)};
  WriteSections(path, index, sections, ids.size());
}

}  // namespace

void WriteIndexFile(const std::filesystem::path& path, const RecognitionIndex& index) {
  const WordMatcher::Arrays& words = index.matcher.arrays();
  WriteIndexFile(path, index, SpanOf(words.leaf_start), SpanOf(words.object), SpanOf(words.row),
                 {SpanOf(words.data)}, words.num_objects);
}

void WriteIndexFile(const std::filesystem::path& path, const RecognitionIndex& index,
                    const WordMatcher::Layout& matcher) {
  std::vector<Span> data;
  for (const auto& [bytes, size] : matcher.data) data.push_back({bytes, size});
  WriteIndexFile(path, index, SpanOf(matcher.leaf_start), SpanOf(matcher.object),
                 SpanOf(matcher.row), std::move(data), matcher.num_objects);
}

std::string ReadIndexFileStamp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char header[kSectionsOffset] = {};
  if (!in.read(reinterpret_cast<char*>(header), sizeof(header))) return "";
  if (std::memcmp(header, kMagic, sizeof(kMagic)) != 0) return "";
  if (Get<uint32_t>(header + 8) != kIndexFileVersion ||
      Get<uint32_t>(header + 12) != static_cast<uint32_t>(kVocabFormatVersion))
    return "";
  return StampOf(header);
}

RecognitionIndex ReadIndexFile(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::shared_ptr<const MappedFile> file = MappedFile::Open(path);
  const unsigned char* base = file->data();
  const size_t size = file->size();
  const auto rebuild = [&](const std::string& what) {
    Fail(where, "", what + "; rebuild it with 'index-vocab --db <database>'");
  };
  if (size < kHeaderBytes || std::memcmp(base, kMagic, sizeof(kMagic)) != 0)
    rebuild("not a recognition index file");
  const uint32_t version = Get<uint32_t>(base + 8), vocab = Get<uint32_t>(base + 12);
  if (version != kIndexFileVersion || vocab != static_cast<uint32_t>(kVocabFormatVersion))
    rebuild("index file version " + std::to_string(version) + "." + std::to_string(vocab) +
            ", this defrecon reads " + std::to_string(kIndexFileVersion) + "." +
            std::to_string(kVocabFormatVersion));
  const uint64_t num_objects = Get<uint64_t>(base + kCountsOffset);
  if (Get<uint64_t>(base + kCountsOffset + 8) != kNumSections) rebuild("unexpected section count");

  Span spans[kNumSections];
  for (int s = 0; s < kNumSections; ++s) {
    const uint64_t offset = Get<uint64_t>(base + kSectionsOffset + 16 * s);
    const uint64_t bytes = Get<uint64_t>(base + kSectionsOffset + 16 * s + 8);
    if (offset % kAlignment || offset < kHeaderBytes || offset > size || bytes > size - offset)
      rebuild("section " + std::to_string(s) + " lies outside the file (truncated?)");
    spans[s] = {base + offset, bytes};
  }
  // A typed view of a section, kept alive by the mapping.
  const auto view = [&](auto type_tag, int s, size_t expected_count) {
    using T = decltype(type_tag);
    if (spans[s].bytes % sizeof(T) ||
        (expected_count != SIZE_MAX && spans[s].bytes / sizeof(T) != expected_count))
      rebuild("section " + std::to_string(s) + " has " + std::to_string(spans[s].bytes) +
              " bytes, which does not fit its contents");
    return SharedArray<T>(reinterpret_cast<const T*>(spans[s].data), spans[s].bytes / sizeof(T),
                          file);
  };

  RecognitionIndex r;
  r.stamp = StampOf(base);
  r.tree = VocabTree::Deserialize(spans[kTree].data, spans[kTree].bytes, where);
  r.params = Json::parse(
      std::string(reinterpret_cast<const char*>(spans[kParams].data), spans[kParams].bytes),
      nullptr, false);
  // What index-vocab --add reads the tree's identity from (an object, as the database's).
  if (!r.params.is_object() || (r.params.contains("tree_id") && !r.params["tree_id"].is_string()))
    rebuild("its params section is not a JSON object with a string tree_id");
  const size_t num_nodes = static_cast<size_t>(r.tree.num_nodes());
  const SharedArray<int64_t> ids = view(int64_t{}, kObjectIds, num_objects);
  const SharedArray<uint32_t> name_offsets = view(uint32_t{}, kNameOffsets, num_objects + 1);
  const char* names = reinterpret_cast<const char*>(spans[kNames].data);
  r.objects.resize(num_objects);
  for (size_t o = 0; o < num_objects; ++o) {
    const uint32_t a = name_offsets[o], b = name_offsets[o + 1];
    if (a > b || b > spans[kNames].bytes) rebuild("object name table is malformed");
    r.objects[o] = {ids[o], std::string(names + a, b - a)};
    // Names become file names downstream: the file must not smuggle in a path.
    if (!IsObjectName(r.objects[o].name))
      Fail(where, "names",
           "object " + std::to_string(o) + " has the name \"" + r.objects[o].name +
               "\", expected [a-z0-9_-]+");
  }
  InvertedIndex::Arrays inv;
  inv.weights = view(double{}, kWeights, num_nodes);
  inv.list_start = view(uint32_t{}, kListStart, num_nodes + 1);
  inv.entries = view(InvertedIndex::Entry{}, kEntries, SIZE_MAX);
  inv.num_objects = num_objects;
  r.index = InvertedIndex(r.tree, std::move(inv), where);
  WordMatcher::Arrays words;
  words.leaf_start = view(uint32_t{}, kLeafStart, num_nodes + 1);
  words.object = view(int32_t{}, kItemObjects, SIZE_MAX);
  words.row = view(uint32_t{}, kItemRows, words.object.size());
  words.data = view(uint8_t{}, kItemData, words.object.size() * kDescriptorDim);
  words.num_objects = num_objects;
  words.mapping = file;
  r.matcher = WordMatcher(std::move(words), where);
  // The tree was copied out of the file (and the matcher's checks read its leaf table).
  file->Release(spans[kTree].data, spans[kTree].bytes);
  return r;
}

}  // namespace defrecon
