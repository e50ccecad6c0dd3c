// tetstream — a file name's extension as the readers and writers compare
// it: lower case, so `PART.MSH` is read as a `.msh` file.
#pragma once

#include <cctype>
#include <filesystem>
#include <string>

namespace tetstream::detail {

/// The extension of `path` with its dot ("" for none), in lower case.
inline std::string lowercase_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext)
        c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}

}  // namespace tetstream::detail
