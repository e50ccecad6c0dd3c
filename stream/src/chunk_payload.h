// tetstream — the payload of a .tets chunk, versions 1, 2 and 3 (docs/format.md).
//
// Version 1: fixed records, 48 + 8A bytes a vertex and 24 a tetrahedron.
// Version 2: the same content, lossless, in about half the bytes:
//   positions  V x 3 f64      (bit for bit)
//   keys       V x 2 u64      (high word, low word)
//   attributes V x A f64
//   levels     V varints
//   tetrahedra T records: a flags byte (bits 0..3: faces of the tetrahedron
//              that lie on a face of its origin; bit 4: the origin is the
//              previous record's; bit 5: it is the previous one's + 1), a
//              byte of 2-bit origin face codes when bits 0..3 are not all
//              clear, the origin as a zigzag varint of its difference from
//              the previous record's when bits 4 and 5 are clear, then the
//              four vertex indices, each a zigzag varint of its difference
//              from the same corner of the previous record (differences
//              modulo 2^32; the first record's are from zeros).
// Version 3: version 2, then the origin table (tets_file.h's OriginTags):
//   a varint count, then per entry (by increasing origin) the origin as a
//   zigzag step from the previous entry's, the region, the element (a
//   64-bit varint), a byte (bits 0..3: faces with a tag; bits 4..7: those
//   shared with a second input tetrahedron) and each tag in face order.
// Version 3.1: each entry then holds the file's C cell values, C x f64.
// Varints are LEB128 (7 bits a byte, low first), at most 5 bytes for 32 bits.
//
// Decoding checks everything against the chunk's counts and bytes before it
// is used: truncated or overlong varints, indices past V, a record that runs
// past the payload or a payload with bytes left over, coordinates out of
// range, levels past the ceiling, bad face codes. A failure throws
// PayloadError with the offset within the payload; the reader names the
// file and chunk.
#pragma once

#include <cstdint>
#include <string>

#include "tetstream/stream/tets_file.h"

namespace tetstream::detail {

struct PayloadError {
    std::uint64_t offset;  ///< within the payload
    std::string what;
};

/// What is wrong with a chunk's origin table (version 3), or "": entries
/// out of order, or a record whose origin has none.
std::string origin_table_fault(const ChunkData& chunk);
/// What is wrong with its entries' cell values, `cells` of them an entry
/// (version 3.1), or "": one not finite, or one past `cells` not 0. The
/// writer's check; the decoder checks each value as it reads it.
std::string cell_values_fault(const ChunkData& chunk, std::uint32_t cells);

/// The most bytes a payload of V vertices and T tetrahedra takes, with
/// `cells` cell values an origin entry (version 3 only).
std::uint64_t payload_most_bytes(std::uint32_t major, std::uint32_t attributes, std::uint64_t vertices,
                                 std::uint64_t tets, std::uint32_t cells = 0);
/// The fewest.
std::uint64_t payload_least_bytes(std::uint32_t major, std::uint32_t attributes, std::uint64_t vertices,
                                  std::uint64_t tets, std::uint32_t cells = 0);

/// Encodes `chunk` (indices already checked against its vertex count) into
/// out, which holds payload_most_bytes; returns the bytes written.
std::uint64_t encode_payload(std::uint32_t major, std::uint32_t attributes, const ChunkData& chunk, unsigned char* out,
                             std::uint32_t cells = 0);

/// Decodes a payload of `bytes` bytes into out.vertices and out.tets (their
/// sizes set to the counts). Throws PayloadError.
void decode_payload(std::uint32_t major, std::uint32_t attributes, const unsigned char* payload, std::uint64_t bytes,
                    ChunkData& out, std::uint32_t cells = 0);

}  // namespace tetstream::detail
