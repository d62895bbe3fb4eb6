#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace defrecon {

// The COLMAP executable: `hint` when it names a file, else `hint` looked up on PATH.
// Fails naming `where` (the object) when there is none.
std::filesystem::path FindColmap(const std::string& hint, const std::string& where);

// Runs `colmap <command> <args>` with its output in `log` (appended). A non-zero exit fails
// naming `where` and the command, quoting the end of the log.
void RunColmap(const std::filesystem::path& colmap, const std::string& command,
               const std::vector<std::string>& args, const std::filesystem::path& log,
               const std::string& where);

// "the file system of <dir> is full (N KiB free)..." when it has less room than COLMAP needs
// for a small object (its database and models), else "". Asked after a failure: COLMAP does
// not always exit non-zero when its writes fail, and what fails next (no model, a truncated
// model file) does not name the cause.
std::string FullFileSystem(const std::filesystem::path& dir);

// The last `lines` lines of a text file (for error messages quoting a log).
std::string TailOfFile(const std::filesystem::path& file, int lines);

}  // namespace defrecon
