// SHA-256 of files and buffers (OpenSSL EVP), as lowercase hex.
#pragma once
#include <filesystem>
#include <string>
#include <string_view>

#include "drivers/core/error.h"

namespace flarerig {

Result<std::string> sha256_file(const std::filesystem::path& path);
std::string sha256_hex(std::string_view bytes);

}  // namespace flarerig
