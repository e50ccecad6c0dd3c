// tetstream — the shape of a fuzz target: one function over a user's bytes.
//
// Each fuzz_*.cpp defines LLVMFuzzerTestOneInput for one parser. Built with
// clang's -fsanitize=fuzzer (bash .ci/quickstart fuzz SECONDS) it is a
// libFuzzer target; built with g++ and replay_main.cpp it is a ctest that
// feeds it every file under tests/fuzz/regressions/<target>/, the inputs
// earlier campaigns found, so a fixed finding stays fixed without clang.
// A target returns 0 for any input; a crash, a sanitizer report, a leak or
// an exception other than the parser's own error types is the finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

namespace tetstream::fuzz {

/// The bytes as a file named with `extension` in a private directory (the
/// readers take paths, as users give them), removed with the object.
class BytesFile {
public:
    BytesFile(const std::uint8_t* data, std::size_t size, const std::string& extension) {
        static const std::filesystem::path dir = [] {
            auto d = std::filesystem::temp_directory_path() / ("tetstream-fuzz-" + std::to_string(::getpid()));
            std::filesystem::create_directories(d);
            return d;
        }();
        path_ = (dir / ("input" + extension)).string();
        std::ofstream(path_, std::ios::binary).write(reinterpret_cast<const char*>(data), std::streamsize(size));
    }
    ~BytesFile() { std::filesystem::remove(path_); }
    const std::string& path() const { return path_; }
    std::string sibling(const std::string& name) const {
        return (std::filesystem::path(path_).parent_path() / name).string();
    }

private:
    std::string path_;
};

}  // namespace tetstream::fuzz
