// Fuzz target: the chunk payload decoder (stream/src/chunk_payload.cpp),
// behind the checksum that keeps fuzz_tets_reader's mutations from reaching
// it. Input: a byte (bit 0: version 2, or 3 with bit 4 set, else 1; bits
// 1..3: attributes, mod 5; version 3, bits 5..7: cell values, 0..7), V and T
// as u16, then the payload, whose size the reader has checked against the
// counts' bounds before it decodes.
#include "chunk_payload.h"
#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace tetstream;
    if (size < 5) return 0;
    const std::uint32_t major = data[0] & 1 ? (data[0] & 16 ? 3 : 2) : 1;
    const std::uint32_t attributes = (data[0] >> 1 & 7) % (kMaxVertexAttributes + 1);
    const std::uint64_t vertices = data[1] | std::uint64_t(data[2]) << 8, tets = data[3] | std::uint64_t(data[4]) << 8;
    const std::uint32_t cells = major == 3 ? data[0] >> 5 : 0;
    const std::uint64_t bytes = size - 5;
    if (bytes < detail::payload_least_bytes(major, attributes, vertices, tets, cells) ||
        bytes > detail::payload_most_bytes(major, attributes, vertices, tets, cells))
        return 0;
    ChunkData chunk;
    chunk.vertices.resize(vertices);
    chunk.tets.resize(tets);
    try {
        detail::decode_payload(major, attributes, data + 5, bytes, chunk, cells);
    } catch (const detail::PayloadError&) {
    }
    return 0;
}
