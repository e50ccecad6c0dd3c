// tetstream — a binary scratch file beside an output, written once and read
// back in order: the arrays an output format wants contiguous and prefixed by
// their size are gathered there first (export's spools, the surface
// writer's), so that memory never holds them.
//
// A ScratchFile (atomic_file.h): unlinked as soon as it is created, so
// nothing is left behind however the process ends. Thread safety: one
// thread at a time.
#pragma once

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream::detail {

class Spool {
public:
    Spool(const std::string& directory, std::string label) : scratch_(directory, std::move(label)) {}
    void write(const void* data, std::size_t n) {
        if (n && std::fwrite(data, 1, n, scratch_.stream()) != n)
            throw IoError(scratch_.label() + ": write failed (disk full?): " + std::strerror(errno));
        bytes_ += n;
    }
    template <class T>
    void put(const T& v) {
        write(&v, sizeof v);
    }
    std::uint64_t bytes() const { return bytes_; }
    void rewind() {
        if (std::fflush(scratch_.stream()) != 0 || std::fseek(scratch_.stream(), 0, SEEK_SET) != 0)
            throw IoError(scratch_.label() + ": cannot rewind: " + std::strerror(errno));
    }
    void read(void* data, std::size_t n) {
        if (n && std::fread(data, 1, n, scratch_.stream()) != n) throw IoError(scratch_.label() + ": read failed");
    }
    /// Copies the whole spool to `out`, through `transform(buffer, n)` if given.
    template <class Out>
    void copy_to(Out&& out) {
        rewind();
        std::vector<unsigned char> buf(1 << 20);
        std::uint64_t left = bytes_;
        while (left) {
            const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, buf.size()));
            read(buf.data(), n);
            out(buf.data(), n);
            left -= n;
        }
    }
    /// Reads the spool back as records of T, a block at a time:
    /// each(const T* records, std::size_t n).
    template <class T, class Each>
    void for_each_block(Each&& each) {
        rewind();
        std::vector<T> buf(std::max<std::size_t>(1, (std::size_t(1) << 20) / sizeof(T)));
        std::uint64_t left = bytes_ / sizeof(T);
        while (left) {
            const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, buf.size()));
            read(buf.data(), n * sizeof(T));
            each(static_cast<const T*>(buf.data()), n);
            left -= n;
        }
    }

private:
    ScratchFile scratch_;
    std::uint64_t bytes_ = 0;
};

}  // namespace tetstream::detail
