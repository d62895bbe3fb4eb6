#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace defrecon {

// Hex SHA-256 of a byte string / of a file's contents. Source files of an object are
// recorded by hash so a rebuild can tell a changed photo from a touched one.
std::string Sha256Hex(const std::string& bytes);
std::string Sha256OfFile(const std::filesystem::path& path);

}  // namespace defrecon
