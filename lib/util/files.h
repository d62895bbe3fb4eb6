#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace defrecon {

namespace fs = std::filesystem;

// Reads a whole file; fails with the path in the message.
std::string ReadFile(const fs::path& path);
std::vector<unsigned char> ReadBinaryFile(const fs::path& path);

// Writes through a temporary sibling and renames, so a reader never sees a partial file and a
// failure leaves the old file (if any) in place.
void WriteFileAtomic(const fs::path& path, const std::string& contents);

// The same for writers that need a path (OpenCV, PLY writers): `write` gets the temporary path.
void WriteAtomic(const fs::path& path, const std::function<void(const fs::path& tmp)>& write);

// The same for large derived files that validate themselves (the recognition index): the new
// file is swapped in with the old (renameat2 RENAME_EXCHANGE where the filesystem has it), which
// spares ext4 the forced write-back a rename over an existing file costs (auto_da_alloc).
// After a power cut the new file may come back truncated; its reader refuses it then.
void WriteAtomicUnsynced(const fs::path& path,
                         const std::function<void(const fs::path& tmp)>& write);

// "<dir>/.<name>.tmp-<host>-<pid>-<n>": unique within the process, hidden, same filesystem.
fs::path TemporarySibling(const fs::path& path);

// Removes the temporaries in `folder` of this machine's processes that are gone (kill -9),
// scanning each folder once per process. The writers here call it for the folder they write
// in; a tool that may find everything up to date (and write nothing) calls it for its output
// folders, so a re-run after a kill leaves no temporary behind.
void RemoveDeadTemporaries(const fs::path& folder);

// RFC 3986 percent-encoding of a path for a URI: letters, digits and "-._~" stay, and the
// characters of `keep` ("/" for a whole path); every other byte becomes %XX.
std::string PercentEncode(const std::string& text, const std::string& keep = "");

// The stem used for per-image output folders: "images/a.b.jpg" -> "a.b".
std::string ImageStem(const fs::path& image);

// The last component of a folder path, trailing slashes ignored ("a/b/" -> "b").
std::string FolderName(const fs::path& dir);

}  // namespace defrecon

namespace defrecon {

// Builds a directory's contents in a temporary sibling, then swaps it in place of `dir`
// (renameat2 RENAME_EXCHANGE), so readers see either the old complete folder or the new one,
// never a half-written one nor none.
void ReplaceDirectory(const fs::path& dir, const std::function<void(const fs::path& tmp)>& build);

}  // namespace defrecon
