// tetstream — files read in order through a buffer, knowing the byte they
// are at, for the messages of the readers that stream a user's mesh
// (import_bounded.cpp, vtu_arrays.cpp): a failure names the file and the
// byte. Thread safety: one reader a thread.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "tetstream/core/printable.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream::detail {

/// A FormatError naming `path` and `byte`.
[[noreturn]] inline void fail_at(const std::string& path, std::uint64_t byte, const std::string& what) {
    throw FormatError(path + ": byte " + std::to_string(byte) + ": " + printable(what));
}

/// A file read in order through a buffer, knowing the byte it is at for
/// messages.
class StreamReader {
public:
    explicit StreamReader(const std::string& path) : path_(path), buffer_(1 << 20) {
        file_ = std::fopen(path.c_str(), "rb");
        if (!file_) throw IoError(path + ": cannot open: " + std::strerror(errno));
        struct stat st {};
        if (::fstat(::fileno(file_), &st) == 0) size_on_disk_ = static_cast<std::uint64_t>(st.st_size);
    }
    ~StreamReader() { std::fclose(file_); }
    StreamReader(const StreamReader&) = delete;
    StreamReader& operator=(const StreamReader&) = delete;

    const std::string& path() const { return path_; }
    std::uint64_t offset() const { return base_ + at_; }
    /// Items of `bytes` each that what is left of the file could hold.
    std::uint64_t room(std::uint64_t bytes) const {
        return (size_on_disk_ - std::min(size_on_disk_, offset())) / std::max<std::uint64_t>(bytes, 1);
    }
    /// Fails unless `count` items of `bytes` each fit in what is left of
    /// the file: a damaged count is named, never allocated or skipped.
    void require_room(std::uint64_t count, std::uint64_t bytes, const std::string& what) const {
        if (count > room(bytes)) fail(what + " of " + std::to_string(count) + " exceeds the file");
    }
    [[noreturn]] void fail(const std::string& what) const { fail_at(offset(), what); }
    [[noreturn]] void fail_at(std::uint64_t byte, const std::string& what) const { detail::fail_at(path_, byte, what); }

    void read(void* out, std::size_t n, const char* what) {
        auto* p = static_cast<char*>(out);
        while (n) {
            if (at_ == size_ && !fill()) fail(std::string("the file ends reading ") + what);
            const std::size_t k = std::min(n, size_ - at_);
            std::memcpy(p, buffer_.data() + at_, k);
            at_ += k, p += k, n -= k;
        }
    }
    /// The next byte, or false at the file's end.
    bool next(char& c) {
        if (at_ == size_ && !fill()) return false;
        c = buffer_[at_++];
        return true;
    }
    template <class T>
    T binary(const char* what) {
        T v;
        read(&v, sizeof v, what);
        return v;
    }
    void skip(std::uint64_t n, const char* what) {
        while (n) {
            if (at_ == size_ && !fill()) fail(std::string("the file ends inside ") + what);
            const std::size_t k = static_cast<std::size_t>(std::min<std::uint64_t>(n, size_ - at_));
            at_ += k, n -= k;
        }
    }
    /// The next line that is not blank, without its end (at most 200 bytes:
    /// a section's name or an ASCII header); empty at the file's end.
    std::string line() {
        std::string s;
        while (true) {
            if (at_ == size_ && !fill()) return s;
            const char c = buffer_[at_++];
            if (c == '\n') {
                while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back())))
                    s.pop_back();
                if (!s.empty()) return s;
                continue;
            }
            if (s.empty() && std::isspace(static_cast<unsigned char>(c))) continue;
            if (s.size() == 200) fail("expected a line of at most 200 bytes");
            s += c;
        }
    }
    /// The bytes up to the line `end` (consumed, not returned); at most
    /// `limit` of them kept (0: none, the section skipped).
    std::string until_line(const std::string& end, std::size_t limit) {
        const std::string mark = "\n" + end;
        std::string kept;
        std::size_t matched = 1;  // the section's name line ended with a '\n'
        while (true) {
            if (at_ == size_ && !fill()) fail("missing '" + end + "'");
            const char c = buffer_[at_++];
            if (limit) {
                if (kept.size() == limit)
                    fail("a section of more than " + std::to_string(limit) + " bytes before '" + end + "'");
                kept += c;
            }
            matched = c == mark[matched] ? matched + 1 : c == '\n' ? 1 : 0;
            if (matched == mark.size()) {
                if (limit) kept.resize(kept.size() - end.size());
                return kept;
            }
        }
    }

private:
    bool fill() {
        base_ += size_;
        at_ = 0;
        size_ = std::fread(buffer_.data(), 1, buffer_.size(), file_);
        if (size_ == 0 && std::ferror(file_)) throw IoError(path_ + ": read failed: " + std::strerror(errno));
        return size_ > 0;
    }

    std::string path_;
    std::FILE* file_ = nullptr;
    std::vector<char> buffer_;
    std::size_t at_ = 0, size_ = 0;
    std::uint64_t base_ = 0, size_on_disk_ = 0;
};

/// Reads a file from a byte on, in order, by pread through a buffer of its
/// own: a node block's tags beside the coordinates that follow them, and
/// each array of a .vtu's appended data beside the others.
class ByteCursor {
public:
    ByteCursor(const std::string& path, std::uint64_t offset) : path_(path), next_(offset), buffer_(1 << 16) {
        fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd_ < 0) throw IoError(path + ": cannot open: " + std::strerror(errno));
    }
    ~ByteCursor() { ::close(fd_); }
    ByteCursor(const ByteCursor&) = delete;
    ByteCursor& operator=(const ByteCursor&) = delete;

    /// Reads on from byte `offset`.
    void seek(std::uint64_t offset) {
        next_ = offset;
        at_ = size_ = 0;
    }
    /// The file's byte the next read starts at.
    std::uint64_t offset() const { return next_ - (size_ - at_); }
    void read(void* out, std::size_t n, const std::string& what) {
        auto* p = static_cast<char*>(out);
        while (n) {
            if (at_ == size_) fill(what);
            const std::size_t k = std::min(n, size_ - at_);
            std::memcpy(p, buffer_.data() + at_, k);
            at_ += k, p += k, n -= k;
        }
    }
    /// The next byte.
    char byte(const std::string& what) {
        if (at_ == size_) fill(what);
        return buffer_[at_++];
    }
    template <class T>
    T value(const std::string& what) {
        T v;
        read(&v, sizeof v, what);
        return v;
    }

private:
    void fill(const std::string& what) {
        const ::ssize_t got = ::pread(fd_, buffer_.data(), buffer_.size(), static_cast<::off_t>(next_));
        if (got < 0)
            throw IoError(path_ + ": read failed at byte " + std::to_string(next_) + ": " + std::strerror(errno));
        if (got == 0) detail::fail_at(path_, next_, "the file ends inside " + what);
        next_ += static_cast<std::uint64_t>(got);
        size_ = static_cast<std::size_t>(got);
        at_ = 0;
    }

    std::string path_;
    int fd_ = -1;
    std::uint64_t next_;
    std::vector<char> buffer_;
    std::size_t at_ = 0, size_ = 0;
};

}  // namespace tetstream::detail
