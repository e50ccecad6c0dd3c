// tetstream — VTK XML binary data arrays; see vtk_binary.h.
#include "vtk_binary.h"

#include <zlib.h>

#include <array>
#include <cctype>
#include <cstring>
#include <vector>

namespace tetstream::detail {
namespace {

constexpr std::array<std::int8_t, 256> kBase64Value = [] {
    std::array<std::int8_t, 256> v{};
    v.fill(-1);
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (int i = 0; i < 64; ++i)
        v[static_cast<unsigned char>(alphabet[i])] = static_cast<std::int8_t>(i);
    return v;
}();

/// Decodes 4-character groups of `text` until `wanted` bytes are out (all
/// of it for wanted = npos); a group may end in '=' padding and the next
/// begin a new stream.
std::string decode_prefix(std::string_view text, std::size_t wanted) {
    std::string out;
    int group[4];
    int n = 0, pad = 0;
    for (const char ch : text) {
        if (out.size() >= wanted) break;
        if (std::isspace(static_cast<unsigned char>(ch))) continue;
        if (ch == '=') {
            if (n < 2) throw VtkBinaryError{"base64 padding where a group has fewer than two characters"};
            group[n++] = 0;
            ++pad;
        } else {
            const int v = kBase64Value[static_cast<unsigned char>(ch)];
            if (v < 0 || pad) throw VtkBinaryError{"a character that is not base64"};
            group[n++] = v;
        }
        if (n < 4) continue;
        const std::uint32_t bits = std::uint32_t(group[0]) << 18 | std::uint32_t(group[1]) << 12 |
                                   std::uint32_t(group[2]) << 6 | std::uint32_t(group[3]);
        const char bytes[3] = {char(bits >> 16), char(bits >> 8 & 0xFF), char(bits & 0xFF)};
        out.append(bytes, std::size_t(3 - pad));
        n = pad = 0;
    }
    if (n != 0) throw VtkBinaryError{"base64 text cut inside a group"};
    if (wanted != std::string_view::npos) {
        if (out.size() < wanted) throw VtkBinaryError{"base64 data shorter than its header says"};
        out.resize(wanted);
    }
    return out;
}

std::uint64_t header_value(std::string_view bytes, std::size_t i, bool header64) {
    const std::size_t size = header64 ? 8 : 4;
    if (bytes.size() < (i + 1) * size) throw VtkBinaryError{"binary data shorter than its header"};
    if (header64) {
        std::uint64_t v;
        std::memcpy(&v, bytes.data() + i * 8, 8);
        return v;
    }
    std::uint32_t v;
    std::memcpy(&v, bytes.data() + i * 4, 4);
    return v;
}

}  // namespace

VtkBlocks vtk_blocks(std::string_view header, bool header64, std::uint64_t most_bytes) {
    VtkBlocks b;
    b.count = header_value(header, 0, header64);
    b.size = header_value(header, 1, header64);
    b.last = header_value(header, 2, header64);
    if (b.count > most_bytes + 1 || (b.count && b.size == 0) || b.last > b.size)
        throw VtkBinaryError{"its compressed blocks' header is not consistent"};
    if (b.count > 1 && b.count - 1 > most_bytes / b.size)  // before the product can wrap
        throw VtkBinaryError{"it holds more bytes than the array's count"};
    b.total = b.count ? (b.count - 1) * b.size + (b.last ? b.last : b.size) : 0;
    if (b.count > 1 && b.size > most_bytes) throw VtkBinaryError{"its blocks are larger than the array"};
    if (b.total > most_bytes) throw VtkBinaryError{"it holds more bytes than the array's count"};
    return b;
}

void vtk_inflate_block(std::string_view compressed, char* out, std::uint64_t expected, std::uint64_t index) {
    uLongf written = static_cast<uLongf>(expected);
    if (uncompress(reinterpret_cast<Bytef*>(out), &written, reinterpret_cast<const Bytef*>(compressed.data()),
                   static_cast<uLong>(compressed.size())) != Z_OK ||
        written != expected)
        throw VtkBinaryError{"compressed block " + std::to_string(index) + " is damaged (zlib)"};
}

int base64_digit(char c) {
    return kBase64Value[static_cast<unsigned char>(c)];
}

std::string decode_base64(std::string_view text) {
    return decode_prefix(text, std::string_view::npos);
}

std::string vtk_array_bytes(std::string_view data, bool header64, bool compressed, std::uint64_t most_bytes) {
    const std::size_t h = header64 ? 8 : 4;
    if (!compressed) {
        const std::uint64_t n = header_value(data, 0, header64);
        if (n > most_bytes || n > data.size() - h)
            throw VtkBinaryError{"its byte count is beyond the array or the file"};
        return std::string(data.substr(h, n));
    }
    const VtkBlocks b = vtk_blocks(data, header64, most_bytes);
    std::string out;
    out.reserve(b.total);
    std::size_t at = b.header_bytes(header64);
    for (std::uint64_t i = 0; i < b.count; ++i) {
        const std::uint64_t size = header_value(data, 3 + i, header64);
        if (at > data.size() || size > data.size() - at) throw VtkBinaryError{"a compressed block runs past the file"};
        const std::size_t offset = out.size();
        out.resize(offset + b.block_bytes(i));
        vtk_inflate_block(data.substr(at, size), out.data() + offset, b.block_bytes(i), i);
        at += size;
    }
    return out;
}

std::string vtk_base64_array_bytes(std::string_view text, bool header64, bool compressed, std::uint64_t most_bytes) {
    const std::size_t h = header64 ? 8 : 4;
    if (!compressed) {
        const std::uint64_t n = header_value(decode_prefix(text, h), 0, header64);
        if (n > most_bytes) throw VtkBinaryError{"its byte count is beyond the array"};
        return decode_prefix(text, h + n).substr(h);
    }
    const std::string counts = decode_prefix(text, 3 * h);
    const VtkBlocks b = vtk_blocks(counts, header64, most_bytes);
    const std::string header = decode_prefix(text, b.header_bytes(header64));
    std::uint64_t compressed_bytes = 0;
    for (std::uint64_t i = 0; i < b.count; ++i) {
        compressed_bytes += header_value(header, 3 + i, header64);
        if (compressed_bytes > 2 * most_bytes + 1024 * (i + 1))  // zlib expands incompressible data by a little
            throw VtkBinaryError{"its compressed blocks are larger than the array"};
    }
    return vtk_array_bytes(decode_prefix(text, header.size() + compressed_bytes), header64, true, most_bytes);
}

}  // namespace tetstream::detail
