// tetstream — a .vtu file's arrays read in order, in bounded memory, for
// the bounded-memory import (import_bounded.cpp): the XML scanned once with
// the inline arrays' contents skipped, then each array read value by value
// from its place in the file by a reader of its own, so that a mesh's
// offsets, types, connectivity and cell arrays are read side by side. Binary
// arrays only, appended or inline, raw or base64 (decoded a group at a
// time), uncompressed or zlib (inflated a block at a time, vtk_binary.h);
// the rules of the in-memory reader (import_mesh.cpp, read_vtu): one piece
// of a little-endian UnstructuredGrid. Memory: the XML outside the arrays
// (at most 64 MiB) and a buffer and a zlib block a reader.
//
// Failures are FormatErrors naming the file and the byte: a base64 value's
// group, a compressed value's block. Thread safety: one reader a thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "import_rules.h"
#include "stream_reader.h"
#include "vtk_binary.h"

namespace tetstream::detail {

/// A DataArray of a .vtu file, as its XML gives it.
struct VtuArray {
    std::string name, type, format;
    int components = 1;
    std::uint64_t offset = 0;   // into the appended data
    std::uint64_t content = 0;  // an inline array's: the file's byte its content starts at
    std::uint64_t tag = 0;      // the file's byte its tag starts at, for messages
};

/// The XML of a .vtu file: its piece's counts and arrays, and where its
/// appended data starts.
struct VtuHead {
    std::uint64_t points = 0, cells = 0, base = 0, file_bytes = 0;       // base: 0 where nothing is appended
    bool header64 = false, compressed = false, appended_base64 = false;  // compressed: zlib
    VtuArray coordinates, offsets, types, connectivity;
    std::vector<VtuArray> point_data, cell_data;
};

/// The XML of `path`, read once, in order.
VtuHead read_vtu_head(const std::string& path);

/// An array's binary data from a byte of the file on: raw, or base64 text
/// decoded a group at a time (white space skipped; a group padded with '='
/// may be followed by another stream's, as VTK encodes a compressed array's
/// header apart from its blocks).
class ArrayBytes {
public:
    ArrayBytes(const std::string& path, std::uint64_t offset, bool base64, std::string what)
        : file_(path, offset), base64_(base64), what_(std::move(what)), path_(path) {}
    /// The file's byte the next read starts at (base64: the next group's).
    std::uint64_t offset() const { return file_.offset(); }
    bool base64() const { return base64_; }
    void read(char* out, std::size_t n) {
        if (!base64_) return file_.read(out, n, what_);
        while (n) {
            if (at_ == have_) decode_group();
            const std::size_t k = std::min(n, have_ - at_);
            std::memcpy(out, group_ + at_, k);
            at_ += k, out += k, n -= k;
        }
    }
    template <class T>
    T value() {
        T v;
        read(reinterpret_cast<char*>(&v), sizeof v);
        return v;
    }
    /// Moves on by `bytes` bytes: raw, by a seek; base64, by decoding the
    /// groups that hold them (what was read so far: whole groups).
    void skip(std::uint64_t bytes);

private:
    void decode_group();

    ByteCursor file_;
    bool base64_;
    std::string what_, path_;
    char group_[3] = {};
    std::size_t at_ = 0, have_ = 0;
};

/// One array of a .vtu, read value by value in order, as doubles (the
/// in-memory reader's conversion, vtk_type).
class VtuValues {
public:
    /// The array `a` of `head`, which must hold `values` values (0: what
    /// its header says).
    VtuValues(const std::string& path, const VtuHead& head, const VtuArray& a, std::uint64_t values);
    std::uint64_t count() const { return count_; }
    /// The byte the next value is at, for messages.
    std::uint64_t offset() const { return sizes_ ? block_offset_ : data_.offset(); }
    double next() {
        char v[8];
        if (sizes_)
            take(v, static_cast<std::size_t>(type_.bytes));
        else
            data_.read(v, static_cast<std::size_t>(type_.bytes));
        ++read_;
        return type_.value(v);
    }
    /// The next value, which must be a whole number in 0..most.
    std::uint64_t whole(double most);
    /// A failure at `byte`, naming the array.
    [[noreturn]] void fail(std::uint64_t byte, const std::string& what) const {
        fail_at(path_, byte, what_ + " " + what);
    }

private:
    static std::uint64_t start(const std::string& path, const VtuHead& head, const VtuArray& a);
    std::uint64_t header_value() { return header64_ ? data_.value<std::uint64_t>() : data_.value<std::uint32_t>(); }
    std::uint64_t open_blocks(std::uint64_t most, std::uint64_t room);
    /// `n` bytes of the inflated blocks, the next block inflated as needed.
    void take(char* out, std::size_t n) {
        while (n) {
            if (block_at_ == block_.size()) inflate_next();
            const std::size_t k = std::min(n, block_.size() - block_at_);
            std::memcpy(out, block_.data() + block_at_, k);
            block_at_ += k, out += k, n -= k;
        }
    }
    void inflate_next();

    std::string path_, what_;
    VtkType type_;
    bool header64_;
    ArrayBytes data_;
    std::uint64_t count_ = 0, read_ = 0;
    // Compressed: the blocks, the reader of their sizes, the block inflated.
    VtkBlocks blocks_;
    std::unique_ptr<ArrayBytes> sizes_;
    std::vector<char> packed_, block_;
    std::size_t block_at_ = 0;
    std::uint64_t block_index_ = 0, block_offset_ = 0;
};

}  // namespace tetstream::detail
