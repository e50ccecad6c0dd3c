// tetstream — the binary encodings of VTK XML data arrays, as import reads
// them (import_mesh.cpp whole, vtu_arrays.cpp a block at a time): base64
// (RFC 4648) and zlib-compressed blocks, the forms VTK's and meshio's
// writers produce by default.
//
// An array's binary data starts with a header of header_type integers
// (UInt32 by default, UInt64 with header_type="UInt64"):
// - uncompressed: the byte count, then the bytes;
// - compressed: the block count n, the block size, the last block's size
//   (0: a full block), the n compressed sizes, then the n compressed blocks.
// Inline (format="binary") and appended base64 data encode the header and
// the data as two base64 streams when compressed and as one otherwise;
// decode_base64 reads either, as '=' may end any 4-character group.
//
// Contract: nothing is allocated past `most_bytes` (the caller's count
// times the type's size) however large the header's counts, so a damaged
// or hostile file cannot make a decompression bomb; errors throw
// VtkBinaryError with what is wrong, for the caller to name the file and
// the array. Thread safety: plain functions.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace tetstream::detail {

struct VtkBinaryError {
    std::string what;
};

/// The bytes `text` encodes in base64, white space skipped. Throws
/// VtkBinaryError on a character outside the alphabet or a cut group.
std::string decode_base64(std::string_view text);

/// The value of base64 character `c` (0 to 63), or -1 for a character
/// outside the alphabet ('=' included).
int base64_digit(char c);

/// The decoded bytes a base64 text of `bytes` bytes takes: 4 characters for
/// each 3 bytes or part of them.
inline std::size_t base64_chars(std::size_t bytes) {
    return (bytes + 2) / 3 * 4;
}

/// A compressed array's blocks, from the first three values of its header:
/// their count, their size, the last one's (0: a full block) and the bytes
/// they hold. The compressed sizes follow, one a block, then the blocks.
struct VtkBlocks {
    std::uint64_t count = 0, size = 0, last = 0, total = 0;
    std::uint64_t block_bytes(std::uint64_t i) const { return i + 1 == count && last ? last : size; }
    std::size_t header_bytes(bool header64) const { return std::size_t(3 + count) * (header64 ? 8 : 4); }
};
/// The blocks `header` (at least three header values) names, checked to
/// hold at most `most_bytes`. Throws VtkBinaryError.
VtkBlocks vtk_blocks(std::string_view header, bool header64, std::uint64_t most_bytes);
/// Inflates compressed block `index` into the `expected` bytes at `out`.
/// Throws VtkBinaryError where zlib fails or the size differs.
void vtk_inflate_block(std::string_view compressed, char* out, std::uint64_t expected, std::uint64_t index);

/// The bytes of an array whose binary data (header first) is `data`:
/// `compressed` with zlib, or not. At most `most_bytes`.
std::string vtk_array_bytes(std::string_view data, bool header64, bool compressed, std::uint64_t most_bytes);

/// The bytes of a base64-encoded array (inline, or appended from its
/// offset), reading only the characters its header says it takes.
std::string vtk_base64_array_bytes(std::string_view text, bool header64, bool compressed, std::uint64_t most_bytes);

}  // namespace tetstream::detail
